"""The paper's climber gait (Sec. II.4) as a pure function of (design, time).

A cycle has four slots, one per leg in SWING_ORDER. In its slot a leg vents its cup
(release dwell), lifts, swings up by the stride while the three attached legs push the
body up by a quarter stride, places the cup and pumps it down (attach dwell). The attach
dwell is never shorter than the time the vacuum needs to reach adhesion.LOAD_VACUUM, so
the next leg lets go only once the new cup can take its share: three cups hold at all times.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import jax.numpy as jnp

from wallbot_mjx.robot import adhesion, ik

if TYPE_CHECKING:  # for annotations: Params is read by field (duck-typed pytree), never built here
    from wallbot_mjx.robot.design import Params

SWING_ORDER = (3, 0, 2, 1)  # rear-right, front-right, rear-left, front-left (crawl order)
SLOT_OF_LEG = tuple(SWING_ORDER.index(leg) for leg in range(ik.N_LEGS))
PRESS_RAMP_S = 0.2  # the cups are pressed on gradually at start-up, without a jolt
GRAVITY_RAMP_S = 0.3  # the robot is let go on the wall gradually, not dropped onto its cups
MIN_SWING_S = 0.2  # a hobby servo needs ~0.1 s for the swing's ~30°; the slot stretches to keep this


class Timing(NamedTuple):
    """Durations of one slot's phases, s (scalars)."""

    release: jnp.ndarray
    swing: jnp.ndarray
    attach: jnp.ndarray

    @property
    def slot(self):
        return self.release + self.swing + self.attach

    @property
    def cycle(self):
        return 4 * self.slot


class Command(NamedTuple):
    """What the gait asks for at one instant."""

    feet: jnp.ndarray  # (4, 3) cup face targets in the body frame, body parallel to the wall
    valve_open: jnp.ndarray  # (4,) bool
    loaded: jnp.ndarray  # (4,) bool: the cup is in stance with its vacuum up, it must hold
    body_advance: jnp.ndarray  # () commanded up-slope travel of the body since t = 0


def timing(p: Params) -> Timing:
    """The dwells follow the effector: attach until it can hold, release until it has let go."""
    attach = jnp.maximum(p.attach_dwell_s, adhesion.load_wait_s(p))
    release = jnp.maximum(p.release_dwell_s, adhesion.release_wait_s(p))
    slot = jnp.maximum(p.period_s / 4, release + attach + MIN_SWING_S)
    return Timing(release, slot - release - attach, attach)


def smoothstep(x):
    x = jnp.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _slot(p: Params, t):
    """(timing, slot index k, time into the slot, swing phase: 0 at lift-off, 1 at touch-down)."""
    tm = timing(p)
    k = jnp.floor(t / tm.slot)
    tau = t - k * tm.slot
    return tm, k, tau, (tau - tm.release) / tm.swing


def planned_body_xy(p: Params, t) -> jnp.ndarray:
    """(2,) where the gait has the body in the wall plane at time t: a quarter stride up-slope per slot."""
    _, k, _, phase = _slot(p, t)
    return jnp.stack([0.0 * t, p.stride_m * (k + smoothstep(phase)) / 4])


def command(p: Params, t, body_error=None) -> Command:
    """The gait at time t (scalar, s).

    body_error (2,), optional: the body's measured in-plane position minus where the gait has
    it (x, up-slope y), from encoders or an IMU. With p.foothold_feedback > 0 the moving leg
    aims that share of it off, so its cup lands on the foothold planned on the wall rather
    than one shifted by the body's sag; the correction comes in over the release dwell and
    goes out over the attach dwell, and the attached legs keep the plan, which pushes the
    body back onto its path."""
    tm, k, tau, phase = _slot(p, t)
    advance = smoothstep(phase)  # swing progress along the wall
    lift = jnp.where((phase > 0) & (phase < 1), jnp.sin(jnp.pi * jnp.clip(phase, 0.0, 1.0)), 0.0)
    current = jnp.mod(k, 4)
    press = _press(p, t)
    body_quarters = k + advance
    feet, valve, loaded = [], [], []
    for leg in range(ik.N_LEGS):
        j = SLOT_OF_LEG[leg]
        mine = current == j
        # Completed swings of this leg minus the body's travel, both in strides, centred on
        # the nominal foothold over a cycle (the mean of the first two terms is (1.5 - j) / 4).
        swings = jnp.floor((k - j + 3) / 4) + jnp.where(mine, advance, 0.0)
        offset_y = p.stride_m * (swings - body_quarters / 4 - (1.5 - j) / 4)
        height = jnp.where(mine, lift, 0.0) * (p.lift_height_m + press) - press
        feet.append(jnp.stack([0.0 * t, offset_y, height]))
        venting = mine & (tau < tm.release + tm.swing)
        valve.append(~venting)
        loaded.append(~mine)
    feet = ik.stance_feet(p) + jnp.stack(feet)
    if body_error is not None:
        # in over the release (the cup still holds), out over the attach dwell (it seats)
        engaged = smoothstep(tau / tm.release) * (1.0 - smoothstep((tau - tm.release - tm.swing) / tm.attach))
        weight = p.foothold_feedback * engaged * ~jnp.stack(loaded)  # (4,) the moving leg only
        shift = jnp.stack([body_error[0], body_error[1], 0.0 * body_error[0]])
        feet = feet - weight[:, None] * shift
    return Command(feet, jnp.stack(valve), jnp.stack(loaded), p.stride_m * body_quarters / 4)


def let_go(t):
    """The share of gravity the robot carries at time t: 0 to 1 over GRAVITY_RAMP_S (it is set on
    the wall, not dropped on it)."""
    return smoothstep(t / GRAVITY_RAMP_S)


def _press(p: Params, t):
    return p.cup_press_m * smoothstep(t / PRESS_RAMP_S)


def hold_command(p: Params, t) -> Command:
    """All four cups on their stance footholds, pressed, valves open, no motion."""
    press = jnp.stack([jnp.zeros(()), jnp.zeros(()), -_press(p, t)])
    on = jnp.ones(ik.N_LEGS, bool)
    return Command(ik.stance_feet(p) + press, on, on, jnp.zeros(()))

