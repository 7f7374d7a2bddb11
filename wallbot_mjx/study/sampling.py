"""The designs of a sweep: the baseline as design 0, then draws from the design space.

Draws are points of the unit cube (random, Sobol or Latin hypercube, seeded) mapped onto
each varied field: a float range linearly (rounded to 6 significant digits, so that the
values read back from a CSV are the values simulated), an int range onto its whole
numbers, a list of choices onto equal slices. `grid` is the largest full factorial that
fits in the sample count instead. Points are plain field mappings, not yet validated:
a draw may make an invalid Design (a tube wall too thick for its width), which the sweep
records as an infeasible row.
"""

from __future__ import annotations

import itertools
import math
from typing import TYPE_CHECKING

import numpy as np
from scipy.stats import qmc

from wallbot_mjx.robot.design import Design

if TYPE_CHECKING:  # for annotations: a config is read by field, never built here
    from wallbot_mjx.study.config import SweepConfig


def base_point(config: SweepConfig) -> dict:
    """Returns the baseline with the sweep's fixed values: design 0, and what every draw starts from."""
    return {**Design.baseline().to_dict(), **config.fixed}


def points(config: SweepConfig) -> list[dict]:
    """Returns every design's field mapping: [0] the baseline with the fixed values, then the draws."""
    base = base_point(config)
    n = config.samples - 1
    if config.sampler == "grid":
        rows = _grid(config, n)
    else:
        rows = _draws(config, UNIT_CUBES[config.sampler](n, len(config.varied), config.seed))
    return [base] + [{**base, **dict(zip(config.varied, row))} for row in rows]


def from_cube(config: SweepConfig, cube: np.ndarray) -> list[dict]:
    """Maps unit-cube rows (n, len(config.varied)) to points, as the sweep maps its draws."""
    base = base_point(config)
    return [{**base, **dict(zip(config.varied, row))} for row in _draws(config, np.clip(cube, 0.0, 1.0 - 1e-12))]


def to_cube(config: SweepConfig, point: dict) -> np.ndarray:
    """Returns the unit-cube row of a point (inverse of from_cube).

    A choice lands at its slice's centre, a value outside its range at the nearer face.
    """
    row = []
    for f in config.varied:
        if f in config.choices:
            names = config.choices[f]
            row.append((names.index(point[f]) + 0.5) / len(names) if point[f] in names else 0.5)
        else:
            low, high = config.ranges[f]
            span = high - low + 1 if isinstance(low, int) else high - low
            row.append((point[f] - low + (0.5 if isinstance(low, int) else 0.0)) / span)
    return np.clip(np.array(row, float), 0.0, 1.0)


# n points in [0, 1)^dims for each seeded sampler. Sobol is drawn as a power of two, which
# keeps its balance properties, then cut to n.
UNIT_CUBES = {
    "random": lambda n, dims, seed: np.random.default_rng(seed).random((n, dims)),
    "sobol": lambda n, dims, seed: qmc.Sobol(dims, rng=seed).random_base2(max(0, math.ceil(math.log2(n))))[:n],
    "lhs": lambda n, dims, seed: qmc.LatinHypercube(dims, rng=seed).random(n),
}


def _draws(config: SweepConfig, cube: np.ndarray) -> list[tuple]:
    columns = [_scale(config, f, cube[:, j]) for j, f in enumerate(config.varied)]
    return list(zip(*columns))


def _scale(config: SweepConfig, field: str, u: np.ndarray) -> list:
    if field in config.choices:
        names = config.choices[field]
        return [names[min(int(x * len(names)), len(names) - 1)] for x in u]
    low, high = config.ranges[field]
    if isinstance(low, int):
        return [low + min(int(x * (high - low + 1)), high - low) for x in u]
    return [round_sig(low + x * (high - low)) for x in u]


def _grid(config: SweepConfig, n: int) -> list[tuple]:
    numeric = [f for f in config.varied if f in config.ranges]
    combos = math.prod(len(c) for c in config.choices.values())
    if combos * 2 ** len(numeric) > n:
        raise ValueError(
            f"samples: a grid over {', '.join(config.varied)} needs at least "
            f"{combos * 2 ** len(numeric) + 1} designs (the baseline included)"
        )
    levels = 2
    while numeric and combos * (levels + 1) ** len(numeric) <= n:
        levels += 1
    axes = [config.choices[f] if f in config.choices else _levels(config.ranges[f], levels) for f in config.varied]
    return list(itertools.product(*axes))


def _levels(bounds: tuple, count: int) -> list:
    low, high = bounds
    if isinstance(low, int):
        return sorted({int(round(x)) for x in np.linspace(low, high, count)})
    return [round_sig(x) for x in np.linspace(low, high, count)]


def round_sig(x: float) -> float:
    """Rounds x to 6 significant digits."""
    return float(f"{x:.6g}")
