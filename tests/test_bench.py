"""`wallbot bench`: the parts that need no MJX compile (the MJX figures come from benchmarks/)."""

import argparse
import importlib.util
import json
import re
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from wallbot_mjx.cli import bench as bench_cli
from wallbot_mjx.engines import benchmark

_spec = importlib.util.spec_from_file_location(
    "profile_script", Path(__file__).parents[1] / "benchmarks" / "mjx_profile.py"
)
profile_script = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(profile_script)


def test_solver_knobs_reach_the_template():
    opt = benchmark.tuned_template(
        {"iterations": 4, "ls_iterations": 3, "cone": "pyramidal", "solver": "cg", "tolerance": 1e-6}
    ).opt
    assert (opt.iterations, opt.ls_iterations) == (4, 3)
    assert opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL and opt.solver == mujoco.mjtSolver.mjSOL_CG
    assert np.isclose(opt.tolerance, 1e-6) and opt.tolerance.dtype == benchmark.tuned_template({}).opt.tolerance.dtype
    assert benchmark.tuned_template({}).opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC  # the reference is untouched


def test_mujoco_c_baseline_row_is_written_as_it_is_measured(tmp_path):
    parser = argparse.ArgumentParser()
    bench_cli.add_arguments(parser)
    out = tmp_path / "bench.json"
    args = parser.parse_args(["--batch", "1", "--steps", "20", "--c-batch", "4", "--threads", "2", "--out", str(out)])
    args.batch = []  # the MuJoCo C row alone: no MJX compile in the default suite
    assert bench_cli.main(args) == 0
    (row,) = json.loads(out.read_text())
    assert row["engine"] == "mujoco_c" and row["batch"] == 4 and row["steps"] == 20
    assert row["steps_per_s"] > 0


def test_mujoco_c_engine_row_times_the_engine_beside_open_loop_rollouts(tmp_path):
    """`wallbot bench --engine mujoco_c`: the engine end to end and open-loop mujoco.rollout of its
    scenes, both rows' steps counted alike; the closed-loop engine also as the batched engines'
    baseline row (--c-engine). The figures are measured, not asserted beyond being there."""
    parser = argparse.ArgumentParser()
    bench_cli.add_arguments(parser)
    out = tmp_path / "bench.json"
    # 500 steps: the tables compiled for tests/test_engine_c.py's SHORT runs serve these too
    args = parser.parse_args(
        [
            "--engine",
            "mujoco_c",
            "--batch",
            "3",
            "--steps",
            "500",
            "--threads",
            "2",
            "--c-batch",
            "2",
            "--c-engine",
            "--repeats",
            "2",
            "--out",
            str(out),
        ]
    )
    assert bench_cli.main(args) == 0
    baseline, row = json.loads(out.read_text())
    assert row["repeats"] == 2 and len(row["ratios"]) == 2 and baseline["repeats"] == 1  # the baseline row: once
    assert baseline["engine"] == row["engine"] == "mujoco_c_engine" and baseline["designs"] == 2
    assert (row["designs"], row["steps"], row["chunks"]) == (3, 500, 1) and "ratio_vs_c_engine" not in row
    assert row["steps_per_s"] > 0 and row["open_loop_steps_per_s"] > 0 and row["setup_ms_per_design"] > 0
    assert row["finite_fraction"] == 1.0
    assert row["ratio_vs_open_loop"] == row["open_loop_s"] / row["engine_s"]


def test_profile_attributes_kernels_to_named_scopes(tmp_path):
    """The profile script reads a real jax.profiler trace (here of the CPU runtime) and finds
    each op's name stack in XLA's optimised HLO: a Cholesky inside a scope named like MJX's
    solver lands in the solver's Cholesky line."""

    @jax.jit
    def f(x):
        with jax.named_scope("step"), jax.named_scope("solve"):
            return jnp.linalg.cholesky(x @ x.T + 64.0 * jnp.eye(64))

    x = jnp.ones((64, 64))
    compiled = f.lower(x).compile()
    names = profile_script.op_names(compiled.as_text())
    assert any("step/solve/" in name and "cholesky" in name for name in names.values())
    jax.block_until_ready(compiled(x))
    with jax.profiler.trace(str(tmp_path)):
        jax.block_until_ready(compiled(x))
    modules = set(re.findall(r"^HloModule ([\w.\-]+)", compiled.as_text(), re.MULTILINE))
    events, _ = profile_script.kernel_times(str(tmp_path), modules)
    phases = {profile_script.phase(names.get(op)) for op, _ in events}
    assert "solver: Cholesky" in phases
    assert (
        profile_script.phase(
            "jit(run)/vmap()/while/body/closed_call/step/forward/solve/while/body/while/body/"
            "closed_call/_linesearch.<locals>.body/reduce"
        )
        == "solver: line search"
    )
    assert profile_script.phase(None) == profile_script.UNATTRIBUTED


def test_guard_compares_only_designs_that_stay_on_the_wall():
    ref = {
        "fell": np.array([False, False, True]),
        "peeled": np.array([False, False, False]),
        "climb_speed_m_s": np.array([0.010, 0.0002, 5.0]),
        "mean_power_w": np.array([40.0, 30.0, 1.0]),
    }
    new = dict(ref, peeled=np.array([False, True, False]), climb_speed_m_s=np.array([0.0101, 0.0, 9.0]))
    row = benchmark.compare_metrics(ref, new)
    assert (row["failed_reference"], row["failed_tuned"], row["verdict_flips"]) == (1, 2, 1)
    # only the first design stayed on the wall under both: 1 % faster, same power; the fallen
    # third design's slide (5 -> 9 m/s) is not compared
    assert np.isclose(row["max_rel_change_speed"], 0.01) and row["max_rel_change_power"] == 0.0
