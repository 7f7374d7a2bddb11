"""The MJX-JAX engine: the one place where the single-robot rollout is vmapped (designs x inclinations)."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from wallbot_mjx.engines import distributed, mjx_model, refuse_obstacles
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.engines.mjx_rollout import rollout
from wallbot_mjx.robot import spec
from wallbot_mjx.robot.design import Design, Params


@functools.cache
def template() -> tuple[mjx.Model, spec.Index]:
    """Returns the baseline's compiled model: topology and addresses shared by every design."""
    m = spec.compile_model(Design.baseline())
    return mjx.put_model(m), spec.index(m)


def _over_designs(cfg: RunConfig):
    """The one vmap: designs (models, params) x inclinations, of the single-robot rollout."""
    _, idx = template()
    one = functools.partial(rollout, idx=idx, cfg=cfg)
    return jax.vmap(jax.vmap(one, in_axes=(None, None, 0)), in_axes=(0, 0, None))


@functools.cache
def batched_rollout(cfg: RunConfig):
    """Returns the jit of (template, params with leaves (n,), inclinations (k,)) -> (metrics (n, k), trace).

    The designs' models are built on device from the baseline's template (mjx_model.py), inside
    the same compiled function: no host compile per design, one compile per batch shape
    and config, and the template's static fields shared by every design."""
    over_designs = _over_designs(cfg)
    _, idx = template()

    def run(base, params, angles):
        return over_designs(mjx_model.model_batch(base, idx, params), params, angles)

    return jax.jit(run)


@functools.cache
def models_rollout(cfg: RunConfig):
    """Returns the jit of (models with a leading (n,) axis, params, inclinations) for models built elsewhere."""
    return jax.jit(_over_designs(cfg))


def simulate_batch(
    designs: list[Design], inclinations_deg, cfg: RunConfig = RunConfig(), *, threads: int | None = None, devices=None
):
    """Runs every design at every inclination in one batch, spread over `devices`.

    Args:
        designs: the designs, n_designs of them.
        inclinations_deg: the climb angles, n_inclinations of them.
        cfg: duration, hold, warm-up (fold.RunConfig).
        threads: the MuJoCo C engine's, not read (engines.Engine).
        devices: JAX devices to spread the batch over (default: every local device).

    Returns:
        (metrics: dict of numpy arrays (n_designs, n_inclinations), trace or None) with
        trace leaves of shape (n_designs, n_inclinations, n_rows, ...).
    """
    designs = list(designs)
    refuse_obstacles(designs, "mjx")
    base, _ = template()
    mesh = distributed.local_mesh(devices)
    padded = designs + designs[-1:] * (distributed.padded_size(len(designs), mesh) - len(designs))
    params = Params.from_designs(padded)
    angles = jnp.asarray(np.asarray(inclinations_deg, np.float32).reshape(-1))
    if mesh.devices.size > 1:
        params = distributed.shard_designs(params, mesh)
        base, angles = distributed.replicate((base, angles), mesh)
    out, trace = batched_rollout(cfg)(base, params, angles)
    keep = lambda x: np.asarray(x)[: len(designs)]  # noqa: E731
    return jax.tree.map(keep, out), (None if trace is None else jax.tree.map(keep, trace))


def simulate(design: Design, inclinations_deg, cfg: RunConfig = RunConfig()):
    """Runs one design at each inclination: (metrics dict of (n,) arrays, trace with leaves (n, rows, ...))."""
    out, trace = simulate_batch([design], inclinations_deg, cfg)
    return jax.tree.map(lambda x: x[0], out), (None if trace is None else jax.tree.map(lambda x: x[0], trace))
