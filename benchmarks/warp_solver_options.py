"""What the Warp engine's solver settings (a lower iteration cap, the dense Jacobian, ...) buy on a
sweep's climbs, and what they cost.

MuJoCo Warp steps its solver until the last world of the batch converges or the cap is hit
(100 Newton / 50 line-search iterations by MuJoCo's default), so a few worlds that never converge
could set the pace of all (on one H200 they did not: docs/gpu.md). This times, in one process on
the same worlds, a Sobol draw over sweeps/full.toml's space at its seven angles for its 16 s
(every design x angle one world), once at the engine's solver settings (the export's but for
warp.SOLVER_TOLERANCE) and once at each variant, and compares each variant's run against that
reference as the engine-agreement panel compares engines: verdict flips (fell, peeled, feasible)
and the relative differences of climb speed and mean power on the runs that stay on the wall.
Each run's time includes its batch shape's graph capture, as a sweep's chunk does.

    python benchmarks/warp_solver_options.py --designs 1170 \
        --variants iterations=8,ls_iterations=8 jacobian=dense --out solver.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from engine_agreement import compare, panel

import wallbot_mjx  # noqa: F401  (CPU-safe XLA flags before JAX starts)
from wallbot_mjx.engines import warp
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.robot import spec
from wallbot_mjx.robot.design import Params


def variant_options(variant: str) -> warp.Options:
    """'iterations=8,ls_iterations=8' (warp.Options' fields) -> Options; 'ref' -> the engine's settings."""
    if variant == "ref":
        return warp.Options()
    pairs = dict(item.split("=") for item in variant.split(","))
    cast = {"iterations": int, "ls_iterations": int, "tolerance": float}
    return warp.Options(**{k: cast.get(k, str)(v) for k, v in pairs.items()})


def run(designs, angles, cfg: RunConfig, options: warp.Options, again: bool = False) -> tuple[dict, dict]:
    """(metrics of numpy (n, k), timings and solver statistics) of one run, world
    w = design * k + angle as warp.run_worlds lays them out; `again` also times a second call of
    the compiled program, whose graphs are captured: the climb alone."""
    worlds = len(designs) * len(angles)
    params = Params.from_designs([d for d in designs for _ in angles])
    inclinations = jnp.asarray(np.tile(np.asarray(angles, np.float32), len(designs)))
    data = warp.make_data(warp.template(options), worlds)
    start = time.perf_counter()
    compiled = warp.batched_rollout(cfg, options).lower(data, params, inclinations).compile()
    compile_s = time.perf_counter() - start
    start = time.perf_counter()
    out, stats, _ = jax.tree.map(np.asarray, jax.block_until_ready(compiled(data, params, inclinations)))
    seconds = time.perf_counter() - start
    n_steps = round(cfg.duration_s / spec.TIMESTEP_S)
    if again:
        start = time.perf_counter()
        jax.block_until_ready(compiled(data, params, inclinations))
        again_s = time.perf_counter() - start
    limited = stats.limited_steps / n_steps
    row = {
        "options": {k: v for k, v in options._asdict().items() if v is not None},
        "worlds": worlds,
        "compile_s": compile_s,
        "seconds": seconds,
        "steps_per_s": worlds * n_steps / seconds,
        "solver_iterations_mean": float(np.mean(stats.iterations) / n_steps),
        "solver_iterations_max": int(np.max(stats.max_iterations)),
        "limited_step_fraction": float(np.mean(limited)),
        "worlds_ever_limited": int(np.sum(stats.limited_steps > 0)),
        "worlds_limited_over_1pct": int(np.sum(limited > 0.01)),
        "overflow": int(np.bitwise_or.reduce(stats.overflow)),
        "finite_fraction": float(np.mean(out["finite"])),
    }
    if again:
        row |= {"second_call_s": again_s, "second_call_steps_per_s": worlds * n_steps / again_s}
    return {k: np.asarray(v).reshape(len(designs), len(angles)) for k, v in out.items()}, row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=1170, help="1170 x 7 angles = 8190 worlds")
    parser.add_argument("--seed", type=int, default=11)
    parser.add_argument("--duration-s", type=float, default=16.0)
    parser.add_argument(
        "--variants",
        nargs="*",
        default=["iterations=20,ls_iterations=10", "iterations=8,ls_iterations=8"],
        help="warp.Options fields as k=v,k=v (iterations, ls_iterations, tolerance, cone, solver, jacobian); "
        "none: the reference alone",
    )
    parser.add_argument("--again", action="store_true", help="also time a second call of each variant's program")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    designs, config = panel(args.designs, args.seed)
    angles = tuple(float(a) for a in (0, 15, 30, 45, 60, 75, 90))
    config = dataclasses.replace(config, inclinations_deg=angles, duration_s=args.duration_s)
    cfg = RunConfig(duration_s=args.duration_s)
    # Warp's kernels build at a process's first step: a short warm-up keeps that out of the first timing.
    warp.run_worlds(designs[:8], angles[:1], RunConfig(duration_s=1.0, warmup_cycles=0))
    result = {"device": str(jax.devices()[0].device_kind), "designs": len(designs), "angles": angles}
    result |= {"config": config.name, "seed": args.seed, "runs": []}
    reference = None
    for variant in ["ref", *args.variants]:
        out, row = run(designs, angles, cfg, variant_options(variant), args.again)
        if reference is None:
            reference = out
        else:
            row["vs_reference"] = compare(reference, out, config)
        result["runs"].append(row)
        print(json.dumps(row), flush=True)
        if args.out:
            args.out.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
