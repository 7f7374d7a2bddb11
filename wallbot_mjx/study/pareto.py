"""Non-dominated sorting: Pareto ranks of designs over objectives to maximise or minimise.

A design dominates another when it is at least as good in every objective and better in
one. Rank 0 is the front (dominated by none); rank k is the front once ranks < k are
taken away. Equal designs share a rank. The ranks are moocore's (C; a 100 000-design search's
table in milliseconds, where a domination matrix would take tens of GB).
"""

from __future__ import annotations

import moocore
import numpy as np


def ranks(values: np.ndarray, maximize) -> np.ndarray:
    """Returns the Pareto rank of each row of `values` (n, k), int (n,); every value must be comparable (no NaN)."""
    values = np.asarray(values, float)
    if len(values) == 0:
        return np.zeros(0, int)
    return np.asarray(moocore.pareto_rank(values, maximise=[bool(m) for m in maximize]), int)


def hypervolume_2d(values: np.ndarray, maximize, reference) -> float:
    """Returns the area dominated by the points `values` (n, 2) and bounded by `reference` (2,).

    The larger, the better the front. Points that do not beat the reference add nothing.
    """
    sign = np.where(np.asarray(maximize, bool), 1.0, -1.0)
    pts = sign * np.asarray(values, float).reshape(-1, 2)  # both objectives to maximise
    ref = sign * np.asarray(reference, float)
    pts = pts[(pts > ref).all(axis=1)]
    area, height = 0.0, ref[1]
    for x, y in sorted(pts.tolist(), key=lambda p: -p[0]):  # sweep from the best first objective down
        if y > height:
            area += (x - ref[0]) * (y - height)
            height = y
    return area


def front(table: list[dict], objectives: dict[str, str] | None = None) -> list[dict]:
    """Returns the designs of rank 0, best first in the first objective, then the second, then design_id.

    By default: fastest first, then least power.
    """
    objectives = objectives or {"climb_speed_m_s": "max", "mean_power_w": "min"}
    sign = [-1.0 if sense == "max" else 1.0 for sense in objectives.values()]
    on_front = [d for d in table if d["pareto_rank"] == 0]
    return sorted(on_front, key=lambda d: (*(s * d[k] for s, k in zip(sign, objectives)), d["design_id"]))


def reference_point(table: list[dict], objectives: dict[str, str]) -> tuple[float, float]:
    """Returns a hypervolume reference for the feasible designs of `table`.

    That is 0 for an objective to maximise (a robot that does not climb adds nothing), the largest
    feasible value for one to minimise (1.0 where none is feasible).
    """
    feasible = [d for d in table if d["feasible"]]
    return tuple(
        0.0 if sense == "max" else max((float(d[k]) for d in feasible), default=1.0) for k, sense in objectives.items()
    )


def table_hypervolume(table: list[dict], objectives: dict[str, str], reference) -> float:
    """Returns the hypervolume of the feasible designs of `table` over `objectives` (0 where none is feasible)."""
    values = np.array([[d[k] for k in objectives] for d in table if d["feasible"]], float).reshape(-1, 2)
    return hypervolume_2d(values, [s == "max" for s in objectives.values()], reference)
