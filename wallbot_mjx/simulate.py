"""Entry points: the one place where the single-robot rollout is vmapped (designs x inclinations)."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from wallbot_mjx import model
from wallbot_mjx.design import Design, Params
from wallbot_mjx.rollout import RunConfig, rollout


@functools.cache
def _template() -> tuple[mjx.Model, model.Index]:
    """The baseline's compiled model: topology and addresses shared by every design."""
    m = model.compile_model(Design.baseline())
    return mjx.put_model(m), model.index(m)


def _models(designs: list[Design]) -> mjx.Model:
    """A batch of mjx.Models, one per design (leading axis on every traced field).

    The only static (numpy) field that differs between designs is geom_rbound_hfield,
    used for height fields alone; the template's keeps every design on one compile."""
    template, _ = _template()
    hfield = template._impl.geom_rbound_hfield
    mxs = [mjx.put_model(model.compile_model(d)) for d in designs]
    mxs = [mx.replace(_impl=mx._impl.replace(geom_rbound_hfield=hfield)) for mx in mxs]
    return jax.tree.map(lambda *xs: jnp.stack(xs), *mxs)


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
    out, trace = _batched(cfg)(_models(list(designs)), params, angles)
    return jax.tree.map(np.asarray, out), (None if trace is None else jax.tree.map(np.asarray, trace))


def simulate(design: Design, inclinations_deg, cfg: RunConfig = RunConfig()):
    """One design at each inclination: (metrics dict of (n,) arrays, trace with leaves (n, rows, ...))."""
    out, trace = simulate_batch([design], inclinations_deg, cfg)
    return jax.tree.map(lambda x: x[0], out), (None if trace is None else jax.tree.map(lambda x: x[0], trace))
