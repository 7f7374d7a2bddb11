"""`wallbot bench`: batched MJX throughput against MuJoCo C (`mujoco.rollout`, a thread per core).

Both engines run the real robot: MJX the full rollout (gait, IK, suction, metrics) through
`simulate`'s compiled function; MuJoCo C the exported model with native adhesion actuators
and the same gait precomputed as open-loop controls (export.open_loop), the same number of
steps. Figures are printed and written as JSON; nothing here asserts a time.
"""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from wallbot_mjx import export, ik, model, simulate
from wallbot_mjx.design import Design, Params
from wallbot_mjx.rollout import RunConfig

BENCH_INCLINATION_DEG = 90.0


def designs_around_baseline(n: int, seed: int = 0) -> list[Design]:
    """n designs with link lengths, cup and stand-off within +-15 % of the baseline's."""
    rng = np.random.default_rng(seed)
    base = Design.baseline()
    varied = ("a1_m", "a2_m", "a3_m", "a4_m", "cup_diameter_m", "standoff_m", "stride_m")
    out = []
    for _ in range(n):
        out.append(base.replace(**{f: getattr(base, f) * rng.uniform(0.85, 1.15) for f in varied}))
    return out


def _block(tree):
    return jax.tree.map(lambda x: x.block_until_ready() if hasattr(x, "block_until_ready") else x, tree)


def mjx_run(batch: int, n_steps: int, options: dict | None = None, seed: int = 0) -> dict:
    """Times one batched rollout of `batch` designs x 1 inclination for `n_steps` steps."""
    cfg = RunConfig(duration_s=n_steps * model.TIMESTEP_S, warmup_cycles=0)
    template, _ = simulate._template()
    if options:
        template = template.replace(opt=template.opt.replace(**options))
    params = Params.from_designs(designs_around_baseline(batch, seed))
    angles = jnp.full((1,), BENCH_INCLINATION_DEG, jnp.float32)
    fn = simulate.batched_rollout(cfg)
    start = time.perf_counter()
    compiled = fn.lower(template, params, angles).compile()
    compile_s = time.perf_counter() - start
    _block(compiled(template, params, angles))  # warm: allocations, autotuning
    start = time.perf_counter()
    out, _ = _block(compiled(template, params, angles))
    run_s = time.perf_counter() - start
    memory = compiled.memory_analysis()
    per_variant = None
    if memory is not None:
        per_variant = (memory.temp_size_in_bytes + memory.argument_size_in_bytes
                       + memory.output_size_in_bytes) / batch
    return {
        "engine": "mjx", "device": str(jax.devices()[0].device_kind), "batch": batch, "steps": n_steps,
        "compile_s": compile_s, "run_s": run_s,
        # run_s covers building the models on device, the rollout and the metrics
        "steps_per_s": batch * n_steps / run_s, "evals_per_s": batch / run_s,
        "bytes_per_variant": per_variant, "finite_fraction": float(np.mean(np.asarray(out["finite"]))),
        "options": options or {},
    }


def accuracy_guard(options: dict, n: int = 32, duration_s: float = 12.0) -> dict:
    """How far tuned solver options move the metrics of n fixed designs at 90 deg from the
    reference settings: the largest relative change of climb speed and of mean power, and
    how many designs change their fell/peeled verdict."""
    designs = designs_around_baseline(n, seed=1)
    cfg = RunConfig(duration_s=duration_s)
    template, _ = simulate._template()
    tuned = template.replace(opt=template.opt.replace(**options))
    params = Params.from_designs(designs)
    angles = jnp.full((1,), BENCH_INCLINATION_DEG, jnp.float32)
    fn = simulate.batched_rollout(cfg)
    ref, _ = fn(template, params, angles)
    new, _ = fn(tuned, params, angles)
    rel = lambda k: float(np.max(np.abs(np.asarray(new[k]) - np.asarray(ref[k])) / np.abs(np.asarray(ref[k]))))  # noqa: E731
    flips = int(np.sum((np.asarray(new["fell"]) != np.asarray(ref["fell"]))
                       | (np.asarray(new["peeled"]) != np.asarray(ref["peeled"]))))
    return {"engine": "accuracy_guard", "options": options, "designs": n, "duration_s": duration_s,
            "max_rel_change_speed": rel("climb_speed_m_s"), "max_rel_change_power": rel("mean_power_w"),
            "verdict_flips": flips}


def mujoco_c_run(batch: int, n_steps: int, threads: int | None = None) -> dict:
    """Times mujoco.rollout of the baseline export, `batch` rollouts of `n_steps` steps."""
    threads = threads or os.cpu_count() or 1
    design = Design.baseline()
    p = Params.from_designs(design)
    m = model.compile_model(design, BENCH_INCLINATION_DEG, native_adhesion=True)
    idx = model.index(m)
    d = mujoco.MjData(m)
    d.qpos[idx.leg_qpos.reshape(-1)] = np.asarray(ik.solve_legs(p, ik.stance_feet(p)).theta).reshape(-1)
    mujoco.mj_forward(m, d)
    state = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    control = np.broadcast_to(export.open_loop(p, n_steps).ctrl, (batch, n_steps, m.nu))
    datas = [mujoco.MjData(m) for _ in range(threads)]
    initial = np.tile(state, (batch, 1))
    with mj_rollout.Rollout(nthread=threads) as runner:
        runner.rollout(m, datas, initial[:1], control[:1], nstep=n_steps)  # warm the pool
        start = time.perf_counter()
        runner.rollout(m, datas, initial, np.ascontiguousarray(control), nstep=n_steps)
        run_s = time.perf_counter() - start
    return {"engine": "mujoco_c", "device": f"{platform.processor() or platform.machine()} x{threads} threads",
            "batch": batch, "steps": n_steps, "run_s": run_s, "steps_per_s": batch * n_steps / run_s}


def add_arguments(parser) -> None:
    parser.add_argument("--batch", nargs="+", type=int, default=[64, 256])
    parser.add_argument("--steps", type=int, default=500, help="physics steps per rollout (2 ms each)")
    parser.add_argument("--c-batch", type=int, default=256, help="rollouts for the MuJoCo C baseline")
    parser.add_argument("--threads", type=int, default=None, help="MuJoCo C threads (default: every core)")
    parser.add_argument("--iterations", type=int, default=None, help="override the solver iterations")
    parser.add_argument("--ls-iterations", type=int, default=None, help="override the line-search iterations")
    parser.add_argument("--guard", action="store_true",
                        help="with --iterations/--ls-iterations: how far they move the metrics of fixed designs")
    parser.add_argument("--out", type=Path, default=None, help="also write the rows as JSON here")


def main(args) -> int:
    options = {k: v for k, v in (("iterations", args.iterations), ("ls_iterations", args.ls_iterations))
               if v is not None}
    if args.guard:
        rows = [accuracy_guard(options)]
        _print(rows[-1])
        return _write(rows, args.out)
    rows = [mujoco_c_run(args.c_batch, args.steps, args.threads)]
    _print(rows[-1])
    for batch in args.batch:
        try:
            rows.append(mjx_run(batch, args.steps, options))
        except Exception as err:  # out of memory ends the scan over batch sizes, not the benchmark
            print(f"mjx batch {batch}: {type(err).__name__}: {str(err).splitlines()[0]}")
            break
        rows[-1]["ratio_vs_mujoco_c"] = rows[-1]["steps_per_s"] / rows[0]["steps_per_s"]
        _print(rows[-1])
    return _write(rows, args.out)


def _write(rows: list[dict], out: Path | None) -> int:
    if out:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(rows, indent=2) + "\n")
    return 0


def _print(row: dict) -> None:
    print("  ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()), flush=True)
