"""Searches by members, each minimising one weighted Chebyshev scalarisation of the two
objectives (optimisers.Scalarise, normalised by the initial sample's feasible designs), so
together they trace the front; every member's points of a generation go into one batch.
Each member starts from a distinct design of the initial sample, the best one left for its
weights.

`es` (ours): es.py's antithetic perturbations of the normalised continuous fields fed to
`optax.adam`; each member keeps an elite, the best design it has seen for its weights, and
steps from there, so a noisy gradient estimate never loses a good design. Categorical fields
are searched by population: a member keeps its start's choices.

`cmaes`: one CMA-ES (the `cmaes` library's ask/tell) per member over the unit cube of every
varied field, a categorical one by equal slices as the samplers map it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import optax

from wallbot_mjx.study import es, sampling
from wallbot_mjx.study.optimisers import Method, Problem, Scalarise, distinct_starts, member_weights

ES_SIGMA = 0.08  # perturbation size in the unit cube of the design space
ES_LEARNING_RATE = 0.05
CMA_SIGMA = 0.2  # the initial step in the unit cube: a fifth of every range


class MemberState(NamedTuple):
    problem: Problem
    scalarise: Scalarise
    weights: np.ndarray
    bases: list[dict]  # each member's start: its categorical choices and fixed fields
    searchers: list  # each member's ESState, or its cmaes.CMA
    rng: np.random.Generator
    asked: list  # each member's points of the generation asked last (unit-cube rows)
    noise: list  # es: each member's perturbations of that generation


def _start(problem: Problem, members: int) -> tuple[Scalarise, np.ndarray, list[int]]:
    scalarise = Scalarise(problem.rows, problem.config.objectives)
    weights = member_weights(members)
    return scalarise, weights, distinct_starts(problem.rows, weights, scalarise)


def check_numeric_range(config) -> None:
    """Refuses a design space with no numeric range, before a search starts (es steps through them)."""
    if not _continuous(config):
        raise ValueError("design: the es search needs at least one numeric range to optimise")


def _continuous(config) -> dict:
    return {f: r for f, r in config.ranges.items() if isinstance(r[0], float)}


def _es_unit(config, point: dict) -> np.ndarray:
    return np.clip([(point[f] - lo) / (hi - lo) for f, (lo, hi) in _continuous(config).items()], 0.0, 1.0)


def _es_point(config, base: dict, u: np.ndarray) -> dict:
    values = {
        f: sampling.round_sig(lo + x * (hi - lo))
        for x, (f, (lo, hi)) in zip(np.clip(u, 0.0, 1.0), _continuous(config).items())
    }
    return {**base, **values}


def es_method(members: int, pairs: int, sigma: float = ES_SIGMA, learning_rate: float = ES_LEARNING_RATE) -> Method:
    """Builds our own method: `members` ES members of 1 + 2 `pairs` points a generation.

    Args:
        members: how many ES members search, each with its own weight on climb speed.
        pairs: the +- noise pairs of each member's generation.
        sigma: the noise's scale, in the unit cube of the numeric ranges.
        learning_rate: Adam's learning rate.
    """
    optimiser = optax.adam(learning_rate)

    def init(problem: Problem) -> MemberState:
        check_numeric_range(problem.config)
        scalarise, weights, starts = _start(problem, members)
        bases = [problem.points[i] for i in starts]
        searchers = [
            es.init(_es_unit(problem.config, b), scalarise(problem.rows[i], w), optimiser)
            for i, w, b in zip(starts, weights, bases)
        ]
        return MemberState(problem, scalarise, weights, bases, searchers, np.random.default_rng(problem.seed), [], [])

    def ask(state: MemberState):
        noise = state.rng.standard_normal((members, pairs, len(state.searchers[0].centre)))
        asked = [es.ask(s, noise[k], sigma) for k, s in enumerate(state.searchers)]
        points = [_es_point(state.problem.config, state.bases[k], u) for k, units in enumerate(asked) for u in units]
        return state._replace(asked=asked, noise=list(noise)), points

    def tell(state: MemberState, rows: list[dict]) -> MemberState:
        per_member = 2 * pairs + 1
        searchers = []
        for k, (searcher, w) in enumerate(zip(state.searchers, state.weights)):
            scores = np.array([state.scalarise(d, w) for d in rows[k * per_member : (k + 1) * per_member]])
            searchers.append(es.tell(searcher, state.asked[k], state.noise[k], scores, sigma, optimiser))
        return state._replace(searchers=searchers)

    return Method(init, ask, tell)


def cmaes_method(members: int, sigma: float = CMA_SIGMA) -> Method:
    """Builds CMA-ES on the same scalarisations: `members` CMAs sharing each generation's batch."""
    from cmaes import CMA

    def init(problem: Problem) -> MemberState:
        scalarise, weights, starts = _start(problem, members)
        dims = len(problem.config.varied)
        size = max(2, problem.batch // members)
        searchers = [
            CMA(
                mean=np.clip(sampling.to_cube(problem.config, problem.points[i]), 0.01, 0.99),
                sigma=sigma,
                bounds=np.tile([0.0, 1.0], (dims, 1)),
                seed=problem.seed + k,
                population_size=size,
            )
            for k, i in enumerate(starts)
        ]
        return MemberState(problem, scalarise, weights, [], searchers, np.random.default_rng(problem.seed), [], [])

    def ask(state: MemberState):
        asked = [np.array([cma.ask() for _ in range(cma.population_size)]) for cma in state.searchers]
        points = sampling.from_cube(state.problem.config, np.concatenate(asked))
        return state._replace(asked=asked), points

    def tell(state: MemberState, rows: list[dict]) -> MemberState:
        start = 0
        for cma, w, units in zip(state.searchers, state.weights, state.asked):
            scores = [state.scalarise(d, w) for d in rows[start : start + len(units)]]
            cma.tell(list(zip(units, scores)))  # the library's own state moves on
            start += len(units)
        return state

    return Method(init, ask, tell)
