"""Pareto ranks against brute-force dominance, and the front of designs.csv among feasible designs."""

import numpy as np
import pytest

from wallbot_mjx.engines.fold import METRICS
from wallbot_mjx.robot.design import Design
from wallbot_mjx.study import config, pareto, tables


def brute_front(values, maximize) -> set[int]:
    """Indices of rows that no other row dominates, straight from the definition."""
    sign = np.where(maximize, 1.0, -1.0)
    v = values * sign
    return {
        i
        for i in range(len(v))
        if not any(np.all(v[j] >= v[i]) and np.any(v[j] > v[i]) for j in range(len(v)) if j != i)
    }


def brute_ranks(values, maximize) -> np.ndarray:
    """Peel fronts one at a time with the brute-force front."""
    rank, left, level = np.full(len(values), -1), list(range(len(values))), 0
    while left:
        for i in brute_front(values[left], maximize):
            rank[left[i]] = level
        left = [i for i in left if rank[i] < 0]
        level += 1
    return rank


@pytest.mark.parametrize("seed", range(5))
def test_ranks_match_brute_force(seed):
    rng = np.random.default_rng(seed)
    values = rng.random((60, 2))
    values[:10] = values[10:20]  # exact ties
    values[20:30, 0] = values[30:40, 0]  # ties in one objective
    values = np.round(values, 1 + seed % 2)  # coarse grids make many ties
    maximize = [True, False]
    ranks = pareto.ranks(values, maximize)
    assert set(np.flatnonzero(ranks == 0)) == brute_front(values, maximize)
    np.testing.assert_array_equal(ranks, brute_ranks(values, maximize))


def test_small_cases():
    assert list(pareto.ranks(np.array([[1.0, 5.0], [2.0, 5.0], [2.0, 4.0], [3.0, 9.0]]), [True, False])) == [2, 1, 0, 0]
    assert list(pareto.ranks(np.array([[1.0, 1.0], [1.0, 1.0]]), [True, False])) == [0, 0]
    assert list(pareto.ranks(np.zeros((0, 2)), [True, False])) == []


def _row(design_id, speed, power, feasible, angle):
    metrics = {m: np.float32(1.0) for m in METRICS}
    metrics.update(fell=False, peeled=False, reachable=True, finite=True, climb_speed_m_s=speed, mean_power_w=power)
    return {
        "design_id": design_id,
        "inclination_deg": angle,
        **Design.baseline().to_dict(),
        **metrics,
        "feasible": feasible,
        "reason": "" if feasible else "fell",
    }


def two_angle_config(**extra):
    """Returns a sweep config at 0 and 90 deg over one field, with `extra` keys of the sweep file."""
    return config.parse(
        {
            "name": "t",
            "samples": 2,
            "sampler": "random",
            "inclinations_deg": [0, 90],
            "duration_s": 8.0,
            "design": {"a1_m": [0.05, 0.09]},
            **extra,
        }
    )


def test_design_ranks_only_among_feasible_designs():
    cfg = two_angle_config()
    rng = np.random.default_rng(0)
    n = 40
    speeds, powers = rng.random((n, 2)), 10 + rng.random((n, 2))
    feasible = rng.random(n) > 0.3
    rows = [
        _row(i, float(speeds[i, k]), float(powers[i, k]), bool(feasible[i]) or k == 0, angle)
        for i in range(n)
        for k, angle in enumerate(cfg.inclinations_deg)
    ]
    table = tables.designs(rows, cfg)
    assert [d["feasible"] for d in table] == list(feasible)  # infeasible at one angle: infeasible
    assert all(d["pareto_rank"] is None for d in table if not d["feasible"])
    ids = np.flatnonzero(feasible)
    means = np.stack([speeds.mean(1), powers.mean(1)], 1)[ids].astype(np.float32)
    expected = brute_ranks(means, [True, False])
    assert [table[i]["pareto_rank"] for i in ids] == list(expected)
    front = pareto.front(table)
    assert {d["design_id"] for d in front} == {int(ids[i]) for i in brute_front(means, [True, False])}
    assert [d["climb_speed_m_s"] for d in front] == sorted((d["climb_speed_m_s"] for d in front), reverse=True)
    # on a front of two objectives, faster costs more
    assert [d["mean_power_w"] for d in front] == sorted((d["mean_power_w"] for d in front), reverse=True)


def test_worst_aggregate_and_flags():
    cfg = two_angle_config(aggregate="worst")
    rows = [_row(0, 0.02, 10.0, True, 0.0), _row(0, 0.01, 30.0, True, 90.0)]
    rows[1].update(fell=True, reachable=False, min_adhesion_margin=1.2, peak_torque_ratio=0.9)
    (design,) = tables.designs(rows, cfg)
    assert design["climb_speed_m_s"] == np.float32(0.01) and design["mean_power_w"] == 30.0
    assert design["fell"] and not design["reachable"]
    assert design["min_adhesion_margin"] == np.float32(1.0) and design["peak_torque_ratio"] == np.float32(1.0)
    assert design["mass_kg"] == 1.0  # a property of the design: averaged


def test_every_metric_has_an_aggregate():
    assert list(tables.WORSE) == list(METRICS)
