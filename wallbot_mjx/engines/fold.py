"""The shared metrics fold: what one physics step leaves behind (`Observation`), folded step by
step into the run's totals (`accumulate`) and turned into the metrics a designer reads
(`summarize`). Every engine feeds it: MJX inside its rollout, MuJoCo C and Warp from their
recordings (`fold_steps`), so the engines differ only in the physics, never in how a run is judged.
One robot, scalars and (4,)-per-cup arrays; the engines vmap it.

A run that fell, or that measured no whole gait cycle, has no rates and no margins: every
metric of WINDOW_METRICS is NaN there (None in metrics.json), never a best-case default;
`fell_at_s` says when it fell. The fold stops at a fall: what a fallen robot does next (tumble,
peel, go NaN) is not the design's, so its verdicts are those up to the fall.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from wallbot_mjx import HOST_COMPILE, LONGEST_RUN_S
from wallbot_mjx.robot import adhesion, components, gait, ik, limits, mass, power, terrain
from wallbot_mjx.robot.design import Params
from wallbot_mjx.robot.spec import TIMESTEP_S

HOLD_SETTLE_S = 0.5  # hold mode measures after the robot has settled on its cups
SETTLE_S = 0.1  # contacts and vacuum settle at the start; checks start after this
FALL_LIFT_M = 0.1  # body this far beyond its stand-off: it has left the wall
FALL_DROP_M = 0.2  # body this far below its start: it has slid off
FALL_TILT_COS = np.cos(np.radians(45.0))
TRAVELLED_M = 1e-3  # below this the direction of travel is noise: no heading error
N_SERVOS = 4 * ik.N_LEGS


class RunConfig(NamedTuple):
    """Static run settings (hashable: part of the compiled function's identity)."""

    duration_s: float = 12.0
    hold: bool = False
    trace_every: int = 0  # record a trace row every n steps; 0 records none
    warmup_cycles: int = 1
    unroll: int = 1  # lax.scan unroll of the physics loop: a speed knob, same results

    @property
    def n_steps(self) -> int:
        """Returns the run's physics steps: duration_s in steps of TIMESTEP_S, cut to whole trace rows."""
        steps = int(round(self.duration_s / TIMESTEP_S))
        return steps - steps % self.trace_every if self.trace_every else steps


class Accumulator(NamedTuple):
    """The run's running totals and flags (one robot)."""

    xy_start: jnp.ndarray  # (2,) body place in the wall plane when the measurement window opens
    xy_end: jnp.ndarray  # (2,) ... and when it closes
    yaw: jnp.ndarray  # body yaw about the wall normal, unwrapped (turns add up past 180 deg)
    yaw_start: jnp.ndarray  # ... when the window opens
    yaw_end: jnp.ndarray  # ... and when it closes
    energy_j: jnp.ndarray  # (4,) servos, pumps, valves, electronics, inside the window
    peak_torque_ratio: jnp.ndarray
    min_load_factor: jnp.ndarray
    slip_m: jnp.ndarray  # (4,) travel of each cup along the wall while it must hold
    face_xy: jnp.ndarray  # (4, 2) cup face positions at the last step
    fell: jnp.ndarray
    peeled: jnp.ndarray
    min_attached: jnp.ndarray
    reachable: jnp.ndarray
    min_shear_margin: jnp.ndarray
    min_pull_off_margin: jnp.ndarray
    measured_steps: jnp.ndarray  # steps inside the window
    torque_sq: jnp.ndarray  # (16,) sum over the window's steps of each winding torque squared
    leading: jnp.ndarray  # (16,) the servo has been above its continuous rating since the window opened
    above_lead: jnp.ndarray  # (16,) steps of that first run
    above_run: jnp.ndarray  # (16,) steps of the run above the rating going on now
    above_longest: jnp.ndarray  # (16,) steps of the longest run inside the window
    current_peak_a: jnp.ndarray  # the servos' summed supply current, largest
    current_sq: jnp.ndarray  # ... squared, summed over the window's steps
    battery_peak_a: jnp.ndarray
    reached_s: jnp.ndarray  # when the body's front cups reached the obstacle (terrain.crossing_places); inf before
    cleared_s: jnp.ndarray  # when its rear cups had cleared it; inf before
    fell_at_s: jnp.ndarray  # when the run first met a fall condition; inf before


class Trace(NamedTuple):
    """Rows every `trace_every` steps (the last step of each frame of RunConfig.trace_every)."""

    time_s: jnp.ndarray  # (n,) after the step
    body_pos: jnp.ndarray  # (n, 3)
    power_w: jnp.ndarray  # (n,)
    vacuum: jnp.ndarray  # (n, 4) each cup's vacuum (a claw's or magnet's engagement) as a fraction of full
    attached: jnp.ndarray  # (n, 4)


class Observation(NamedTuple):
    """What one physics step leaves behind, as `accumulate` reads it. The MJX step makes one
    from mjx.Data; mujoco_c.py stacks them from a MuJoCo C recording."""

    t: jnp.ndarray  # time at the start of the step
    torso_pos: jnp.ndarray  # (3,) after the step
    torso_up: jnp.ndarray  # z component of the body's normal
    torso_yaw: jnp.ndarray  # body yaw about the wall normal in (-pi, pi] (torso_yaw of its quaternion)
    finite: jnp.ndarray  # the state stayed finite
    servo_force: jnp.ndarray  # (16,) actuator forces
    servo_speed: jnp.ndarray  # (16,) joint speeds
    faces: jnp.ndarray  # (4, 3) cup face centres
    axis_cos: jnp.ndarray  # (4,) cup axis . wall normal
    cup_force: jnp.ndarray  # (4, 3) wall contact force on each cup: normal, tangent1, tangent2
    applied: jnp.ndarray  # (4,) suction force during the step
    vacuum: jnp.ndarray  # (4,) vacuum fraction after it
    valve_open: jnp.ndarray  # (4,)
    loaded: jnp.ndarray  # (4,) the gait needs this cup to hold
    body_xy: jnp.ndarray  # (2,) the gait's planned body place
    reachable: jnp.ndarray  # (4,) the IK reached every target


def sealed_on_wall(p: Params, faces, axis_normal_cos) -> jnp.ndarray:
    """Computes adhesion.sealed on the design's wall (terrain.py).

    faces (4, 3) in the wall frame, axis_normal_cos (4,); the face's height is taken above the wall
    under it, and a lip seals only on a flat patch."""
    return seals(terrain.band(p), faces, axis_normal_cos)


def seals(band: terrain.Band, faces, axis_normal_cos):
    """Computes sealed_on_wall from the wall's numbers, with any leading axes.

    faces (..., 4, 3), axis_normal_cos (..., 4). Operators only: numpy arrays give numpy (the MuJoCo C
    engine judges all its runs so)."""
    s = band.along(faces[..., :2])
    return adhesion.sealed(faces[..., 2] - band.height(s), axis_normal_cos) & band.flat(s)


def torso_yaw(quat) -> jnp.ndarray:
    """Returns the body's yaw about the wall normal (rad) from its free joint's quaternion (w, x, y, z).

    The yaw is the heading of its x axis in the wall plane. quat (..., 4) -> (...)."""
    w, x, y, z = (quat[..., i] for i in range(4))
    return jnp.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _wrap(angle):
    return jnp.mod(angle + jnp.pi, 2.0 * jnp.pi) - jnp.pi


def window(p: Params, cfg: RunConfig) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Returns [start, end) of the measurement window, s: whole gait cycles after the warm-up."""
    duration = cfg.n_steps * TIMESTEP_S
    if cfg.hold:
        return jnp.asarray(HOLD_SETTLE_S), jnp.asarray(duration)
    cycle = gait.timing(p).cycle
    start = cfg.warmup_cycles * cycle
    cycles = jnp.floor((duration - start) / cycle + 1e-6)
    return start, start + cycles * cycle


def initial_accumulator(faces, reachable) -> Accumulator:
    """Returns the Accumulator before the first step.

    From the cup faces (4, 3) at the start and the start pose's IK reachability (4,)."""
    return Accumulator(
        xy_start=jnp.zeros(2),
        xy_end=jnp.zeros(2),
        yaw=jnp.zeros(()),
        yaw_start=jnp.zeros(()),
        yaw_end=jnp.zeros(()),
        energy_j=jnp.zeros(4),
        peak_torque_ratio=jnp.zeros(()),
        min_load_factor=jnp.asarray(adhesion.LOAD_FACTOR_CAP),
        slip_m=jnp.zeros(4),
        face_xy=faces[:, :2],
        fell=jnp.zeros((), bool),
        peeled=jnp.zeros((), bool),
        min_attached=jnp.asarray(ik.N_LEGS),
        reachable=jnp.all(reachable),
        min_shear_margin=jnp.asarray(adhesion.LOAD_FACTOR_CAP),
        min_pull_off_margin=jnp.asarray(adhesion.LOAD_FACTOR_CAP),
        measured_steps=jnp.zeros((), jnp.int32),
        torque_sq=jnp.zeros(N_SERVOS),
        leading=jnp.ones(N_SERVOS, bool),
        above_lead=jnp.zeros(N_SERVOS, jnp.int32),
        above_run=jnp.zeros(N_SERVOS, jnp.int32),
        above_longest=jnp.zeros(N_SERVOS, jnp.int32),
        current_peak_a=jnp.zeros(()),
        current_sq=jnp.zeros(()),
        battery_peak_a=jnp.zeros(()),
        reached_s=jnp.asarray(jnp.inf),
        cleared_s=jnp.asarray(jnp.inf),
        fell_at_s=jnp.asarray(jnp.inf),
    )


def attached_and_power(p: Params, obs: Observation):
    """Returns which cups are attached after the step, (4,), and the power drawn during it (power.Power)."""
    # Attached is the seal's geometry and the vacuum, not contact: a sealed lip may lose
    # contact for a step while it rests across the contact margin.
    attached = sealed_on_wall(p, obs.faces, obs.axis_cos) & (obs.vacuum >= adhesion.ATTACHED_VACUUM)
    watts = power.power(
        p, obs.servo_force, obs.servo_speed, obs.valve_open, adhesion.pump_load(p, obs.vacuum, obs.valve_open)
    )
    return attached, watts


def accumulate(p: Params, cfg: RunConfig, acc: Accumulator, obs: Observation):
    """Folds one step into the run's metrics.

    Args:
        p: the design's parameters.
        cfg: the run's settings (its measurement window).
        acc: the run's Accumulator before the step.
        obs: the step's Observation.

    Returns:
        (accumulator, attached (4,), power W).
    """
    was = acc
    start, end = window(p, cfg)
    after = obs.t + TIMESTEP_S
    measuring = (obs.t >= start) & (obs.t < end)
    settled = obs.t >= SETTLE_S
    attached, watts = attached_and_power(p, obs)
    # Holding is judged by the vacuum the cup had during the step, attached by the seal after it:
    # a lip that lets go loses its vacuum within the step (LEAK_TAU_S), which must not hide the peel.
    holding = obs.loaded & (obs.applied >= adhesion.LOAD_VACUUM * adhesion.cup_force_n(p))
    load = jnp.where(holding, adhesion.load_factor(p, obs.applied, obs.cup_force), adhesion.LOAD_FACTOR_CAP)
    xy = obs.torso_pos[:2]
    yaw = acc.yaw + _wrap(obs.torso_yaw - acc.yaw)  # unwrapped: a step turns the body far less than pi
    fell = (
        (obs.torso_pos[2] - p.standoff_m > FALL_LIFT_M)
        | (xy[1] - obs.body_xy[1] < -FALL_DROP_M)
        | (obs.torso_up < FALL_TILT_COS)
        | ~obs.finite
    )
    moved = jnp.linalg.norm(obs.faces[:, :2] - acc.face_xy, axis=1)
    gate = jnp.where(measuring, 1.0, 0.0)
    shear = jnp.where(holding, limits.shear_margin(p, obs.applied, obs.cup_force), adhesion.LOAD_FACTOR_CAP)
    pull_off = jnp.where(holding, limits.pull_off_margin(obs.applied, obs.cup_force), adhesion.LOAD_FACTOR_CAP)
    above = limits.above_continuous(p, obs.servo_force, obs.servo_speed)
    run = jnp.where(above, acc.above_run + 1, 0)
    current = power.servo_current_a(p, obs.servo_force, obs.servo_speed).sum()
    battery = power.battery_current_a(p, current, watts.pumps + watts.valves + watts.electronics)
    body_wall = terrain.along(p, xy)
    reach, clear = terrain.crossing_places(p, ik.stance_feet(p)[:, :2])
    acc = Accumulator(
        xy_start=jnp.where(after <= start, xy, acc.xy_start),
        xy_end=jnp.where(after <= end, xy, acc.xy_end),
        yaw=yaw,
        yaw_start=jnp.where(after <= start, yaw, acc.yaw_start),
        yaw_end=jnp.where(after <= end, yaw, acc.yaw_end),
        energy_j=acc.energy_j + gate * TIMESTEP_S * jnp.stack(watts),
        peak_torque_ratio=jnp.maximum(
            acc.peak_torque_ratio, gate * jnp.max(jnp.abs(obs.servo_force)) / p.servo_stall_torque_nm
        ),
        min_load_factor=jnp.where(measuring, jnp.minimum(acc.min_load_factor, load.min()), acc.min_load_factor),
        slip_m=acc.slip_m + jnp.where(measuring & holding, moved, 0.0),
        face_xy=obs.faces[:, :2],
        fell=acc.fell | fell,
        peeled=acc.peeled | (settled & jnp.any(holding & ~attached)),
        min_attached=jnp.where(settled, jnp.minimum(acc.min_attached, attached.sum()), acc.min_attached),
        reachable=acc.reachable & jnp.all(obs.reachable),
        min_shear_margin=jnp.where(measuring, jnp.minimum(acc.min_shear_margin, shear.min()), acc.min_shear_margin),
        min_pull_off_margin=jnp.where(
            measuring, jnp.minimum(acc.min_pull_off_margin, pull_off.min()), acc.min_pull_off_margin
        ),
        measured_steps=acc.measured_steps + measuring,
        torque_sq=acc.torque_sq + gate * power.winding_torque_nm(p, obs.servo_force, obs.servo_speed) ** 2,
        leading=jnp.where(measuring, acc.leading & above, acc.leading),
        above_lead=acc.above_lead + (measuring & acc.leading & above),
        above_run=jnp.where(measuring, run, acc.above_run),
        above_longest=jnp.where(measuring, jnp.maximum(acc.above_longest, run), acc.above_longest),
        current_peak_a=jnp.maximum(acc.current_peak_a, gate * current),
        current_sq=acc.current_sq + gate * current**2,
        battery_peak_a=jnp.maximum(acc.battery_peak_a, gate * battery),
        reached_s=jnp.minimum(acc.reached_s, jnp.where(body_wall >= reach, after, jnp.inf)),
        cleared_s=jnp.minimum(acc.cleared_s, jnp.where(body_wall >= clear, after, jnp.inf)),
        fell_at_s=jnp.minimum(acc.fell_at_s, jnp.where(fell, after, jnp.inf)),
    )
    # After a fall the run is over: the totals stay as they were (fell_at_s, the verdicts, finite).
    return jax.tree.map(lambda now, before: jnp.where(was.fell, before, now), acc, was), attached, watts.total


def trace_row(obs: Observation, attached, watts) -> Trace:
    """The Trace row of a step (leaves of obs with any leading axes), from accumulate's (attached, watts)."""
    return Trace(obs.t + TIMESTEP_S, obs.torso_pos, watts, obs.vacuum, attached)


def fold_steps(p: Params, cfg: RunConfig, faces, steps: Observation):
    """Summarizes one recorded run, its steps through accumulate as the MJX rollout folds its steps.

    Args:
        p: the design's parameters.
        cfg: the run's settings.
        faces: (4, 3) the cup faces at the start.
        steps: one Observation per step (leaves with a leading (n,) axis).

    Returns:
        (metrics dict of scalars, Trace of every cfg.trace_every-th step, or None).
    """
    first = initial_accumulator(faces, jnp.ones(ik.N_LEGS, bool))
    acc = jax.lax.scan(lambda acc, obs: (accumulate(p, cfg, acc, obs)[0], None), first, steps)[0]
    if not cfg.trace_every:
        return summarize(p, acc, *window(p, cfg)), None
    # the trace's steps only, outside the scan: its compile stays the metrics' alone
    rows = jax.tree.map(lambda x: x[cfg.trace_every - 1 :: cfg.trace_every], steps)
    attached, watts = jax.vmap(lambda obs: attached_and_power(p, obs))(rows)
    return summarize(p, acc, *window(p, cfg)), trace_row(rows, attached, watts.total)


# The keys of metrics.json / results.csv, in order, with what they mean.
METRICS = {
    "climb_speed_m_s": "body travel up-slope per second over whole gait cycles after warm-up (drift in hold mode)",
    "speed_m_s": "body travel along the gait's heading per second, same window (climb_speed_m_s at heading 0)",
    "lateral_drift_m_s": "body travel per second across the heading, to its right (0 on a straight path)",
    "heading_error_deg": "direction the body travelled minus the heading (None if it travelled < 1 mm)",
    "yaw_rate_deg_s": "body yaw rate about the wall normal, counter-clockwise seen from outside",
    "mean_power_w": "mean electrical power drawn from the battery over the same window",
    "servo_power_w": "part of mean_power_w drawn by the 16 servos (holding torque included)",
    "pump_power_w": "part drawn by the pumps",
    "valve_power_w": "part drawn by the solenoid valves",
    "electronics_power_w": "part drawn by controller and relay board",
    "energy_per_m_j": "mean_power_w / speed_m_s (inf if it does not advance)",
    "cost_of_transport": "mean_power_w / (mass * g * speed_m_s) (inf if it does not advance)",
    "slip_m": "largest travel of one cup along the wall while it had to hold",
    "fell": "the body left the wall, slid 0.2 m below its path, tilted past 45 deg or went NaN",
    "fell_at_s": "when it fell (None if it did not); then no rate or margin, and the verdicts are those up to it",
    "peeled": "a cup that had to hold lost its seal",
    "min_attached_cups": "fewest cups attached at any moment after the first 0.1 s",
    "peak_torque_ratio": "largest servo torque over its stall torque (1 = stalled)",
    "min_adhesion_margin": "smallest factor by which a holding cup's load could grow before it slips or peels",
    "min_shear_margin": "smallest mu F / T of a holding cup: its safety factor against slipping along the wall",
    "min_pull_off_margin": "smallest F / P of a holding cup: its safety factor against being pulled off the wall",
    "rms_torque_ratio": "largest servo RMS winding torque over the window / its continuous rating (1 = at the rating)",
    "time_above_continuous_s": "longest run of one servo above its continuous rating, the window's ends joined "
    "(its gait cycles repeat; inf: it never drops below)",
    "servo_current_peak_a": "largest summed supply current of the 16 servos",
    "servo_current_rms_a": "RMS of that summed current over the window",
    "regulator_peak_ratio": "servo_current_peak_a / the regulator's peak current",
    "regulator_continuous_ratio": "servo_current_rms_a / the regulator's continuous current",
    "battery_current_peak_a": "largest battery current (regulator input, pumps, valves, electronics)",
    "battery_current_ratio": "battery_current_peak_a / the battery's max continuous discharge",
    "endurance_s": "usable battery energy / mean_power_w",
    "climb_height_per_charge_m": "endurance_s * climb speed: distance up the surface per charge",
    "mass_kg": "total mass",
    "cup_force_n": "holding force of one cup (claw, magnet) at full vacuum (engagement)",
    "max_payload_kg": "heaviest payload carried with the smallest shear, pull-off and combined margins at the data "
    "file's safety factors: margins scaled by weight (limits.max_payload_kg); 0 if it peeled",
    "cycle_period_s": "gait cycle actually run (stretched if the vacuum or swing needs it)",
    "measured_s": "length of the measurement window",
    "reachable": "every IK target of the run was reachable within the servo range",
    "finite": "the simulation stayed finite",
    "crossed": "the body passed the obstacle (its rear cups beyond it) with three cups attached throughout, no "
    "peel and no fall; None: its front cups never reached the obstacle (without an obstacle: the run "
    "kept three cups and did not fall)",
    "obstacle_reached_s": "when the front cups reached the obstacle (None without one, or if they never did)",
    "crossing_time_s": "time from the front cups reaching the obstacle to the rear cups clearing it "
    "(None without an obstacle or if it did not cross)",
    "crossing_delay_s": "crossing_time_s minus the gait's time over the same distance on a flat wall",
}


# Measured over the window: undefined (NaN) where the run fell or the window holds no whole gait cycle.
WINDOW_METRICS = (
    "climb_speed_m_s",
    "speed_m_s",
    "lateral_drift_m_s",
    "heading_error_deg",
    "yaw_rate_deg_s",
    "mean_power_w",
    "servo_power_w",
    "pump_power_w",
    "valve_power_w",
    "electronics_power_w",
    "energy_per_m_j",
    "cost_of_transport",
    "slip_m",
    "peak_torque_ratio",
    "min_adhesion_margin",
    "min_shear_margin",
    "min_pull_off_margin",
    "rms_torque_ratio",
    "time_above_continuous_s",
    "servo_current_peak_a",
    "servo_current_rms_a",
    "regulator_peak_ratio",
    "regulator_continuous_ratio",
    "battery_current_peak_a",
    "battery_current_ratio",
    "endurance_s",
    "climb_height_per_charge_m",
    "max_payload_kg",
    "crossing_time_s",
    "crossing_delay_s",
)


def summarize(p: Params, acc, start, end) -> dict:
    """Computes the metrics from the rollout's accumulator.

    Args:
        p: the design's parameters.
        acc: the rollout's Accumulator after its last step.
        start: the window's start, s.
        end: the window's end, s.

    Returns:
        Metric name -> value.
    """
    span = jnp.maximum(end - start, 1e-9)
    travel = acc.xy_end - acc.xy_start
    heading = jnp.radians(p.heading_deg)
    along = travel[0] * jnp.sin(heading) + travel[1] * jnp.cos(heading)
    across = travel[0] * jnp.cos(heading) - travel[1] * jnp.sin(heading)
    climb = travel[1] / span
    speed = along / span
    watts = acc.energy_j / span
    total = watts.sum()
    total_mass = mass.total_mass_kg(p)
    g = components.constant("physics", "gravity_m_s2")
    climbing = speed > 1e-6  # advancing along the heading
    endurance = p.battery_energy_j / total
    finite = jnp.isfinite(speed) & jnp.isfinite(total)
    steps = jnp.maximum(acc.measured_steps, 1)
    rms_torque = jnp.sqrt(acc.torque_sq / steps)
    # The window is whole gait cycles, so the run above the rating at its end goes on into the
    # one at its start; a servo above it throughout never cools.
    always = (acc.above_lead >= acc.measured_steps) & (acc.measured_steps > 0)
    longest = jnp.where(always, jnp.inf, jnp.maximum(acc.above_longest, acc.above_lead + acc.above_run) * TIMESTEP_S)
    current_rms = jnp.sqrt(acc.current_sq / steps)
    obstacle = p.obstacle_kind > 0
    crossed = (
        (~obstacle | jnp.isfinite(acc.cleared_s))
        & ~acc.fell
        & finite
        & ~acc.peeled
        & (acc.min_attached >= ik.N_LEGS - 1)
    )
    crossing = jnp.where(obstacle & crossed, acc.cleared_s - acc.reached_s, jnp.nan)
    reach, clear = terrain.crossing_places(p, ik.stance_feet(p)[:, :2])
    flat_time = (clear - reach) * gait.timing(p).cycle / jnp.maximum(p.stride_m, 1e-9)
    undefined = acc.fell | ~finite | (acc.measured_steps == 0)
    out = {
        "climb_speed_m_s": climb,
        "speed_m_s": speed,
        "lateral_drift_m_s": across / span,
        "heading_error_deg": jnp.where(
            jnp.hypot(along, across) > TRAVELLED_M, jnp.degrees(jnp.arctan2(across, along)), jnp.nan
        ),
        "yaw_rate_deg_s": jnp.degrees(acc.yaw_end - acc.yaw_start) / span,
        "mean_power_w": total,
        "servo_power_w": watts[0],
        "pump_power_w": watts[1],
        "valve_power_w": watts[2],
        "electronics_power_w": watts[3],
        "energy_per_m_j": jnp.where(climbing, total / jnp.where(climbing, speed, 1.0), jnp.inf),
        "cost_of_transport": jnp.where(climbing, total / (total_mass * g * jnp.where(climbing, speed, 1.0)), jnp.inf),
        "slip_m": acc.slip_m.max(),
        "fell": acc.fell | ~finite,
        "peeled": acc.peeled,
        "min_attached_cups": acc.min_attached,
        "peak_torque_ratio": acc.peak_torque_ratio,
        "min_adhesion_margin": acc.min_load_factor,
        "min_shear_margin": acc.min_shear_margin,
        "min_pull_off_margin": acc.min_pull_off_margin,
        "rms_torque_ratio": jnp.max(rms_torque / p.servo_continuous_torque_nm),
        "time_above_continuous_s": jnp.max(longest),
        "servo_current_peak_a": acc.current_peak_a,
        "servo_current_rms_a": current_rms,
        "regulator_peak_ratio": acc.current_peak_a / p.regulator_peak_current_a,
        "regulator_continuous_ratio": current_rms / p.regulator_continuous_current_a,
        "battery_current_peak_a": acc.battery_peak_a,
        "battery_current_ratio": acc.battery_peak_a / p.battery_max_current_a,
        "endurance_s": endurance,
        "climb_height_per_charge_m": endurance * jnp.maximum(climb, 0.0),
        "mass_kg": total_mass,
        "cup_force_n": adhesion.cup_force_n(p),
        "max_payload_kg": jnp.where(
            acc.peeled,
            0.0,
            limits.max_payload_kg(p, acc.min_shear_margin, acc.min_pull_off_margin, acc.min_load_factor),
        ),
        "cycle_period_s": gait.timing(p).cycle,
        "measured_s": end - start,
        "reachable": acc.reachable,
        "finite": finite,
        "crossed": crossed,
        "obstacle_reached_s": jnp.where(obstacle, acc.reached_s, jnp.nan),
        "crossing_time_s": crossing,
        "crossing_delay_s": crossing - flat_time,
        "fell_at_s": acc.fell_at_s,
    }
    return {key: jnp.where(undefined, jnp.nan, value) if key in WINDOW_METRICS else value for key, value in out.items()}


def records(out: dict, inclinations_deg, design, engine: str) -> list[dict]:
    """Builds metrics.json rows: one per inclination, with the engine that ran them and the design's fields.

    JSON-ready: NaN and inf -> None; `crossed` with its third state, crossed_state.

    Args:
        out: metric -> array (n_inclinations,), as `simulate` returns.
        inclinations_deg: the climb angles (n_inclinations,), deg.
        design: the Design that ran.
        engine: the engine's name.
    """
    rows = []
    for i, angle in enumerate(np.asarray(inclinations_deg).reshape(-1)):
        row = {"inclination_deg": float(angle)}
        for key in METRICS:
            value = np.asarray(out[key])[i].item()
            row[key] = None if isinstance(value, float) and not math.isfinite(value) else value
        row["crossed"] = crossed_state(row["crossed"], row["obstacle_reached_s"], design.obstacle)
        row["engine"] = engine
        row["design"] = design.to_dict()
        rows.append(row)
    return rows


def crossed_state(crossed, reached_s, obstacle: str) -> bool | None:
    """Returns the `crossed` metric as a row holds it: True or False, or None where not reached.

    None where the design has an obstacle that its front cups never reached (reached_s None or not finite)."""
    if obstacle != "none" and (reached_s is None or not math.isfinite(reached_s)):
        return None
    return bool(crossed)


def shortest_duration_s(designs, cfg: RunConfig) -> float:
    """Returns the shortest duration (s) that measures something for every design (a Design or a list).

    That is cfg.warmup_cycles gait cycles of warm-up and one whole cycle (hold mode: past HOLD_SETTLE_S)."""
    if cfg.hold:
        return HOLD_SETTLE_S + TIMESTEP_S
    cycle = float(np.max(np.asarray(_cycle(Params.from_designs(designs)))))
    return (cfg.warmup_cycles + 1) * cycle


@functools.partial(jax.jit, compiler_options=HOST_COMPILE)
def _cycle(p: Params) -> jnp.ndarray:
    """gait.timing's cycle, s, compiled once (eager, its dozen operations would compile one by one)."""
    return gait.timing(p).cycle


def check_duration(designs, cfg: RunConfig, where: str = "duration") -> None:
    """Raises ValueError, one line naming the shortest valid duration, if cfg's run measures no whole cycle.

    That is, no whole gait cycle of some design: its metrics would all be None. A run longer than
    LONGEST_RUN_S gets one line too."""
    if cfg.duration_s > LONGEST_RUN_S:
        raise ValueError(
            f"{where}: {cfg.duration_s:g} s is longer than a run may last ({LONGEST_RUN_S:g} s: every step of it is "
            "held in memory); the rates come from whole gait cycles, which a shorter run measures as well"
        )
    shortest = shortest_duration_s(designs, cfg)
    if cfg.n_steps * TIMESTEP_S < shortest - 1e-6:
        what = (
            f"the robot settles on its cups for the first {HOLD_SETTLE_S:g} s"
            if cfg.hold
            else f"{cfg.warmup_cycles} gait cycle of {shortest / (cfg.warmup_cycles + 1):.4g} s is warm-up, "
            "and the metrics need one whole cycle more"
        )
        step = TIMESTEP_S * max(cfg.trace_every, 1)  # n_steps keeps whole trace frames
        shortest = math.ceil(shortest / step - 1e-6) * step
        remedy = (
            f"give at least {shortest:.4g} s"
            if shortest <= LONGEST_RUN_S
            else f"that is {shortest:.4g} s, past the longest run ({LONGEST_RUN_S:g} s): the design's gait is too slow "
            "to measure (its dwells wait for the effector: cycle_period_s)"
        )
        raise ValueError(f"{where}: {cfg.duration_s:g} s measures nothing ({what}); {remedy}")
