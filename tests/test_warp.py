"""The Warp engine (MJX's Warp backend) on Warp's CPU device, against the MJX-JAX engine.

Skipped where warp-lang is not installed. On a 2-core CPU the module takes 110 s (the 2 x 2
fixture, Warp and MJX-JAX, 50-80 s, mostly compiles; the compile test ~20 s), and 155 s the
first time, when Warp builds its kernels into its kernel cache.
"""

import types

import jax
import numpy as np
import pytest

pytest.importorskip("warp", reason="the warp engine needs warp-lang (pip install warp-lang==1.18.0)")

from warp._src import context as warp_context  # noqa: E402  (the runtime whose stream calls the test counts)

from helpers import CARBON  # noqa: E402
from wallbot_mjx.engines import mjx, mujoco_c, warp  # noqa: E402
from wallbot_mjx.engines.fold import RunConfig  # noqa: E402
from wallbot_mjx.robot import spec  # noqa: E402
from wallbot_mjx.robot.design import Design  # noqa: E402

DESIGNS = [Design.baseline(), CARBON]  # aluminium and carbon fibre with shorter links: far apart
ANGLES = [90.0, 45.0]
# measured over [0.5, 1.5) s, all four cups held; a trace row every 25 steps (what calibrate fits)
CFG = RunConfig(duration_s=1.5, hold=True, trace_every=25)
# Warp against MJX-JAX on these 2 x 2 runs, measured (largest relative gap): mean power 5e-5,
# peak torque 5e-3, adhesion margin 1.0e-2. The engines differ in where suction acts (native
# adhesion on this step's contacts; MJX's wrench on the last step's) and in the solver budget
# (100/50 vs 10/10). Each bound is 4x or more the measured gap and far below the 14-23 % by
# which the worlds' powers differ: a world run on another world's model rows (nested vmaps
# did that, off by 11-16 %) fails here.
RTOL = {"mean_power_w": 1e-3, "peak_torque_ratio": 2e-2, "min_adhesion_margin": 5e-2}
WORLDS_APART = 0.1  # designs (rows) and inclinations (columns) differ in mean power by more than this


@pytest.fixture(scope="module", autouse=True)
def on_cpu():
    with jax.default_device(jax.devices("cpu")[0]):
        yield


@pytest.fixture(scope="module")
def warp_runs(on_cpu):
    return warp.simulate_batch(DESIGNS, ANGLES, CFG)


@pytest.fixture(scope="module")
def both_engines(warp_runs) -> tuple[dict, dict]:
    return warp_runs[0], mjx.simulate_batch(DESIGNS, ANGLES, CFG)[0]


def test_trace_rows_match_mujoco_c(warp_runs):
    """The rows `wallbot calibrate --engine warp` fits, against MuJoCo C's on the same 2 x 2 runs.

    Measured on these runs: the body's position within 5.3e-6 m, the power within 2.4e-3 W of ~30 W
    (8e-5), time, vacuum and attachment equal. The bounds are ~10x that; the designs' bodies sit
    1e-3 m and more apart, their powers 14-23 %: another world's rows fail."""
    got = warp_runs[1]
    want = mujoco_c.simulate_batch(DESIGNS, ANGLES, CFG)[1]
    assert {f: np.shape(v) for f, v in got._asdict().items()} == {f: np.shape(v) for f, v in want._asdict().items()}
    np.testing.assert_allclose(got.time_s, want.time_s, rtol=1e-6)
    np.testing.assert_allclose(got.body_pos, want.body_pos, atol=5e-5)
    np.testing.assert_allclose(got.power_w, want.power_w, rtol=1e-3)
    np.testing.assert_array_equal(got.attached, want.attached)
    np.testing.assert_allclose(got.vacuum, want.vacuum, atol=1e-6)
    assert np.abs(got.body_pos[0] - got.body_pos[1]).max() > 1e-3


def test_designs_x_inclinations_match_mjx(both_engines):
    got, want = both_engines
    assert got.keys() == want.keys()
    assert {k: v.shape for k, v in got.items()} == {k: (2, 2) for k in want}
    for key in ("fell", "peeled", "min_attached_cups", "reachable", "finite"):
        np.testing.assert_array_equal(got[key], want[key], err_msg=key)
    assert not got["fell"].any() and (got["min_attached_cups"] == 4).all()
    for key, rtol in RTOL.items():
        np.testing.assert_allclose(got[key], want[key], rtol=rtol, err_msg=key)
    power = got["mean_power_w"]
    assert (np.abs(power[0] - power[1]) > WORLDS_APART * power.min()).all()
    assert (np.abs(power[:, 0] - power[:, 1]) > WORLDS_APART * power.min()).all()


def test_two_design_batches_of_one_shape_share_one_compile(monkeypatch):
    traces = []
    rollout_world = warp.rollout_world

    def counted(*args, **kwargs):
        traces.append(None)  # runs only while tracing
        return rollout_world(*args, **kwargs)

    monkeypatch.setattr(warp, "rollout_world", counted)
    warp.batched_rollout.cache_clear()
    cfg = RunConfig(duration_s=0.6, hold=True)  # measured over [0.5, 0.6) s
    a, _ = warp.simulate_batch(DESIGNS, [90.0], cfg)
    b, _ = warp.simulate_batch(
        [CARBON.replace(cup_diameter_m=0.045), Design.baseline().replace(a1_m=0.08)], [90.0], cfg
    )
    warp.batched_rollout.cache_clear()  # the counting trace stays behind otherwise
    assert len(traces) == 1
    assert not np.allclose(a["mean_power_w"], b["mean_power_w"], rtol=1e-3)  # new designs reached the model


def test_a_wrapper_of_jax_stream_leaves_it_registered(monkeypatch):
    """Deleting a wp.Stream wrapper of a stream it does not own (JAX's, wrapped anew at each graph
    capture) unregistered the stream under a newer wrapper and failed that capture on an H100 at a
    process's second shape (docs/gpu.md): the engine's deletion leaves it registered, and still
    destroys the streams Warp owns."""
    calls = []
    core = types.SimpleNamespace(
        wp_cuda_stream_unregister=lambda *_: calls.append("unregister"),
        wp_cuda_stream_destroy=lambda *_: calls.append("destroy"),
    )
    monkeypatch.setattr(warp_context.runtime, "core", core)
    for owner in (False, True):
        stream = warp.wp.Stream.__new__(warp.wp.Stream)  # a wrapper without a CUDA device behind it
        stream.cuda_stream, stream.owner, stream.device = 1, owner, types.SimpleNamespace(context=None)
        stream.__del__()
        stream.cuda_stream = None  # nothing left to release when the object goes
    assert calls == ["destroy"]


def test_the_solver_stops_at_the_engine_tolerance():
    """The engine stops Newton at SOLVER_TOLERANCE (docs/gpu.md measured it against the export's
    1e-8 on a GPU); every other solver setting is the export's."""
    host = warp.template().host
    export = mujoco_c.instrument(spec.mujoco_c_spec(Design.baseline(), 90.0)).compile()
    assert host.opt.tolerance == pytest.approx(warp.SOLVER_TOLERANCE)
    assert export.opt.tolerance == pytest.approx(1e-8)
    assert (host.opt.iterations, host.opt.ls_iterations, host.opt.cone) == (
        export.opt.iterations,
        export.opt.ls_iterations,
        export.opt.cone,
    )
    assert warp.template(warp.Options(tolerance=None)).host.opt.tolerance == pytest.approx(1e-8)
