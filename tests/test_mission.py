"""Missions: a sweep file's [[mission]] legs, each run with its fields, summed into mission time
and energy; broken legs fail before anything runs."""

import copy
import functools

import numpy as np
import pytest

from helpers import fake_evaluate
from wallbot_mjx.engines import mujoco_c
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.robot import gait
from wallbot_mjx.robot.design import Design, Params
from wallbot_mjx.study import config, mission, pareto, sweep, tables

LEGS = [
    {"name": "up", "inclination_deg": 90, "distance_m": 1.0, "surface": "painted_steel"},
    {"name": "turn", "inclination_deg": 90, "turn_deg": -30, "turn_deg_s": 2.0},
    {"name": "across", "inclination_deg": 45, "distance_m": 0.5, "surface": "glass", "heading_deg": 90},
]
MISSION = {
    "name": "m",
    "samples": 20,
    "sampler": "sobol",
    "duration_s": 10.0,
    "chunk_size": 8,
    "design": {"stride_m": [0.02, 0.06], "period_s": [3.0, 5.0]},
    "mission": LEGS,
}
SLOW_BELOW_STRIDE_M = 0.025  # the fake engine has these designs go nowhere


def fake_missions(designs, inclinations_deg, cfg, calls):
    """test_sweep's fake engine, with speed along the heading and a yaw rate: the design's turn
    rate, a stride's worth of travel per period (none below SLOW_BELOW_STRIDE_M)."""
    calls.append([(d.surface, d.heading_deg, d.stride_m, d.turn_deg_s) for d in designs])
    out, _ = fake_evaluate(designs, inclinations_deg, cfg)
    stride = np.array([d.stride_m for d in designs])[:, None]
    period = np.array([d.period_s for d in designs])[:, None]
    out["speed_m_s"] = np.where(stride >= SLOW_BELOW_STRIDE_M, stride / period, 0.0).astype(np.float32)
    out["yaw_rate_deg_s"] = np.array([d.turn_deg_s for d in designs], np.float32)[:, None]
    out["min_adhesion_margin"] = np.full_like(out["speed_m_s"], 10.0)  # none slips: only advancing decides
    out["fell"] = out["peeled"] = np.zeros_like(out["fell"])
    out["crossed"] = np.ones_like(out["fell"])  # a flat wall: nothing to cross
    out["crossing_delay_s"] = np.full_like(out["speed_m_s"], np.nan)
    return out, None


@pytest.fixture(scope="module")
def fake_mission(tmp_path_factory):
    cfg, calls = config.parse(MISSION), []
    out = tmp_path_factory.mktemp("mission")
    table = sweep.run_sweep(cfg, out, evaluate=functools.partial(fake_missions, calls=calls))
    return cfg, out, table, calls


def test_each_leg_runs_with_its_fields(fake_mission):
    cfg, _, _, calls = fake_mission
    assert cfg.inclinations_deg == (90.0, 90.0, 45.0) and cfg.objectives == mission.OBJECTIVES
    seen = {call for batch in calls for call in batch}
    assert {(s, h) for s, h, _, _ in seen} == {("painted_steel", 0.0), ("painted_wall", 0.0), ("glass", 90.0)}
    turns = {(stride, rate) for _, _, stride, rate in seen if rate != 0}
    assert turns == {(0.0, -2.0)}  # a turn in place: no stride, the rate signed as the turn


def test_mission_time_and_energy_are_the_legs_sums(fake_mission):
    cfg, out, table, _ = fake_mission
    rows = [tables.typed(r) for r in tables.read_csv(out / "results.csv")]
    assert list(rows[0]) == list(tables.columns(cfg)[0])
    for design in table:
        if not tables.is_simulated(design):
            continue
        mine = sorted((r for r in rows if r["design_id"] == design["design_id"]), key=lambda r: r["leg"])
        speed = design["stride_m"] / design["period_s"]
        if design["stride_m"] < SLOW_BELOW_STRIDE_M:
            assert not design["feasible"] and "does not get through on legs 0, 2" in design["reason"]
            assert design["mission_time_s"] == np.inf
            continue
        # closed form: distance / speed on each straight leg, angle / rate on the turn (float32 cells)
        expected = [1.0 / speed, 30.0 / 2.0, 0.5 / speed]
        np.testing.assert_allclose([r["leg_time_s"] for r in mine], expected, rtol=1e-6)
        np.testing.assert_allclose(
            [r["leg_energy_j"] for r in mine], np.array(expected) * [r["mean_power_w"] for r in mine], rtol=1e-6
        )
        assert design["mission_time_s"] == pytest.approx(sum(expected), rel=1e-6)
    front = tables.read_csv(out / "pareto.csv")
    assert front and [float(r["mission_time_s"]) for r in front] == sorted(float(r["mission_time_s"]) for r in front)
    assert [int(r["design_id"]) for r in front] == [d["design_id"] for d in pareto.front(table, cfg.objectives)]
    assert (out / "plots" / "legs.png").stat().st_size > 0 and (out / "plots" / "pareto.png").exists()


def broken(change) -> dict:
    data = copy.deepcopy(MISSION)
    change(data)
    return data


@pytest.mark.parametrize(
    "data, message",
    [
        (
            broken(lambda d: d.update(inclinations_deg=[90])),
            "inclinations_deg: give the climb angles, or a [[mission]]",
        ),
        (broken(lambda d: d.update(mission=[])), "mission: expected one [[mission]] table per leg"),
        (broken(lambda d: d["mission"][0].update(speed=1)), "mission[0].speed: unknown key"),
        (broken(lambda d: d["mission"][0].pop("inclination_deg")), "mission[0].inclination_deg: required key"),
        (
            broken(lambda d: d["mission"][0].update(turn_deg=5)),
            "mission[0]: give distance_m (a straight leg) or turn_deg",
        ),
        (broken(lambda d: d["mission"][1].pop("turn_deg_s")), "mission[1].turn_deg_s: a turn needs its yaw rate"),
        (broken(lambda d: d["mission"][1].update(heading_deg=90)), "mission[1].heading_deg: a turn in place sets no"),
        (broken(lambda d: d["mission"][0].update(distance_m=-1)), "mission[0].distance_m: must be >= 0.0"),
        (broken(lambda d: d["mission"][0].update(distance_m=0)), "mission[0]: a leg must go somewhere"),
        (broken(lambda d: d["mission"][0].update(surface="ice")), "mission[0].surface: unknown choice 'ice'"),
        (broken(lambda d: d["mission"][0].update(inclination_deg=200)), "mission[0].inclination_deg: must be <= 180"),
        (broken(lambda d: d["mission"][0].update(payload_kg=-1.0)), "mission[0]: payload_kg: must be >= 0"),
        (
            broken(lambda d: d.update(objectives={"climb_speed_m_s": "max", "mean_power_w": "min"})),
            "objectives: a mission sweep optimises mission_time_s",
        ),
    ],
)
def test_broken_missions_fail_before_anything_runs(data, message):
    with pytest.raises(ValueError) as err:
        config.parse(data)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_a_mission_in_mujoco_c_takes_the_planned_time():
    """Two legs of the baseline with foothold feedback on a vertical wall, in MuJoCo C: its legs'
    times follow the gait's plan (a stride per cycle; the turn at its rate)."""
    design = Design.baseline().replace(foothold_feedback=1.0)
    legs = mission.parse(
        [{"inclination_deg": 90, "distance_m": 0.1}, {"inclination_deg": 90, "turn_deg": 10, "turn_deg_s": 3.0}],
        lambda where, value, low, high: float(value),
        lambda where, key, value: value,
    )
    out = mission.simulate([design], legs, RunConfig(duration_s=12.0), mujoco_c.simulate_batch)
    planned = design.stride_m / float(gait.timing(Params.from_designs(design)).cycle)
    # tests/test_headings.py: the speed within 3 % of the plan, the yaw rate within 10 %
    assert out["leg_time_s"][0, 0] == pytest.approx(0.1 / planned, rel=0.03)
    assert out["leg_time_s"][0, 1] == pytest.approx(10.0 / 3.0, rel=0.1)
    assert out["leg_energy_j"][0] == pytest.approx(out["leg_time_s"][0] * out["mean_power_w"][0], rel=1e-6)


def test_a_mission_folder_reads_back_and_refuses_the_robust_re_run(fake_mission):
    """config.of_folder gives back the legs; report --robust's re-runs vary the climb angles,
    which a mission's legs fix: refused in one line, not a traceback."""
    from wallbot_mjx.study import search

    cfg, out, _, _ = fake_mission
    assert config.of_folder(out).mission == cfg.mission
    with pytest.raises(ValueError, match="mission sweep"):
        search.reevaluate_folder(out, fake_evaluate)


def test_a_mission_report_ranks_by_the_mission_objectives(fake_mission):
    """The front was chosen by time and energy: the report says so, not by climb speed."""
    from wallbot_mjx.export import report

    _, out, _, _ = fake_mission
    text = report.render(out)
    assert "by `mission_time_s`" in text and "better on `mission_energy_j` (lower is better)" in text
    assert "by climb speed" not in text
