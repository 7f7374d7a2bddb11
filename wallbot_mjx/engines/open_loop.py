"""The gait as a table: every actuator's control at every physics step, precomputed without the
physics. The MuJoCo C engine and the export (gait.csv) drive the native adhesion actuators
with it, each cup taken as sealed whenever its valve is open.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from wallbot_mjx import HOST_COMPILE
from wallbot_mjx.robot import adhesion, gait, ik
from wallbot_mjx.robot.design import Params
from wallbot_mjx.robot.spec import TIMESTEP_S


class OpenLoop(NamedTuple):
    """The gait at every physics step i (t = i * TIMESTEP_S), rows (n, ...)."""

    time_s: np.ndarray  # (n,)
    servo: np.ndarray  # (n, 16) joint targets, leg-major (the servo actuators' order)
    vacuum: np.ndarray  # (n, 4) suction ctrl during step i
    gravity_scale: np.ndarray  # (n,)
    valve_open: np.ndarray  # (n, 4)
    loaded: np.ndarray  # (n, 4)
    body_xy: np.ndarray  # (n, 2) the gait's planned body place
    reachable: np.ndarray  # (n, 4)

    @property
    def ctrl(self) -> np.ndarray:
        """Returns (..., n, 20) every actuator's control in actuator order: 16 servos, then 4 cups."""
        return np.concatenate([self.servo, self.vacuum], axis=-1)


def open_loop(p: Params, n_steps: int, hold: bool = False, obstacle: bool = True, turning: bool = True) -> OpenLoop:
    """Computes the rollout's controls without the physics.

    The same gait (or, with `hold`, gait.hold_command's stance), IK and vacuum dynamics
    (mjx_rollout.step), with each cup taken as sealed whenever its valve is open.

    Args:
        p: one design (scalar leaves), giving rows (n, ...); or N designs (leaves (N,)), giving
            rows (N, n, ...) from one batched call.
        n_steps: n, the physics steps (TIMESTEP_S each).
        hold: use gait.hold_command's stance instead of the gait.
        obstacle: False for designs on a flat wall alone (gait.command's).
        turning: False for designs that do not turn alone (gait.command's).
    """
    batched = np.ndim(p.a1_m) > 0
    rows = (_many if batched else _one)(p, n_steps, hold, obstacle, turning)
    times = np.arange(n_steps) * TIMESTEP_S
    return OpenLoop(np.broadcast_to(times, (len(p.a1_m), n_steps)) if batched else times, *map(np.asarray, rows))


def _rows(p: Params, n_steps: int, hold: bool, obstacle: bool, turning: bool):
    times = jnp.arange(n_steps) * TIMESTEP_S
    command = gait.hold_command if hold else functools.partial(gait.command, obstacle=obstacle, turning=turning)

    def at(t):
        cmd = command(p, t)
        angles = ik.solve_legs(p, cmd.feet)
        return angles.theta.reshape(-1), angles.reachable, cmd.valve_open, cmd.loaded, cmd.body_xy

    servo, reachable, valve, loaded, body_xy = jax.vmap(at)(times)

    def pump(vacuum, valve_open):
        return adhesion.update_vacuum(p, vacuum, valve_open, valve_open, TIMESTEP_S), vacuum

    _, vacuum = jax.lax.scan(pump, jnp.ones(ik.N_LEGS), valve)
    return servo, vacuum, gait.let_go(times), valve, loaded, body_xy, reachable


_one = jax.jit(_rows, static_argnums=(1, 2, 3, 4), compiler_options=HOST_COMPILE)
# A chunk's tables run for seconds, so XLA's full optimisation pays: measured on the 2-core CPU,
# 96 designs x 1 500 steps run in 0.49 s against 4.6 s with HOST_COMPILE, for the same compile time.
_many = jax.jit(jax.vmap(_rows, in_axes=(0, None, None, None, None)), static_argnums=(1, 2, 3, 4))


def check_reachable(p: Params, table: OpenLoop) -> None:
    """Raises ValueError if a cup cannot reach its stance foothold or a gait target."""
    stance = ik.solve_legs(p, ik.stance_feet(p)).reachable
    if not bool(jnp.all(stance)):
        leg = int(np.argmin(np.asarray(stance)))
        raise ValueError(f"unreachable: leg {leg} cannot reach its stance foothold within the servo range")
    bad = ~table.reachable
    if bad.any():
        step, leg = np.argwhere(bad)[0]
        raise ValueError(
            f"unreachable: leg {leg} cannot reach its gait target at t = {table.time_s[step]:.3f} s "
            "within the servo range"
        )
