"""An evolution-strategy gradient step as `init` / `ask` / `tell` around a state tuple (as evosax does).

Antithetic Gaussian perturbations of a point in the unit cube (OpenAI-ES, Salimans et al.
2017), scored by the caller (lower is better), shaped by centred ranks, fed to an optax
optimiser. The state keeps an elite, the best point seen with its score, and every step is
taken from there, so a noisy gradient estimate never loses a good design. Pure numpy/optax;
nothing here knows of designs or simulations.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import optax


class ESState(NamedTuple):
    centre: np.ndarray  # (dims,) the point perturbed next, in [0, 1]
    elite: np.ndarray  # (dims,) the best point seen
    elite_score: float
    optimiser_state: optax.OptState


def init(start: np.ndarray, score: float, optimiser: optax.GradientTransformation) -> ESState:
    """Starts a search from `start` (dims,), whose score is already known."""
    start = np.asarray(start, float)
    return ESState(start, start, float(score), optimiser.init(start))


def ask(state: ESState, noise: np.ndarray, sigma: float) -> np.ndarray:
    """Returns the points to score, (1 + 2 pairs, dims): the centre, then centre +- sigma * noise[i].

    One +- pair per row of noise (pairs, dims).
    """
    signed = np.stack([noise, -noise], axis=1).reshape(-1, noise.shape[1])
    return np.concatenate([state.centre[None], state.centre + sigma * signed])


def tell(
    state: ESState,
    points: np.ndarray,
    noise: np.ndarray,
    scores: np.ndarray,
    sigma: float,
    optimiser: optax.GradientTransformation,
) -> ESState:
    """Returns the next state from the scores (1 + 2 pairs,) of `ask`'s points.

    Args:
        state: the state `ask` drew the points from.
        points: `ask`'s points (1 + 2 pairs, dims).
        noise: the noise `ask` was given (pairs, dims).
        scores: the points' scores (1 + 2 pairs,), lower is better.
        sigma: the noise's scale `ask` was given.
        optimiser: the optax optimiser of the state's `init`.
    """
    shaped = centred_ranks(scores[1:]).reshape(len(noise), 2)
    grad = ((shaped[:, 0] - shaped[:, 1])[:, None] * noise).sum(0) / (len(noise) * sigma)
    elite, elite_score = state.elite, state.elite_score
    if scores.min() < elite_score:
        elite, elite_score = np.clip(points[int(scores.argmin())], 0.0, 1.0), float(scores.min())
    updates, optimiser_state = optimiser.update(grad, state.optimiser_state, elite)
    centre = np.clip(np.asarray(optax.apply_updates(elite, updates)), 0.0, 1.0)
    return ESState(centre, elite, elite_score, optimiser_state)


def centred_ranks(scores: np.ndarray) -> np.ndarray:
    """Returns the ranks scaled to [-0.5, 0.5]: robust to the scale and outliers of the scores."""
    ranks = np.empty(len(scores))
    ranks[np.argsort(scores, kind="stable")] = np.arange(len(scores))
    return ranks / max(len(scores) - 1, 1) - 0.5
