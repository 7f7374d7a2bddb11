"""Any heading and turning in place, in MuJoCo C: the engine and a plain-MuJoCo replay of the export.

The reference is the gait's own plan, in closed form: with foothold feedback the body follows
it (a stride along the heading per cycle, the cycle's yaw), and three cups hold throughout.
"""

import json

import numpy as np
import pytest

from helpers import AGREEMENT, DURATION_S
from wallbot_mjx.engines import mujoco_c
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.export import layout, mjcf, replay
from wallbot_mjx.robot import gait
from wallbot_mjx.robot.design import Design, Params

FOLLOWING = Design.baseline().replace(foothold_feedback=1.0)
HEADINGS = (0.0, 90.0, 180.0, -90.0)
TURN_DEG_S = 3.0


def planned_speed(design: Design) -> float:
    return design.stride_m / float(gait.timing(Params.from_designs(design)).cycle)


@pytest.fixture(scope="module")
def walks() -> dict:
    designs = [FOLLOWING.replace(heading_deg=h) for h in HEADINGS]
    designs.append(FOLLOWING.replace(stride_m=0.0, turn_deg_s=TURN_DEG_S))
    out, _ = mujoco_c.simulate_batch(designs, [90.0], RunConfig(duration_s=DURATION_S))
    return {k: v[:, 0] for k, v in out.items()}


def test_every_heading_on_a_vertical_wall_follows_the_plan(walks):
    n = len(HEADINGS)
    assert (walks["min_attached_cups"] == 3).all() and not walks["fell"].any() and not walks["peeled"].any()
    # Measured 9.94-10.03 mm/s against the planned 10.0: the feedback takes out the servos' sag
    # to within a percent; 3 % leaves room for another CPU's contact noise.
    np.testing.assert_allclose(walks["speed_m_s"][:n], planned_speed(FOLLOWING), rtol=0.03)
    # Sideways 2e-5 m/s and 0.13 deg at worst here.
    assert np.abs(walks["lateral_drift_m_s"][:n]).max() < 3e-4
    assert np.abs(walks["heading_error_deg"][:n]).max() < 2.0
    np.testing.assert_allclose(
        walks["climb_speed_m_s"][:n], planned_speed(FOLLOWING) * np.cos(np.radians(HEADINGS)), atol=3e-4
    )


def test_turning_in_place_turns_at_the_rate_asked(walks):
    assert walks["min_attached_cups"][-1] == 3 and not walks["fell"][-1]
    # 3.165 deg/s for 3.0 here: the cups land where planned but the body rotates a little
    # further on its compliant servos (the IK turns each leg about the hip, the sag adds to it).
    assert walks["yaw_rate_deg_s"][-1] == pytest.approx(TURN_DEG_S, rel=0.1)
    assert abs(walks["climb_speed_m_s"][-1]) < 5e-4  # it stays in place (7e-5 m/s here)


@pytest.fixture(scope="module")
def exported(tmp_path_factory) -> dict:
    """The open-loop baseline descending, and turning in place, exported and replayed in plain MuJoCo."""
    designs = {
        "descend": Design.baseline().replace(heading_deg=180.0),
        "turn": Design.baseline().replace(stride_m=0.0, turn_deg_s=TURN_DEG_S),
    }
    out = {}
    for name, design in designs.items():
        folder = layout.write(tmp_path_factory.mktemp(name), mjcf.files(design, 90.0, DURATION_S))
        (predicted,) = json.loads((folder / layout.METRICS_JSON).read_text())
        (replayed,) = replay.replay_folder(folder)
        out[name] = predicted, replayed
    return out


def test_exported_descent_replays_in_plain_mujoco(exported):
    mjx, c = exported["descend"]
    for run in (mjx, c):
        assert run["min_attached_cups"] == 3 and run["fell"] is False and run["peeled"] is False
        # Open loop, the servos' sag (~6 mm/s on this wall) adds to the planned 10 mm/s downhill.
        assert run["speed_m_s"] > planned_speed(Design.baseline()) and run["climb_speed_m_s"] < 0
    assert c["speed_m_s"] == pytest.approx(mjx["speed_m_s"], rel=AGREEMENT["climb_speed_m_s"])
    assert c["mean_power_w"] == pytest.approx(mjx["mean_power_w"], rel=AGREEMENT["mean_power_w"])


def test_exported_turn_replays_in_plain_mujoco(exported):
    mjx, c = exported["turn"]
    for run in (mjx, c):
        assert run["min_attached_cups"] == 3 and run["fell"] is False and run["peeled"] is False
        assert run["yaw_rate_deg_s"] == pytest.approx(TURN_DEG_S, rel=0.1)
    # the engines' yaw rates agree as their speeds do (AGREEMENT)
    assert c["yaw_rate_deg_s"] == pytest.approx(mjx["yaw_rate_deg_s"], rel=AGREEMENT["climb_speed_m_s"])
    assert c["mean_power_w"] == pytest.approx(mjx["mean_power_w"], rel=AGREEMENT["mean_power_w"])
