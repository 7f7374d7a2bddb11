"""The paper's climber gait (Sec. II.4) as a pure function of (design, time), in any direction.

A cycle has four slots, one per leg in SWING_ORDER. In its slot a leg vents its cup
(release dwell), lifts, swings to its next foothold while the three attached legs carry the
body a quarter stride along the heading (and a quarter of the cycle's yaw about the wall
normal), places the cup and pumps it down (attach dwell). The attach dwell is never shorter
than the time the vacuum needs to reach adhesion.LOAD_VACUUM, so the next leg lets go only
once the new cup can take its share: three cups hold at all times.

The gait plans the body's pose on the wall (`_pose`: place and yaw after q slots) and puts each
foothold where the nominal stance foot is when the body is half-way through that foot's
stance (1.5 slots after it lands): the cups stay fixed on the wall while they hold, and over a
cycle every foot keeps its nominal place in the body frame. Heading 0 is up-slope, 90° to the
right (+x), 180° down-slope; a positive turn rate yaws the body counter-clockwise seen from
outside the wall. The IK (ik.py, the paper's eq. (1)-(4)) is the same for every direction.

On a wall with an obstacle across the path (terrain.py) the same plan is laid over it
(`_over_obstacle`): footholds on flat patches at the wall's height, swings that rise over higher
wall before they move, the body's stand-off kept above the mean height of its footholds.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import jax.numpy as jnp

from wallbot_mjx.robot import adhesion, ik, terrain

if TYPE_CHECKING:  # for annotations: Params is read by field (duck-typed pytree), never built here
    from wallbot_mjx.robot.design import Params

SWING_ORDER = (3, 0, 2, 1)  # rear-right, front-right, rear-left, front-left (crawl order)
SLOT_OF_LEG = tuple(SWING_ORDER.index(leg) for leg in range(ik.N_LEGS))
PRESS_RAMP_S = 0.2  # the cups are pressed on gradually at start-up, without a jolt
GRAVITY_RAMP_S = 0.3  # the robot is let go on the wall gradually, not dropped onto its cups
MIN_SWING_S = 0.2  # a hobby servo needs ~0.1 s for the swing's ~30°; the slot stretches to keep this
CLIMB_PHASE = (
    0.2  # a swing over an obstacle rises (and drops) in this share of the swing, moving along the wall between
)


class Timing(NamedTuple):
    """Durations of one slot's phases, s (scalars)."""

    release: jnp.ndarray
    swing: jnp.ndarray
    attach: jnp.ndarray

    @property
    def slot(self):
        """Returns one slot's duration, s."""
        return self.release + self.swing + self.attach

    @property
    def cycle(self):
        """Returns one gait cycle's duration (four slots), s."""
        return 4 * self.slot


class Command(NamedTuple):
    """What the gait asks for at one instant."""

    feet: jnp.ndarray  # (4, 3) cup face targets in the body frame, body parallel to the wall
    valve_open: jnp.ndarray  # (4,) bool
    loaded: jnp.ndarray  # (4,) bool: the cup is in stance with its vacuum up, it must hold
    body_xy: jnp.ndarray  # (2,) the body's planned place in the wall plane (x right, y up-slope), from (0, 0)
    body_yaw: jnp.ndarray  # () its planned yaw about the wall normal, rad, from 0


def timing(p: Params) -> Timing:
    """Returns the durations of a slot's phases; the dwells follow the effector.

    Attach until it can hold, release until it has let go."""
    attach = jnp.maximum(p.attach_dwell_s, adhesion.load_wait_s(p))
    release = jnp.maximum(p.release_dwell_s, adhesion.release_wait_s(p))
    slot = jnp.maximum(p.period_s / 4, release + attach + MIN_SWING_S)
    return Timing(release, slot - release - attach, attach)


def smoothstep(x):
    """Returns the cubic smoothstep 3x^2 - 2x^3 of x clipped to [0, 1]."""
    x = jnp.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _slot(p: Params, t):
    """(timing, slot index k, time into the slot, swing phase: 0 at lift-off, 1 at touch-down)."""
    tm = timing(p)
    k = jnp.floor(t / tm.slot)
    tau = t - k * tm.slot
    return tm, k, tau, (tau - tm.release) / tm.swing


def _pose(p: Params, tm: Timing, quarters):
    """The body's planned pose after `quarters` slots (scalar or (4,)): place (..., 2), yaw (...)."""
    xy = p.stride_m * jnp.asarray(quarters)[..., None] / 4 * terrain.heading_direction(p)
    return xy, jnp.radians(p.turn_deg_s) * tm.slot * quarters


def _rotate(yaw, xy):
    """xy (..., 2) turned by yaw (...) about the wall normal."""
    c, s = jnp.cos(yaw), jnp.sin(yaw)
    return jnp.stack([c * xy[..., 0] - s * xy[..., 1], s * xy[..., 0] + c * xy[..., 1]], axis=-1)


def planned_body_xy(p: Params, t) -> jnp.ndarray:
    """Returns (2,) where the gait has the body in the wall plane at time t.

    A quarter stride along the heading per slot."""
    tm, k, _, phase = _slot(p, t)
    return _pose(p, tm, k + smoothstep(phase))[0]


def command(p: Params, t, body_error=None, obstacle: bool = True, turning: bool = True) -> Command:
    """Returns the gait's Command at time t.

    With p.foothold_feedback > 0 the moving leg aims that share of body_error off, so its cup
    lands on the foothold planned on the wall rather than one shifted by the body's sag; the
    correction comes in over the release dwell and goes out over the attach dwell, and the
    attached legs keep the plan, which pushes the body back onto its path.

    Args:
        p: the design's parameters.
        t: time, s (scalar).
        body_error: optional (2,): the body's measured place in the wall plane minus where the gait
            has it, from encoders or an IMU.
        obstacle: False (static) for designs known to be on a flat wall leaves out the obstacle's
            footholds, which such a design never takes (the same commands, at a third of the cost
            under vmap).
        turning: False (static) for designs known not to turn (p.turn_deg_s == 0) leaves out the
            rotations by their yaw, which is then 0 (the same commands to float32 rounding, 2e-6 rad
            at most: XLA fuses the shorter program otherwise; 15 % of the gait table's cost,
            measured on the 2-core CPU, 160 designs x 6 000 steps).
    """
    rotate = _rotate if turning else lambda yaw, xy: xy
    tm, k, tau, phase = _slot(p, t)
    advance = smoothstep(phase)  # swing progress along the wall
    lift = jnp.where((phase > 0) & (phase < 1), jnp.sin(jnp.pi * jnp.clip(phase, 0.0, 1.0)), 0.0)
    press = _press(p, t)
    body_xy, body_yaw = _pose(p, tm, k + advance)
    nominal = ik.stance_feet(p)  # (4, 3)
    slot_of_leg = jnp.asarray(SLOT_OF_LEG)
    mine = jnp.mod(k, 4) == slot_of_leg  # (4,) the leg in its own slot
    landed = k - jnp.mod(k - slot_of_leg, 4)  # (4,) the slot of each leg's latest landing (now, if it swings)

    def foothold(landing):  # (4, 2) on the wall: the nominal feet when the body is mid-stance
        xy, yaw = _pose(p, tm, landing + 2.5)
        return xy + rotate(yaw, nominal[:, :2])

    before, after = foothold(landed - 4.0), foothold(landed)
    on_wall = before + jnp.where(mine, advance, 1.0)[:, None] * (after - before)
    in_plane = rotate(-body_yaw, on_wall - body_xy)
    height = jnp.where(mine, lift, 0.0) * (p.lift_height_m + press) - press
    feet = jnp.concatenate([in_plane, (nominal[:, 2] + height)[:, None]], axis=1)
    # A flat wall's feet take no obstacle branch (its programs compile none of it); an obstacle's are
    # chosen over them only where it shapes the gait: a flat stretch of wall is climbed as a flat wall.
    near = jnp.zeros(ik.N_LEGS, bool)  # (4,) swings the obstacle shapes
    if obstacle:
        near = terrain.near(p, terrain.along(p, before), terrain.along(p, after))
        over, shaped = _over_obstacle(
            p, mine, phase, advance, press, body_xy, body_yaw, before, after, lift, nominal, near, rotate
        )
        feet = jnp.where((p.obstacle_kind > 0) & shaped, over, feet)
    venting = mine & (tau < tm.release + tm.swing)
    if body_error is not None:
        # in over the release (the cup still holds), out over the attach dwell (it seats); near an
        # obstacle out only once the cup holds: dragged before it seals, it may slide off its flat patch
        seated = jnp.where(near, adhesion.load_wait_s(p), 0.0)
        engaged = smoothstep(tau / tm.release) * (
            1.0 - smoothstep((tau - tm.release - tm.swing - seated) / (tm.attach - seated))
        )
        weight = p.foothold_feedback * engaged * mine  # (4,) the moving leg only
        shift = rotate(-body_yaw, body_error)
        feet = feet - weight[:, None] * jnp.concatenate([shift, 0.0 * shift[:1]])
    return Command(feet, ~venting, ~mine, body_xy, body_yaw)


def _over_obstacle(
    p: Params, mine, phase, advance, press, body_xy, body_yaw, before, after, lift, nominal, near, rotate
):
    """command's feet (4, 3) on a wall with an obstacle (terrain.py): footholds moved onto flat patches
    and set at the wall's height; over higher wall the cup rises first, to clear the highest wall
    between its footholds by the lift height, then moves along the wall, then drops onto its foothold;
    a landing cup near the obstacle (`near`, (4,)) or with the feet on two levels (the body tilts) is
    pushed a further LANDING_PRESS_M; the body keeps its stand-off above the mean height of its
    footholds. Returns (feet, shaped): shaped is false where no foot is near the obstacle or off the
    wall plane, and the flat wall's feet are then the ones to use (these equal them but for the
    float rounding of another formula). `rotate` is command's rotation by a yaw."""
    before, after = terrain.on_flat(p, before), terrain.on_flat(p, after)
    wall_before, wall_after = terrain.along(p, before), terrain.along(p, after)
    ground_before, ground_after = terrain.height(p, wall_before), terrain.height(p, wall_after)
    top = terrain.top_between(p, wall_before, wall_after)
    climbing = mine & (top > jnp.minimum(ground_before, ground_after))
    swing = jnp.clip(phase, 0.0, 1.0)
    apex = top + p.lift_height_m + press
    climb_height = (
        jnp.where(
            swing < 0.5,
            ground_before + (apex - ground_before) * smoothstep(swing / CLIMB_PHASE),
            ground_after + (apex - ground_after) * smoothstep((1.0 - swing) / CLIMB_PHASE),
        )
        - press
    )
    climb_advance = smoothstep((phase - CLIMB_PHASE) / (1.0 - 2.0 * CLIMB_PHASE))
    travel = jnp.where(mine, jnp.where(climbing, climb_advance, advance), 1.0)  # (4,) of the way to `after`
    on_wall = before + travel[:, None] * (after - before)
    height = jnp.where(
        climbing, climb_height, ground_after + jnp.where(mine, lift, 0.0) * (p.lift_height_m + press) - press
    )
    levels = jnp.concatenate([ground_after, jnp.where(mine, ground_before, ground_after)])
    tilted = jnp.max(levels) > jnp.min(levels)
    height = height - jnp.where(mine & (phase >= 1.0) & (near | tilted), terrain.LANDING_PRESS_M, 0.0)
    rise = jnp.mean(ground_before + travel * (ground_after - ground_before))
    feet = jnp.concatenate([rotate(-body_yaw, on_wall - body_xy), (nominal[:, 2] + height - rise)[:, None]], axis=1)
    return feet, jnp.any(near) | (jnp.max(levels) > 0)


def let_go(t):
    """Returns the share of gravity the robot carries at time t: 0 to 1 over GRAVITY_RAMP_S.

    It is set on the wall, not dropped on it."""
    return smoothstep(t / GRAVITY_RAMP_S)


def _press(p: Params, t):
    return p.cup_press_m * smoothstep(t / PRESS_RAMP_S)


def hold_command(p: Params, t) -> Command:
    """Returns the Command of all four cups on their stance footholds, pressed, valves open, no motion."""
    press = jnp.stack([jnp.zeros(()), jnp.zeros(()), -_press(p, t)])
    on = jnp.ones(ik.N_LEGS, bool)
    return Command(ik.stance_feet(p) + press, on, on, jnp.zeros(2), jnp.zeros(()))
