"""The on-device model builder (engines/mjx_model.py) against MjSpec-compiling the same designs."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from mujoco import mjx

from helpers import ANGLES, INVERSE, RANGES, SPEC, SUMS, random_designs
from wallbot_mjx.engines import mjx as mjx_engine
from wallbot_mjx.engines import mjx_model, mjx_private
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.robot import spec
from wallbot_mjx.robot.design import NUMERIC_FIELDS, Design, Params

TOLERANCES = {
    "body_pos": SPEC,
    "body_quat": SPEC,
    "body_mass": SPEC,
    "body_ipos": SPEC,
    "body_iquat": SPEC,
    "body_inertia": SPEC,
    "geom_size": SPEC,
    "geom_pos": SPEC,
    "site_pos": SPEC,
    "geom_friction": SPEC,
    "pair_friction": SPEC,
    "jnt_range": ANGLES,
    "dof_damping": SPEC,
    "dof_armature": SPEC,
    "actuator_ctrlrange": ANGLES,
    "actuator_forcerange": SPEC,
    "actuator_gainprm": SPEC,
    "actuator_biasprm": SPEC,
    "qpos0": SPEC,
    "qpos_spring": SPEC,
    "geom_rbound": SPEC,
    "geom_aabb": SPEC,
    "stat.meanmass": SPEC,
    "body_subtreemass": SUMS,
    "dof_M0": SUMS,
    "stat.meaninertia": SUMS,
    "body_invweight0": INVERSE,
    "dof_invweight0": INVERSE,
    "actuator_acc0": INVERSE,
}
# Design-dependent fields the builder leaves at the template's: MJX reads none of them.
UNSET = {"stat.meansize", "stat.extent", "stat.center"}


def compiled(design: Design) -> mjx.Model:
    """The host path: MjSpec-compile, put on device, with the template's one static field that
    differs between designs (geom_rbound_hfield, for height fields alone)."""
    mx = mjx.put_model(spec.compile_model(design))
    return mjx_private.with_geom_rbound_hfield(mx, mjx_private.geom_rbound_hfield(mjx_engine.template()[0]))


def fields(mx: mjx.Model) -> dict:
    """Traced fields by dotted name, e.g. 'body_pos', 'stat.meaninertia'."""
    leaves = jax.tree_util.tree_flatten_with_path(mx)[0]
    return {".".join(k.name for k in path): np.asarray(leaf) for path, leaf in leaves}


DESIGNS = random_designs(5, seed=3)


@functools.cache
def built() -> list[mjx.Model]:
    """The builder's models of DESIGNS (the builder jitted, as the MJX engine runs it), one per design."""
    template, idx = mjx_engine.template()
    batch = jax.jit(lambda t, p: mjx_model.model_batch(t, idx, p))(template, Params.from_designs(DESIGNS))
    return [jax.tree.map(lambda x, i=i: x[i], batch) for i in range(len(DESIGNS))]


def test_ranges_cover_every_numeric_field():
    assert set(RANGES) == set(NUMERIC_FIELDS)


@pytest.mark.parametrize("i", range(len(DESIGNS)))
def test_fields_match_compiled_model(i):
    want, got = compiled(DESIGNS[i]), built()[i]
    # Same static fields (topology, types, addresses) and so the same compiled functions.
    assert jax.tree.structure(got) == jax.tree.structure(want)
    want_fields, got_fields = fields(want), fields(got)
    for name, (rtol, atol) in TOLERANCES.items():
        assert got_fields[name].shape == want_fields[name].shape, name
        np.testing.assert_allclose(got_fields[name], want_fields[name], rtol=rtol, atol=atol, err_msg=name)
    for name in want_fields.keys() - TOLERANCES.keys() - UNSET:  # and nothing else touched
        np.testing.assert_array_equal(got_fields[name], want_fields[name], err_msg=name)


def test_every_design_dependent_field_is_set():
    """Whatever differs between compiled designs is a field the builder sets (or a documented one
    MJX does not read); a new design-dependent field in model.py fails here."""
    base = fields(compiled(Design.baseline()))
    changed = {
        name for d in DESIGNS for name, value in fields(compiled(d)).items() if not np.array_equal(value, base[name])
    }
    assert changed <= set(TOLERANCES) | UNSET, changed - set(TOLERANCES) - UNSET


def test_two_design_batches_share_one_trace():
    template, idx = mjx_engine.template()
    traces = []

    @jax.jit
    def body_positions(template, params):
        traces.append(None)  # runs only while tracing
        mx = mjx_model.model_batch(template, idx, params)
        return jax.vmap(lambda m: mjx.kinematics(m, mjx.make_data(m).replace(qpos=m.qpos0)).xpos)(mx)

    a = body_positions(template, Params.from_designs(random_designs(3, seed=11)))
    b = body_positions(template, Params.from_designs(random_designs(3, seed=12)))
    assert len(traces) == 1
    assert not np.allclose(a, b)  # the designs' numbers did reach the model


# Rollout metrics: contact dynamics amplify the fields' float32 differences (<= 3e-6) over the
# 1000 steps; perturbing the host model's fields by 3e-7 moves them as much (drift and slip by
# up to 1e-5, the adhesion margin by 3e-3, power by 5e-5), so these bound that noise, not physics.
METRIC_TOLERANCES = {  # (rtol, atol); others (1e-4, 0)
    "climb_speed_m_s": (0.0, 3e-5),
    "slip_m": (0.0, 3e-5),  # m/s, m: tens of micrometres
    "min_adhesion_margin": (1e-2, 0.0),
    "peak_torque_ratio": (5e-3, 0.0),
}


@pytest.mark.slow  # ~2 min of compiles; the field-by-field test above covers the builder
def test_batched_rollout_matches_host_compiled_models():
    designs = [Design.baseline(), Design.baseline().replace(material="carbon_fibre", a1_m=0.08, cup_diameter_m=0.045)]
    cfg = RunConfig(duration_s=2.0, hold=True)
    angles = np.array([90.0])
    got, _ = mjx_engine.simulate_batch(designs, angles, cfg)
    host = jax.tree.map(lambda *xs: jnp.stack(xs), *[compiled(d) for d in designs])
    want, _ = mjx_engine.models_rollout(cfg)(host, Params.from_designs(designs), jnp.asarray(angles, jnp.float32))
    assert not got["fell"].any() and (got["min_attached_cups"] == 4).all()  # a run that holds
    for name, value in got.items():
        rtol, atol = METRIC_TOLERANCES.get(name, (1e-4, 0.0))
        np.testing.assert_allclose(value, np.asarray(want[name]), rtol=rtol, atol=atol, err_msg=name)
