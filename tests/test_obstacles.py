"""Obstacles across the path (robot/terrain.py): the gait's footholds checked against the MuJoCo
scene's own geometry (ray casts), its swing over a step against forward kinematics, and the
crossing itself in MuJoCo C: the baseline crosses a 20 mm step that a shorter-legged design,
which climbs a flat wall, cannot.
"""

import jax
import mujoco
import numpy as np
import pytest

from wallbot_mjx.engines import fold, mjx, mujoco_c
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.robot import gait, ik, spec
from wallbot_mjx.robot.design import Design, Params
from wallbot_mjx.robot.geometry import hip_position

STEP_M = 0.02
# Foothold feedback on (the paper's robot has encoders): open loop, the body lags its plan by a
# growing distance at 90 deg and the footholds planned on the wall are not where its cups land.
CROSSER = Design.baseline().replace(foothold_feedback=1.0, obstacle="step", obstacle_height_m=STEP_M)
# Link a3 lifts the cup (eq. (3)): at 12 mm this design lifts a cup at most 18 mm above its stance, so
# its own lift is 12 mm, and it cannot lift a cup onto the step.
SHORT = CROSSER.replace(a3_m=0.012, lift_height_m=0.012)
CROSSING_S = 52.0  # the baseline's rear cups clear the step after ~47 s at 10 mm/s


def _wall_scene(design: Design):
    """The MuJoCo C scene of `design` with every robot geom out of ray group 0: rays see the wall only."""
    m = spec.mujoco_c_spec(design, 90.0).compile()
    walls = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name) for name in ("wall", "obstacle")]
    m.geom_group[:] = 5
    m.geom_group[[g for g in walls if g >= 0]] = 0
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return m, d


def _ray_height(m: mujoco.MjModel, d: mujoco.MjData, xy) -> float:
    """The height of the scene's wall (plane or obstacle) under wall point xy, by MuJoCo's ray cast."""
    geomid = np.zeros(1, np.int32)
    group = np.array([1, 0, 0, 0, 0, 0], np.uint8)
    return 1.0 - mujoco.mj_ray(m, d, np.array([xy[0], xy[1], 1.0]), np.array([0.0, 0.0, -1.0]), group, 1, -1, geomid)


def test_footholds_lie_on_flat_patches_of_the_scene():
    """Every stance cup target of a run over the step, checked against the MuJoCo scene's wall by ray
    casts (the scene's geometry, not terrain.py): the target's height is the wall's under it (less
    the press), and the wall is level under the whole cup face."""
    p = Params.from_designs(CROSSER)
    m, d = _wall_scene(CROSSER)
    radius = CROSSER.cup_diameter_m / 2
    slot = float(gait.timing(p).slot)
    rim = radius * np.array([[0, 1], [0, -1], [1, 0], [-1, 0]])  # heading 0: +y along the path
    checked_top = checked_low = 0
    for t in np.arange(0.0, 60.0, slot) + 0.9 * slot:  # late in each slot: every cup is down
        cmd = gait.command(p, t)
        stance = np.asarray(cmd.loaded)  # the legs in stance
        feet = np.asarray(cmd.feet, np.float64)
        body = np.asarray(cmd.body_xy, np.float64)
        ground = [_ray_height(m, d, body + feet[leg, :2]) for leg in range(ik.N_LEGS)]
        # The body's planned height: its stand-off above the mean of its footholds.
        body_z = CROSSER.standoff_m + np.mean(ground)
        for leg in np.flatnonzero(stance):
            at = body + feet[leg, :2]
            # 1e-6 m: float32 targets against float64 ray casts
            assert body_z + feet[leg, 2] == pytest.approx(ground[leg] - CROSSER.cup_press_m, abs=1e-6)
            for offset in rim:  # the wall under the rim is at the same height: the lip can seal
                assert _ray_height(m, d, at + offset) == pytest.approx(ground[leg], abs=1e-9)
            checked_top += ground[leg] > STEP_M / 2
            checked_low += ground[leg] < STEP_M / 2
    assert checked_top > 20 and checked_low > 20  # the run put cups on both levels


def _crossing_swing(design: Design):
    """The first front leg's swing onto the step: (params, its targets (60, 3) in the body frame, the leg)."""
    p = Params.from_designs(design)
    tm = gait.timing(p)
    leg = gait.SWING_ORDER[1]  # front-right swings in the second slot, onto the step (its foothold is past it)
    times = float(tm.slot) + float(tm.release) + np.linspace(0.0, float(tm.swing), 60)
    feet = np.stack([np.asarray(gait.command(p, t).feet[leg]) for t in times])
    return p, feet, leg


def test_the_baseline_reaches_over_the_step_and_the_short_design_cannot():
    """The swing over the step against forward kinematics (ik.forward, the chain link by link, not
    eq. (1)-(4)): the baseline's IK angles put the cup on every target, up to the step's height plus
    the lift; the short design's nearest angles leave its cup below the step while it must pass over
    the edge."""
    p, feet, leg = _crossing_swing(CROSSER)
    hip = np.asarray(hip_position(p, leg))
    reached = []
    for target in feet:
        local = ik.body_to_hip(leg, target - hip)
        sol = ik.solve(p, leg, local)
        assert bool(sol.reachable)
        reached.append(np.asarray(ik.forward(p, sol.theta)))
    # 1e-5 m: float32 trigonometry over ~0.2 m of links
    np.testing.assert_allclose(np.array(reached), np.asarray(jax.vmap(lambda f: ik.body_to_hip(leg, f - hip))(feet)),
                               atol=1e-5)
    apex = feet[:, 2].max() + CROSSER.standoff_m  # above the wall plane: the body has not risen yet
    assert apex >= STEP_M + CROSSER.lift_height_m - 1e-6

    p, feet, leg = _crossing_swing(SHORT)
    hip = np.asarray(hip_position(p, leg))
    highest = -np.inf
    for target in feet:
        sol = ik.solve(p, leg, ik.body_to_hip(leg, target - hip))
        highest = max(highest, float(ik.forward(p, sol.theta)[2]))
    # The body rises at most a quarter of the step while this first cup moves onto it (the mean of
    # four footholds, the others still low): even so the short design's cup stays below the top.
    assert highest + SHORT.standoff_m + STEP_M / 4 < STEP_M


def test_a_cup_seals_only_on_a_flat_patch():
    p = Params.from_designs(CROSSER.replace(obstacle_at_m=0.25))
    r = CROSSER.cup_diameter_m / 2
    level = np.ones(4)
    faces = np.array([[0.0, 0.10, 0.001], [0.0, 0.30, STEP_M + 0.001], [0.0, 0.25 + r / 2, STEP_M],
                      [0.0, 0.30, STEP_M + 0.005]])
    # low and clear of the edge; on the top; straddling the edge; 5 mm above the top (past the 2 mm lip)
    np.testing.assert_array_equal(np.asarray(fold.sealed_on_wall(p, faces, level)), [True, True, False, False])
    crack = Params.from_designs(CROSSER.replace(obstacle="crack", obstacle_height_m=0.0, obstacle_width_m=0.03))
    faces = np.array([[0.0, 0.26, 0.0], [0.0, 0.25 + 0.03 + r + 0.001, 0.0], [0.0, 0.25 - r - 0.001, 0.0],
                      [0.0, 0.25, 0.0]])
    # over the crack; past it; before it; straddling its near edge
    np.testing.assert_array_equal(np.asarray(fold.sealed_on_wall(crack, faces, level)), [False, True, True, False])


def test_no_obstacle_leaves_the_scene_alone():
    m = spec.mujoco_c_spec(Design.baseline(), 90.0).compile()
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "obstacle") == -1
    assert m.npair == 9  # the body plate and 4 x (cup, seal) against the wall, as before obstacles


@pytest.mark.parametrize("changes, message", [
    ({"obstacle": "wall"}, "obstacle: unknown choice"),
    ({"obstacle": "step"}, "obstacle_height_m: a step needs a height > 0"),
    ({"obstacle": "ridge", "obstacle_height_m": 0.02}, "obstacle_width_m: a ridge needs a width > 0"),
    ({"obstacle_at_m": -0.1}, "obstacle_at_m: must be >= 0"),
])
def test_bad_obstacles_are_refused(changes, message):
    with pytest.raises(ValueError, match=message):
        Design.from_dict(changes)


def test_the_mjx_engines_refuse_obstacles():
    with pytest.raises(ValueError, match="--engine mujoco_c"):
        mjx.simulate_batch([CROSSER], [90.0], RunConfig(duration_s=1.0))


def test_the_baseline_crosses_a_20_mm_step_the_short_design_cannot():
    """MuJoCo C at 90 deg: the baseline crosses; the short design climbs the flat wall, but falls at the step."""
    out, _ = mujoco_c.simulate_batch([CROSSER, SHORT, SHORT.replace(obstacle="none")], [90.0],
                                     RunConfig(duration_s=CROSSING_S))
    crossed, short, flat = ({k: np.asarray(v)[i, 0] for k, v in out.items()} for i in range(3))
    assert crossed["crossed"] and not crossed["fell"] and crossed["min_attached_cups"] == 3
    # obstacle_at_m is measured from the body's centre: 0.25 m puts the step 14 mm ahead of the front
    # cups, which reach it in the first gait cycle (terrain.crossing_places)
    assert 0.0 < crossed["obstacle_reached_s"] < float(gait.timing(Params.from_designs(CROSSER)).cycle)
    # The gait's plan over the same distance takes 47.1 s; measured 47.4 s. 2 s: about half a gait
    # cycle, more than the body's lag behind its plan changes over the crossing.
    assert 0.0 < crossed["crossing_delay_s"] < 2.0
    assert flat["crossed"] and flat["climb_speed_m_s"] > 0.009  # it climbs at its plan's 10 mm/s
    assert not short["crossed"] and np.isnan(short["crossing_time_s"])
    assert set(fold.METRICS) == set(out)
