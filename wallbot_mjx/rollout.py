"""Gait + IK + suction + `mjx.step` in one `lax.scan`, for one robot at one inclination.

Everything here is written for a single robot; callers `vmap` it once, at the entry
point, over designs x inclinations (see simulate.py).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from wallbot_mjx import adhesion, gait, ik, metrics, power
from wallbot_mjx.design import Params
from wallbot_mjx.model import TIMESTEP_S, Index, gravity

HOLD_SETTLE_S = 0.5  # hold mode measures after the robot has settled on its cups
GRAVITY_RAMP_S = 0.3  # the robot is let go on the wall gradually, not dropped onto its cups
SETTLE_S = 0.1  # contacts and vacuum settle at the start; checks start after this
FALL_LIFT_M = 0.1  # body this far beyond its stand-off: it has left the wall
FALL_DROP_M = 0.2  # body this far below its start: it has slid off
FALL_TILT_COS = np.cos(np.radians(45.0))


class RunConfig(NamedTuple):
    """Static run settings (hashable: part of the compiled function's identity)."""

    duration_s: float = 12.0
    hold: bool = False
    trace_every: int = 0  # record a trace row every n steps; 0 records none
    warmup_cycles: int = 1
    unroll: int = 1  # lax.scan unroll of the physics loop: a speed knob, same results

    @property
    def n_steps(self) -> int:
        steps = int(round(self.duration_s / TIMESTEP_S))
        return steps - steps % self.trace_every if self.trace_every else steps


class Accumulator(NamedTuple):
    y_start: jnp.ndarray  # body up-slope position when the measurement window opens
    y_end: jnp.ndarray  # ... and when it closes
    energy_j: jnp.ndarray  # (4,) servos, pumps, valves, electronics, inside the window
    peak_torque_ratio: jnp.ndarray
    min_load_factor: jnp.ndarray
    slip_m: jnp.ndarray  # (4,) travel of each cup along the wall while it must hold
    face_xy: jnp.ndarray  # (4, 2) cup face positions at the last step
    fell: jnp.ndarray
    peeled: jnp.ndarray
    min_attached: jnp.ndarray
    reachable: jnp.ndarray


class Trace(NamedTuple):
    """Rows every `trace_every` steps."""

    time_s: jnp.ndarray  # (n,)
    body_pos: jnp.ndarray  # (n, 3)
    power_w: jnp.ndarray  # (n,)
    vacuum: jnp.ndarray  # (n, 4)
    attached: jnp.ndarray  # (n, 4)


class Observation(NamedTuple):
    """What one physics step leaves behind, as `accumulate` reads it. The MJX step makes one
    from mjx.Data; replay.py stacks them from a MuJoCo C run."""

    t: jnp.ndarray  # time at the start of the step
    torso_pos: jnp.ndarray  # (3,) after the step
    torso_up: jnp.ndarray  # z component of the body's normal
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
    body_advance: jnp.ndarray  # commanded up-slope travel
    reachable: jnp.ndarray  # (4,) the IK reached every target


class State(NamedTuple):
    data: mjx.Data
    vacuum: jnp.ndarray  # (4,)
    acc: Accumulator


def window(p: Params, cfg: RunConfig) -> tuple[jnp.ndarray, jnp.ndarray]:
    """[start, end) of the measurement window, s: whole gait cycles after the warm-up."""
    duration = cfg.n_steps * TIMESTEP_S
    if cfg.hold:
        return jnp.asarray(HOLD_SETTLE_S), jnp.asarray(duration)
    cycle = gait.timing(p).cycle
    start = cfg.warmup_cycles * cycle
    cycles = jnp.floor((duration - start) / cycle + 1e-6)
    return start, start + cycles * cycle


def _command(p: Params, t, cfg: RunConfig) -> gait.Command:
    return gait.hold_command(p, t) if cfg.hold else gait.command(p, t)


def initial_state(mx: mjx.Model, p: Params, idx: Index, cfg: RunConfig) -> State:
    """The robot at its t = 0 pose, cups on the wall at full vacuum (paper: powered up attached)."""
    cmd = _command(p, 0.0, cfg)
    angles = ik.solve_legs(p, cmd.feet)
    qpos = mx.qpos0.at[:3].set(jnp.stack([0.0 * p.standoff_m, 0.0 * p.standoff_m, p.standoff_m]))
    qpos = qpos.at[3:7].set(jnp.array([1.0, 0.0, 0.0, 0.0]))
    qpos = qpos.at[idx.leg_qpos.reshape(-1)].set(angles.theta.reshape(-1))
    data = mjx.make_data(mx).replace(qpos=qpos, ctrl=angles.theta.reshape(-1))
    data = mjx.forward(mx, data)
    acc = initial_accumulator(data.site_xpos[idx.cup_sites], angles.reachable)
    return State(data, jnp.ones(ik.N_LEGS), acc)


def initial_accumulator(faces, reachable) -> Accumulator:
    """Before the first step: cup faces (4, 3) at the start, the start pose's IK reachability (4,)."""
    return Accumulator(
        y_start=jnp.zeros(()), y_end=jnp.zeros(()), energy_j=jnp.zeros(4), peak_torque_ratio=jnp.zeros(()),
        min_load_factor=jnp.asarray(adhesion.LOAD_FACTOR_CAP), slip_m=jnp.zeros(4),
        face_xy=faces[:, :2], fell=jnp.zeros((), bool), peeled=jnp.zeros((), bool),
        min_attached=jnp.asarray(ik.N_LEGS), reachable=jnp.all(reachable))


def step(mx: mjx.Model, p: Params, idx: Index, cfg: RunConfig, state: State, i) -> tuple[State, tuple]:
    """One physics step at step index i; returns the new state and a trace row."""
    t = i * TIMESTEP_S
    d, vacuum, acc = state
    cmd = _command(p, t, cfg)
    angles = ik.solve_legs(p, cmd.feet)
    contact = d._impl.contact
    seals = adhesion.cup_contacts(contact, d._impl.efc_force, idx.seal_geoms[:, None])
    xfrc = d.xfrc_applied.at[idx.seal_bodies].set(adhesion.wrench(p, vacuum, seals, d.xipos[idx.seal_bodies]))
    let_go = gait.smoothstep(t / GRAVITY_RAMP_S)
    mx = mx.replace(opt=mx.opt.replace(gravity=mx.opt.gravity * let_go))
    d = mjx.step(mx, d.replace(ctrl=angles.theta.reshape(-1), xfrc_applied=xfrc))

    faces = d.site_xpos[idx.cup_sites]
    axis_cos = d.site_xmat[idx.cup_sites][:, 2, 2]
    cups = adhesion.cup_contacts(d._impl.contact, d._impl.efc_force, np.stack([idx.cup_geoms, idx.seal_geoms], 1))
    obs = Observation(
        t=t, torso_pos=d.xpos[idx.torso_body], torso_up=d.xmat[idx.torso_body][2, 2],
        finite=jnp.all(jnp.isfinite(d.qpos)), servo_force=d.actuator_force[idx.servo_actuators],
        servo_speed=d.qvel[idx.leg_dof.reshape(-1)], faces=faces, axis_cos=axis_cos,
        cup_force=cups.force.sum(axis=1), applied=vacuum * adhesion.cup_force_n(p),
        vacuum=adhesion.update_vacuum(p, vacuum, cmd.valve_open, adhesion.sealed(faces[:, 2], axis_cos), TIMESTEP_S),
        valve_open=cmd.valve_open, loaded=cmd.loaded, body_advance=cmd.body_advance, reachable=angles.reachable)
    acc, attached, watts = accumulate(p, cfg, acc, obs)
    row = (t + TIMESTEP_S, obs.torso_pos, watts, obs.vacuum, attached)
    return State(d, obs.vacuum, acc), row


def accumulate(p: Params, cfg: RunConfig, acc: Accumulator, obs: Observation):
    """Folds one step into the run's metrics. Returns (accumulator, attached (4,), power W)."""
    start, end = window(p, cfg)
    after = obs.t + TIMESTEP_S
    measuring = (obs.t >= start) & (obs.t < end)
    settled = obs.t >= SETTLE_S
    # Attached is the seal's geometry and the vacuum, not contact: a sealed lip may lose
    # contact for a step while it rests across the contact margin.
    attached = adhesion.sealed(obs.faces[:, 2], obs.axis_cos) & (obs.vacuum >= adhesion.ATTACHED_VACUUM)
    holding = obs.loaded & (obs.vacuum >= adhesion.LOAD_VACUUM)
    watts = power.power(p, obs.servo_force, obs.servo_speed, obs.valve_open)
    load = jnp.where(holding, adhesion.load_factor(p, obs.applied, obs.cup_force), adhesion.LOAD_FACTOR_CAP)
    y = obs.torso_pos[1]
    fell = ((obs.torso_pos[2] - p.standoff_m > FALL_LIFT_M) | (y - obs.body_advance < -FALL_DROP_M)
            | (obs.torso_up < FALL_TILT_COS) | ~obs.finite)
    moved = jnp.linalg.norm(obs.faces[:, :2] - acc.face_xy, axis=1)
    gate = jnp.where(measuring, 1.0, 0.0)
    acc = Accumulator(
        y_start=jnp.where(after <= start, y, acc.y_start),
        y_end=jnp.where(after <= end, y, acc.y_end),
        energy_j=acc.energy_j + gate * TIMESTEP_S * jnp.stack(watts),
        peak_torque_ratio=jnp.maximum(
            acc.peak_torque_ratio, gate * jnp.max(jnp.abs(obs.servo_force)) / p.servo_stall_torque_nm),
        min_load_factor=jnp.where(measuring, jnp.minimum(acc.min_load_factor, load.min()), acc.min_load_factor),
        slip_m=acc.slip_m + jnp.where(measuring & holding, moved, 0.0),
        face_xy=obs.faces[:, :2],
        fell=acc.fell | fell,
        peeled=acc.peeled | (settled & jnp.any(holding & ~attached)),
        min_attached=jnp.where(settled, jnp.minimum(acc.min_attached, attached.sum()), acc.min_attached),
        reachable=acc.reachable & jnp.all(obs.reachable),
    )
    return acc, attached, watts.total


def inclined(mx: mjx.Model, inclination_deg) -> mjx.Model:
    """The model with gravity for a climb angle (traceable)."""
    return mx.replace(opt=mx.opt.replace(gravity=gravity(inclination_deg).astype(mx.opt.gravity.dtype)))


def rollout(mx: mjx.Model, p: Params, inclination_deg, idx: Index, cfg: RunConfig):
    """Runs one robot at one inclination. Returns (metrics dict of scalars, Trace or None)."""
    mx = inclined(mx, inclination_deg)
    state = initial_state(mx, p, idx, cfg)

    def body(s, i):
        return step(mx, p, idx, cfg, s, i)

    steps = jnp.arange(cfg.n_steps)
    if cfg.trace_every:
        def frame(s, frame_steps):
            s, rows = jax.lax.scan(body, s, frame_steps)
            return s, jax.tree.map(lambda r: r[-1], rows)

        state, rows = jax.lax.scan(frame, state, steps.reshape(-1, cfg.trace_every))
        trace = Trace(*rows)
    else:
        state, _ = jax.lax.scan(lambda s, i: (body(s, i)[0], None), state, steps, unroll=cfg.unroll)
        trace = None
    return metrics.summarize(p, state.acc, *window(p, cfg)), trace

