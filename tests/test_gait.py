"""The gait schedule: three cups hold at every instant, and the timing respects the vacuum."""

import jax
import numpy as np
import pytest

from wallbot_mjx.robot import adhesion, gait
from wallbot_mjx.robot.design import Design, Params

DESIGNS = [
    Design.baseline(),
    Design.baseline().replace(period_s=1.0, cup_diameter_m=0.07, n_pumps=1),
    Design.baseline().replace(stride_m=0.08, release_dwell_s=0.4, attach_dwell_s=0.0),
]


_commands = jax.jit(jax.vmap(gait.command, in_axes=(None, 0)))


def commands(p, times) -> gait.Command:
    """gait.command at each of times (n,), leaves with a leading (n,) axis, as numpy."""
    return gait.Command(*(np.asarray(x) for x in _commands(p, np.asarray(times, np.float32))))


def held(p, times) -> np.ndarray:
    """(n, 4) cups the schedule keeps on the wall with the valve open at times (n,)."""
    cmd = commands(p, times)
    return cmd.valve_open & (cmd.feet[..., 2] <= -float(p.cup_press_m) + 1e-9)


@pytest.mark.parametrize("design", DESIGNS)
def test_schedule_keeps_three_cups_attached(design):
    p = Params.from_designs(design)
    cycle = float(gait.timing(p).cycle)
    times = np.linspace(gait.PRESS_RAMP_S, 2 * cycle, 801)
    assert (held(p, times).sum(axis=1) >= 3).all()
    loaded = commands(p, times).loaded.sum(axis=1)
    assert ((loaded == 3) | (times % (cycle / 4) == 0)).all()


@pytest.mark.parametrize("design", DESIGNS)
def test_attach_dwell_waits_for_the_vacuum(design):
    p = Params.from_designs(design)
    timing = gait.timing(p)
    # From the vacuum dynamics the rollout steps: a cup sealed for the attach dwell reaches LOAD_VACUUM.
    vacuum, open_ = np.zeros(4), np.ones(4, bool)
    for _ in range(int(np.ceil(float(timing.attach) / 1e-4))):
        vacuum = adhesion.update_vacuum(p, vacuum, open_, open_, 1e-4)
    assert float(vacuum[0]) >= adhesion.LOAD_VACUUM - 1e-4
    assert float(timing.swing) >= gait.MIN_SWING_S - 1e-6


HEADINGS = [Design.baseline().replace(heading_deg=h) for h in (90.0, 180.0, -135.0)] + [
    Design.baseline().replace(stride_m=0.0, turn_deg_s=3.0),
    Design.baseline().replace(heading_deg=45.0, turn_deg_s=-2.0),
]


@pytest.mark.parametrize("design", DESIGNS + HEADINGS)
def test_body_travels_one_stride_along_the_heading_per_cycle_and_feet_keep_their_mean(design):
    p = Params.from_designs(design)
    cycle = float(gait.timing(p).cycle)
    heading = np.radians(design.heading_deg)
    # float32 arithmetic of a few slots: 1e-6 m
    np.testing.assert_allclose(
        np.asarray(gait.command(p, 3 * cycle).body_xy),
        3 * design.stride_m * np.array([np.sin(heading), np.cos(heading)]),
        atol=1e-6,
    )
    assert float(gait.command(p, 3 * cycle).body_yaw) == pytest.approx(
        np.radians(3 * cycle * design.turn_deg_s), abs=1e-6
    )
    mean_feet = commands(p, np.linspace(0, cycle, 400, endpoint=False)).feet.mean(axis=0)
    # The feet swing +-3/8 of a stride (or of the cycle's turn at the hip) about the nominal
    # foothold; sampling 400 instants of one smoothstep cycle leaves ~1 mm on the mean.
    np.testing.assert_allclose(mean_feet[:, :2], np.asarray(gait.ik.stance_feet(p))[:, :2], atol=2e-3)


@pytest.mark.parametrize("design", HEADINGS)
def test_every_heading_and_turn_keeps_three_cups_attached(design):
    p = Params.from_designs(design)
    cycle = float(gait.timing(p).cycle)
    assert (held(p, np.linspace(gait.PRESS_RAMP_S, 2 * cycle, 401)).sum(axis=1) >= 3).all()


def on_wall(cmd: gait.Command) -> np.ndarray:
    """(n, 4, 2) where the gait puts each cup on the wall: the body-frame targets placed by the
    planned body pose (forward kinematics of the body in the wall plane)."""
    c, s = np.cos(cmd.body_yaw)[:, None], np.sin(cmd.body_yaw)[:, None]
    x, y = cmd.feet[..., 0], cmd.feet[..., 1]
    return cmd.body_xy[:, None] + np.stack([c * x - s * y, s * x + c * y], axis=-1)


@pytest.mark.parametrize("design", [DESIGNS[0]] + HEADINGS)
def test_cups_that_hold_stay_put_on_the_wall(design):
    """While a cup must hold it does not move on the wall, whatever the body's heading or turn:
    the stance legs carry the body, they do not drag their cups."""
    p = Params.from_designs(design)
    cycle = float(gait.timing(p).cycle)
    cmd = commands(p, np.linspace(gait.PRESS_RAMP_S, 2 * cycle, 301))
    places, loaded = on_wall(cmd), cmd.loaded
    for leg in range(4):
        runs = np.split(np.arange(len(loaded)), np.flatnonzero(np.diff(loaded[:, leg].astype(int))) + 1)
        for run in runs:
            if loaded[run[0], leg]:
                # float32 rotations of ~0.2 m vectors: 1e-6 m
                np.testing.assert_allclose(
                    places[run, leg],
                    np.broadcast_to(places[run[0], leg], (len(run), 2)),
                    atol=2e-6,
                    err_msg=f"leg {leg}",
                )


@pytest.mark.parametrize("design", DESIGNS)
def test_the_gait_without_rotations_is_the_gait_of_a_design_that_does_not_turn(design):
    """command(turning=False), which the MuJoCo C engine asks for where no design turns, leaves out
    rotations by a yaw that is 0: the same commands but for float32 rounding, as XLA fuses the
    shorter program otherwise (measured: 2.4e-6 rad at most in the servo angles of 160 designs x
    6 000 steps, so ~1e-7 m on feet ~0.1 m out; the body's place to 1 ulp); the same schedule."""
    p, times = Params.from_designs(design), np.arange(0.0, 12.0, 0.01, dtype=np.float32)
    with_turns = commands(p, times)
    without = jax.jit(jax.vmap(lambda t: gait.command(p, t, turning=False)))(times)
    np.testing.assert_allclose(without.feet, with_turns.feet, atol=1e-6)
    np.testing.assert_allclose(without.body_xy, with_turns.body_xy, rtol=1e-6, atol=1e-9)
    for field in ("valve_open", "loaded", "body_yaw"):
        np.testing.assert_array_equal(getattr(without, field), getattr(with_turns, field), err_msg=field)
