"""Entry points: the one place where the single-robot rollout is vmapped (designs x inclinations)."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from wallbot_mjx import build, model
from wallbot_mjx.design import Design, Params
from wallbot_mjx.rollout import RunConfig, rollout


@functools.cache
def _template() -> tuple[mjx.Model, model.Index]:
    """The baseline's compiled model: topology and addresses shared by every design."""
    m = model.compile_model(Design.baseline())
    return mjx.put_model(m), model.index(m)


_model_batch = jax.jit(build.model_batch)


def _models(params: Params) -> mjx.Model:
    """A batch of mjx.Models, params leaves (n,) -> every traced field with a leading (n,) axis.

    Built on device from the baseline's template (build.py): one compile per batch size,
    no host compile per design, and every batch shares the template's static fields."""
    template, _ = _template()
    return _model_batch(template, params)


@functools.cache
def _batched(cfg: RunConfig):
    """jit(vmap over designs (vmap over inclinations)); compiled once per shape and config."""
    _, idx = _template()
    one = functools.partial(rollout, idx=idx, cfg=cfg)
    over_inclinations = jax.vmap(one, in_axes=(None, None, 0))
    return jax.jit(jax.vmap(over_inclinations, in_axes=(0, 0, None)))


def simulate_batch(designs: list[Design], inclinations_deg, cfg: RunConfig = RunConfig()):
    """Every design at every inclination in one batch.

    Returns (metrics: dict of numpy arrays (n_designs, n_inclinations), trace or None) with
    trace leaves of shape (n_designs, n_inclinations, n_rows, ...).
    """
    params = Params.from_designs(list(designs))
    angles = jnp.asarray(np.asarray(inclinations_deg, np.float32).reshape(-1))
    out, trace = _batched(cfg)(_models(params), params, angles)
    return jax.tree.map(np.asarray, out), (None if trace is None else jax.tree.map(np.asarray, trace))


def simulate(design: Design, inclinations_deg, cfg: RunConfig = RunConfig()):
    """One design at each inclination: (metrics dict of (n,) arrays, trace with leaves (n, rows, ...))."""
    out, trace = simulate_batch([design], inclinations_deg, cfg)
    return jax.tree.map(lambda x: x[0], out), (None if trace is None else jax.tree.map(lambda x: x[0], trace))
