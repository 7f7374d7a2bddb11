"""`wallbot bench`: engine throughput (steps/s) against MuJoCo C on every core, in one process.

`--engine mujoco_c` times the MuJoCo C engine end to end beside open-loop mujoco.rollout of the
same scenes (`--batch` counts designs; `--setup-only` its setup alone, for 10 000 designs);
`--c-engine` adds the closed-loop engine as the baseline row the batched engines are compared
with. Figures are printed and written as JSON row by row; nothing here asserts a time."""

from __future__ import annotations

import importlib
import json

from wallbot_mjx.cli import count, out_file
from wallbot_mjx.engines import benchmark


def add_arguments(parser) -> None:
    """Adds `wallbot bench`'s options to `parser`."""
    parser.add_argument(
        "--batch",
        nargs="+",
        type=count,
        default=[64, 256],
        help="batch sizes (designs at one inclination) of each --engine",
    )
    parser.add_argument("--steps", type=count, default=500, help="physics steps per rollout (2 ms each)")
    parser.add_argument("--c-batch", type=int, default=256, help="rollouts for the MuJoCo C baseline (0: skip it)")
    parser.add_argument(
        "--c-engine",
        action="store_true",
        help="also time the closed-loop MuJoCo C engine on --c-batch designs, a baseline row "
        "for the batched engines (ratio_vs_c_engine)",
    )
    parser.add_argument("--threads", type=count, default=None, help="MuJoCo C threads (default: every core)")
    parser.add_argument("--setup-only", action="store_true", help="mujoco_c: time the engine's setup alone")
    parser.add_argument(
        "--repeats",
        type=count,
        default=1,
        help="mujoco_c: time the engine and the open loop in turn this many times, reporting medians",
    )
    benchmark.add_solver_arguments(parser)
    parser.add_argument("--unroll", type=count, default=1, help="lax.scan unroll of the physics loop")
    parser.add_argument(
        "--engine",
        nargs="+",
        choices=("mjx", "warp", "mujoco_c"),
        default=["mjx"],
        help="the engines to time, each at every --batch (warp needs warp-lang; mujoco_c: the "
        "closed-loop engine end to end beside open-loop mujoco.rollout of its scenes)",
    )
    parser.add_argument("--jacobian", choices=("dense", "sparse"), default=None, help="warp: override the Jacobian")
    parser.add_argument("--graph-mode", default=None, help="warp: Warp's graph capture (none, jax, warp, ...)")
    parser.add_argument(
        "--guard", action="store_true", help="with solver overrides: how far they move the metrics of fixed designs"
    )
    parser.add_argument("--out", type=out_file, default=None, help="also write the rows as JSON here, row by row")


def main(args) -> int:
    """Runs `wallbot bench`: each --engine at each --batch (with --guard, the accuracy guard alone).

    Each row is printed and, with --out, written as JSON as soon as it is measured; returns 0."""
    options = benchmark.solver_options(args)
    if options and set(args.engine) == {"mujoco_c"}:
        raise ValueError(
            f"{', '.join('--' + k.replace('_', '-') for k in options)}: the MuJoCo C engine runs the export's "
            "solver; the overrides are for --engine mjx and warp"
        )
    for name in ("iterations", "ls_iterations", "tolerance"):
        if name in options and not options[name] > 0:
            raise ValueError(f"--{name.replace('_', '-')}: must be > 0, got {options[name]:g}")
    if args.c_batch < 0 or (args.c_engine and args.c_batch < 1):
        raise ValueError(f"--c-batch: {args.c_batch} rollouts; --c-engine needs at least 1, and 0 skips the baseline")
    rows: list[dict] = []

    def emit(row: dict) -> None:
        # written after every row: a run stopped at a time limit keeps what it measured
        rows.append(row)
        print("  ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()), flush=True)
        if args.out:
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(json.dumps(rows, indent=2) + "\n")

    if args.guard:
        emit(benchmark.accuracy_guard(options))
        return 0
    batched = [engine for engine in args.engine if engine != "mujoco_c"]
    baseline = benchmark.mujoco_c_run(args.c_batch, args.steps, args.threads) if args.c_batch and batched else None
    if baseline:
        emit(baseline)
    c_engine = benchmark.mujoco_c_engine_run(args.c_batch, args.steps, args.threads) if args.c_engine else None
    if c_engine:
        emit(c_engine)
    for engine in args.engine:
        for batch in args.batch:
            try:
                row = _run(engine, batch, args, options)
            except Exception as err:  # out of device memory ends the scan over batch sizes, not the benchmark
                if not any(word in str(err) for word in ("RESOURCE_EXHAUSTED", "out of memory")):
                    raise
                print(f"{engine} batch {batch}: {type(err).__name__}: {str(err).splitlines()[0]}", flush=True)
                break
            if baseline and engine in batched:
                row["ratio_vs_mujoco_c"] = row["steps_per_s"] / baseline["steps_per_s"]
            if c_engine and engine in batched:
                row["ratio_vs_c_engine"] = row["steps_per_s"] / c_engine["steps_per_s"]
            emit(row)
    return 0


def _run(engine: str, batch: int, args, options: dict) -> dict:
    if engine == "mjx":
        return benchmark.mjx_run(batch, args.steps, options, args.unroll)
    if engine == "mujoco_c":
        return benchmark.mujoco_c_engine_run(batch, args.steps, args.threads, args.setup_only, repeats=args.repeats)
    # imported here: warp-lang is optional
    warp_options = {**options, "jacobian": args.jacobian, "graph_mode": args.graph_mode}
    return importlib.import_module("wallbot_mjx.engines.warp").bench_run(
        benchmark.designs_around_baseline(batch),
        benchmark.BENCH_INCLINATION_DEG,
        args.steps,
        {k: v for k, v in warp_options.items() if v is not None},
    )
