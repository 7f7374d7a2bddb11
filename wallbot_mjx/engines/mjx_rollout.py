"""Gait + IK + suction + `mjx.step` in one `lax.scan`, for one robot at one inclination (MJX-JAX).

Everything here is written for a single robot; engines/mjx.py vmaps it once, at the entry
point, over designs x inclinations. Each step's `fold.Observation` goes through the shared
metrics fold.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from wallbot_mjx.engines import fold, mjx_private
from wallbot_mjx.engines.fold import Observation, RunConfig, Trace
from wallbot_mjx.robot import adhesion, gait, ik
from wallbot_mjx.robot.design import Params
from wallbot_mjx.robot.spec import TIMESTEP_S, Index, gravity


class State(NamedTuple):
    data: mjx.Data
    vacuum: jnp.ndarray  # (4,)
    acc: fold.Accumulator


def gait_command(p: Params, t, cfg: RunConfig, torso_xy=None) -> gait.Command:
    """Returns the gait's command at time t.

    Args:
        p: the robot's parameters.
        t: simulated time, s.
        cfg: the run's settings (cfg.hold: the hold command in place of the gait).
        torso_xy: the body's measured place (2,), m, which feeds gait.command's footholds; None: the planned place.
    """
    if cfg.hold:
        return gait.hold_command(p, t)
    return gait.command(p, t, None if torso_xy is None else torso_xy - gait.planned_body_xy(p, t))


def initial_state(mx: mjx.Model, p: Params, idx: Index, cfg: RunConfig) -> State:
    """Returns the robot at its t = 0 pose, cups on the wall at full vacuum (paper: powered up attached).

    Args:
        mx: the robot's compiled model.
        p: the robot's parameters.
        idx: static addresses into the model.
        cfg: the run's settings.
    """
    cmd = gait_command(p, 0.0, cfg)
    angles = ik.solve_legs(p, cmd.feet)
    qpos = mx.qpos0.at[:3].set(jnp.stack([0.0 * p.standoff_m, 0.0 * p.standoff_m, p.standoff_m]))
    qpos = qpos.at[3:7].set(jnp.array([1.0, 0.0, 0.0, 0.0]))
    qpos = qpos.at[idx.leg_qpos.reshape(-1)].set(angles.theta.reshape(-1))
    data = mjx.make_data(mx).replace(qpos=qpos, ctrl=angles.theta.reshape(-1))
    data = mjx.forward(mx, data)
    acc = fold.initial_accumulator(data.site_xpos[idx.cup_sites], angles.reachable)
    return State(data, jnp.ones(ik.N_LEGS), acc)


def step(mx: mjx.Model, p: Params, idx: Index, cfg: RunConfig, state: State, i) -> tuple[State, Trace]:
    """Advances one physics step at step index i; returns the new state and a trace row.

    Args:
        mx: the robot's compiled model, gravity set for the climb angle.
        p: the robot's parameters.
        idx: static addresses into the model.
        cfg: the run's settings.
        state: the state before the step.
        i: the step index (time i * TIMESTEP_S).

    Returns:
        The new state, and the trace row (time after the step s, torso position (3,) m, power W,
        cup vacuum (4,), attached).
    """
    t = i * TIMESTEP_S
    d, vacuum, acc = state
    cmd = gait_command(p, t, cfg, d.xpos[idx.torso_body][:2])
    angles = ik.solve_legs(p, cmd.feet)
    seals = adhesion.cup_contacts(mjx_private.contact(d), mjx_private.efc_force(d), idx.seal_geoms[:, None])
    xfrc = d.xfrc_applied.at[idx.seal_bodies].set(adhesion.wrench(p, vacuum, seals, d.xipos[idx.seal_bodies]))
    let_go = gait.let_go(t)
    mx = mx.replace(opt=mx.opt.replace(gravity=mx.opt.gravity * let_go))
    d = mjx.step(mx, d.replace(ctrl=angles.theta.reshape(-1), xfrc_applied=xfrc))

    faces = d.site_xpos[idx.cup_sites]
    axis_cos = d.site_xmat[idx.cup_sites][:, 2, 2]
    cups = adhesion.cup_contacts(
        mjx_private.contact(d), mjx_private.efc_force(d), np.stack([idx.cup_geoms, idx.seal_geoms], 1)
    )
    obs = Observation(
        t=t,
        torso_pos=d.xpos[idx.torso_body],
        torso_up=d.xmat[idx.torso_body][2, 2],
        torso_yaw=fold.torso_yaw(d.qpos[3:7]),
        finite=jnp.all(jnp.isfinite(d.qpos)),
        servo_force=d.actuator_force[idx.servo_actuators],
        servo_speed=d.qvel[idx.leg_dof.reshape(-1)],
        faces=faces,
        axis_cos=axis_cos,
        cup_force=cups.force.sum(axis=1),
        applied=vacuum * adhesion.cup_force_n(p),
        vacuum=adhesion.update_vacuum(p, vacuum, cmd.valve_open, fold.sealed_on_wall(p, faces, axis_cos), TIMESTEP_S),
        valve_open=cmd.valve_open,
        loaded=cmd.loaded,
        body_xy=cmd.body_xy,
        reachable=angles.reachable,
    )
    acc, attached, watts = fold.accumulate(p, cfg, acc, obs)
    return State(d, obs.vacuum, acc), fold.trace_row(obs, attached, watts)


def inclined(mx: mjx.Model, inclination_deg) -> mjx.Model:
    """Returns the model with gravity for a climb angle (traceable)."""
    return mx.replace(opt=mx.opt.replace(gravity=gravity(inclination_deg).astype(mx.opt.gravity.dtype)))


def rollout(mx: mjx.Model, p: Params, inclination_deg, idx: Index, cfg: RunConfig):
    """Runs one robot at one inclination.

    Args:
        mx: the robot's compiled model.
        p: the robot's parameters.
        inclination_deg: the climb angle, deg (traceable).
        idx: static addresses into the model.
        cfg: the run's settings (steps, trace_every, hold).

    Returns:
        (metrics dict of scalars, Trace or None).
    """
    mx = inclined(mx, inclination_deg)
    state, trace = scan_steps(lambda s, i: step(mx, p, idx, cfg, s, i), initial_state(mx, p, idx, cfg), cfg)
    return fold.summarize(p, state.acc, *fold.window(p, cfg)), trace


def scan_steps(body, state, cfg: RunConfig):
    """Steps `state` through cfg.n_steps steps of body(state, i) -> (state, trace row) (`step`'s):
    (the last state, Trace of the last row of every cfg.trace_every steps, or None without it).
    The MJX and the Warp rollouts run their steps through it."""
    steps = jnp.arange(cfg.n_steps)
    if not cfg.trace_every:
        state, _ = jax.lax.scan(lambda s, i: (body(s, i)[0], None), state, steps, unroll=cfg.unroll)
        return state, None

    def frame(s, frame_steps):
        s, rows = jax.lax.scan(body, s, frame_steps)
        return s, jax.tree.map(lambda r: r[-1], rows)

    return jax.lax.scan(frame, state, steps.reshape(-1, cfg.trace_every))
