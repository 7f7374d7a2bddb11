"""Every private name of MJX (mujoco-mjx 3.17.0, pinned) that the project touches, and why.

MJX keeps its JAX backend's contacts, constraint forces and actuator moments in `Data._impl`,
and some of its solver internals in `mujoco.mjx._src`; under `impl="warp"`, `Data._impl` holds
MuJoCo Warp's solver counts and overflow flags. Nothing else in the project reaches
past MJX's public API: a new MJX release is checked here, in one place.
"""

from __future__ import annotations

import contextlib
from typing import Iterator

import jax
import jax.numpy as jnp
from mujoco import mjx
from mujoco.mjx._src import solver as _solver
from mujoco.mjx._src.smooth import solve_m  # mj_solveM's counterpart: M^-1 x, not exported by mjx

__all__ = [
    "contact",
    "efc_force",
    "actuator_moment",
    "solve_m",
    "geom_rbound_hfield",
    "with_geom_rbound_hfield",
    "line_search_loop",
    "solver_iterations",
    "constraint_rows",
    "overflow",
    "clear_overflow",
]


def contact(d: mjx.Data):
    """Returns the JAX backend's contact table (ncon slots; dist, frame, geom, efc_address, ...)."""
    return d._impl.contact


def efc_force(d: mjx.Data) -> jax.Array:
    """Returns the constraint forces (nefc,), rows addressed by contact.efc_address."""
    return d._impl.efc_force


def actuator_moment(d: mjx.Data) -> jax.Array:
    """Returns the (nu, nv) actuator moment arms after mjx.transmission."""
    return d._impl.actuator_moment


def geom_rbound_hfield(m: mjx.Model) -> jax.Array:
    """Returns a static field used by height fields alone: left at the template's for every design."""
    return m._impl.geom_rbound_hfield


def with_geom_rbound_hfield(m: mjx.Model, value) -> mjx.Model:
    """Returns the model with `value` in place of its geom_rbound_hfield."""
    return m.replace(_impl=m._impl.replace(geom_rbound_hfield=value))


@contextlib.contextmanager
def line_search_loop(loop) -> Iterator[None]:
    """Runs MJX's line search with `loop(cond_fun, body_fun, init_val, max_iter)` in place of its own.

    Its own is a scan-shaped while loop; the swap holds for programs traced inside the block
    (benchmarks/mjx_profile.py counts the steps each robot's line search takes).
    """
    original, _solver._while_loop_scan = _solver._while_loop_scan, loop
    try:
        yield
    finally:
        _solver._while_loop_scan = original


# MuJoCo Warp (impl="warp"): what it keeps in mjx.Data._impl


def solver_iterations(d: mjx.Data) -> jnp.ndarray:
    """Returns the Newton iterations of the last step (one world)."""
    return d._impl.solver_niter.astype(jnp.int32)


def constraint_rows(d: mjx.Data) -> jnp.ndarray:
    """Returns the constraint rows of the last step (one world)."""
    return d._impl.nefc.astype(jnp.int32)


def overflow(d: mjx.Data) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Splits MuJoCo Warp's overflow bitmask (one world) into (an iteration limit was hit, the buffer overflow bits)."""
    from mujoco.mjx.third_party.mujoco_warp import OverflowType

    limits = int(OverflowType.ITERATIONS | OverflowType.LS_ITERATIONS)
    bits = d._impl.overflow.astype(jnp.int32)
    return (bits & limits) != 0, bits & ~limits


def clear_overflow(d: mjx.Data) -> mjx.Data:
    """Returns the data with MuJoCo Warp's overflow bitmask cleared.

    MuJoCo Warp ORs into the bitmask and clears it on reset alone: cleared before a step, it tells that step's.
    """
    return d.replace(_impl=d._impl.replace(overflow=jnp.zeros_like(d._impl.overflow)))
