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

    @property
    def n_steps(self) -> int:
        steps = int(round(self.duration_s / TIMESTEP_S))
        return steps - steps % self.trace_every if self.trace_every else steps


class Accumulator(NamedTuple):
    y_start: jnp.ndarray  # body up-slope position when the measurement window opens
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
    faces = data.site_xpos[idx.cup_sites]
    acc = Accumulator(
        y_start=jnp.zeros(()), energy_j=jnp.zeros(4), peak_torque_ratio=jnp.zeros(()),
        min_load_factor=jnp.asarray(adhesion.LOAD_FACTOR_CAP), slip_m=jnp.zeros(4),
        face_xy=faces[:, :2], fell=jnp.zeros((), bool), peeled=jnp.zeros((), bool),
        min_attached=jnp.asarray(ik.N_LEGS), reachable=jnp.all(angles.reachable))
    return State(data, jnp.ones(ik.N_LEGS), acc)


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
    is_sealed = adhesion.sealed(faces[:, 2], axis_cos)
    applied = vacuum * adhesion.cup_force_n(p)
    vacuum = adhesion.update_vacuum(p, vacuum, cmd.valve_open, is_sealed, TIMESTEP_S)
    cups = adhesion.cup_contacts(d._impl.contact, d._impl.efc_force, np.stack([idx.cup_geoms, idx.seal_geoms], 1))
    in_contact = cups.active.any(axis=1)
    attached = is_sealed & in_contact & (vacuum >= adhesion.ATTACHED_VACUUM)

    start, end = window(p, cfg)
    measuring = (t >= start) & (t < end)
    settled = t >= SETTLE_S
    servo_force = d.actuator_force[idx.servo_actuators]
    servo_speed = d.qvel[idx.leg_dof.reshape(-1)]
    watts = power.power(p, servo_force, servo_speed, cmd.valve_open)
    holding = cmd.loaded & (vacuum >= adhesion.LOAD_VACUUM)
    load = jnp.where(holding, adhesion.load_factor(p, applied, cups), adhesion.LOAD_FACTOR_CAP)
    torso_pos = d.xpos[idx.torso_body]
    torso_up = d.xmat[idx.torso_body][2, 2]
    fell = ((torso_pos[2] - p.standoff_m > FALL_LIFT_M) | (torso_pos[1] - cmd.body_advance < -FALL_DROP_M)
            | (torso_up < FALL_TILT_COS) | ~jnp.all(jnp.isfinite(d.qpos)))
    moved = jnp.linalg.norm(faces[:, :2] - acc.face_xy, axis=1)
    gate = jnp.where(measuring, 1.0, 0.0)
    acc = Accumulator(
        y_start=jnp.where(measuring, acc.y_start, torso_pos[1]),
        energy_j=acc.energy_j + gate * TIMESTEP_S * jnp.stack(watts),
        peak_torque_ratio=jnp.maximum(
            acc.peak_torque_ratio, gate * jnp.max(jnp.abs(servo_force)) / p.servo_stall_torque_nm),
        min_load_factor=jnp.where(measuring, jnp.minimum(acc.min_load_factor, load.min()), acc.min_load_factor),
        slip_m=acc.slip_m + jnp.where(measuring & holding, moved, 0.0),
        face_xy=faces[:, :2],
        fell=acc.fell | fell,
        peeled=acc.peeled | (settled & jnp.any(holding & ~attached)),
        min_attached=jnp.where(settled, jnp.minimum(acc.min_attached, attached.sum()), acc.min_attached),
        reachable=acc.reachable & jnp.all(angles.reachable),
    )
    row = (t + TIMESTEP_S, torso_pos, watts.total, vacuum, attached)
    return State(d, vacuum, acc), row


def rollout(mx: mjx.Model, p: Params, inclination_deg, idx: Index, cfg: RunConfig):
    """Runs one robot at one inclination. Returns (metrics dict of scalars, Trace or None)."""
    mx = mx.replace(opt=mx.opt.replace(gravity=gravity(inclination_deg).astype(mx.opt.gravity.dtype)))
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
        state, _ = jax.lax.scan(lambda s, i: (body(s, i)[0], None), state, steps)
        trace = None
    start, end = window(p, cfg)
    y_end = state.data.xpos[idx.torso_body][1]
    return metrics.summarize(p, state.acc, y_end, start, end), trace

