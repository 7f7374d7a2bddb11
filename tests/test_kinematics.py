"""IK against the forward kinematics of the MuJoCo model compiled from MjSpec (MuJoCo C)."""

import mujoco
import numpy as np
import pytest

from wallbot_mjx.robot import gait, ik, spec
from wallbot_mjx.robot.design import Design, Params

# float32 IK vs MuJoCo's float64 kinematics over ~0.3 m of chain: a few micrometres.
POSITION_TOL_M = 2e-5


def random_design(rng) -> Design:
    return Design.baseline().replace(
        a1_m=rng.uniform(0.05, 0.11),
        a2_m=rng.uniform(0.05, 0.11),
        a3_m=rng.uniform(0.04, 0.08),
        a4_m=rng.uniform(0.04, 0.08),
        approach_angle_deg=rng.uniform(40, 80),
        standoff_m=rng.uniform(0.05, 0.09),
        body_length_m=rng.uniform(0.15, 0.25),
        body_width_m=rng.uniform(0.1, 0.2),
        cup_height_m=rng.uniform(0.008, 0.02),
        reach_fraction=rng.uniform(0.4, 0.8),
    )


def cup_faces_in_body_frame(design: Design, theta: np.ndarray) -> np.ndarray:
    """MuJoCo C forward kinematics: cup face sites relative to the torso, (4, 3)."""
    m = spec.compile_model(design)
    idx = spec.index(m)
    d = mujoco.MjData(m)
    d.qpos[idx.leg_qpos.reshape(-1)] = theta.reshape(-1)
    mujoco.mj_kinematics(m, d)
    return d.site_xpos[idx.cup_sites] - d.xpos[idx.torso_body]


@pytest.mark.parametrize("seed", range(6))
def test_ik_lands_each_cup_on_its_target(seed):
    rng = np.random.default_rng(seed)
    design = random_design(rng)
    p = Params.from_designs(design)
    # Targets around the stance footholds, lifted up to 2 cm: inside the workspace.
    feet = np.asarray(ik.stance_feet(p)) + np.column_stack(
        [rng.uniform(-0.02, 0.02, 4), rng.uniform(-0.02, 0.02, 4), rng.uniform(0.0, 0.02, 4)]
    )
    angles = ik.solve_legs(p, feet)
    assert np.all(np.asarray(angles.reachable))
    np.testing.assert_allclose(cup_faces_in_body_frame(design, np.asarray(angles.theta)), feet, atol=POSITION_TOL_M)


def test_forward_kinematics_matches_mujoco():
    design = random_design(np.random.default_rng(42))
    p = Params.from_designs(design)
    theta = np.asarray(ik.stance_angles(p)) + np.random.default_rng(1).uniform(-0.2, 0.2, (4, 4))
    ours = np.stack(
        [
            np.asarray(ik.hip_position(p, leg)) + _hip_to_body(leg, np.asarray(ik.forward(p, theta[leg])))
            for leg in range(4)
        ]
    )
    np.testing.assert_allclose(cup_faces_in_body_frame(design, theta), ours, atol=POSITION_TOL_M)


def _hip_to_body(leg, v):
    c, s = np.cos(ik.LEG_YAWS[leg]), np.sin(ik.LEG_YAWS[leg])
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])


@pytest.mark.parametrize("target", [(0.5, 0.0, -0.05), (0.001, 0.0, -0.05), (0.15, 0.0, -0.5), (0.15, 0.0, 0.3)])
def test_unreachable_targets_are_flagged_never_nan(target):
    p = Params.from_designs(Design.baseline())
    sol = ik.solve(p, 0, np.asarray(target, np.float32))
    assert not bool(sol.reachable)
    assert np.all(np.isfinite(np.asarray(sol.theta)))


def test_targets_beyond_the_servo_range_are_flagged():
    p = Params.from_designs(Design.baseline())
    feet = np.array(ik.stance_feet(p))
    # Straight in across the body: M1 would have to turn ~180° from its stance angle.
    feet[0, :2] = np.asarray(ik.hip_position(p, 0))[:2] - 0.15 * np.array(
        [np.cos(ik.LEG_YAWS[0]), np.sin(ik.LEG_YAWS[0])]
    )
    assert not bool(np.asarray(ik.solve_legs(p, feet).reachable)[0])


def test_gait_targets_stay_reachable_over_a_cycle():
    p = Params.from_designs(Design.baseline())
    for t in np.linspace(0.0, float(gait.timing(p).cycle), 97):
        assert np.all(np.asarray(ik.solve_legs(p, gait.command(p, t).feet).reachable)), t
