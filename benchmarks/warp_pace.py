"""What paces a sweep's climb on the Warp engine, and a bench from the start pose.

MuJoCo Warp steps every world of a batch together: each Newton iteration of a step is launched
while any world is still unconverged, so a batch step runs as many iterations as its slowest world
(its pace), not their mean. A 200-step bench from the start pose runs 1.5 times as fast as a
sweep's climb (docs/gpu.md). This runs the engine's rollout (its start, its step) once on each of
two sets of worlds, in one process, and records every step's Newton iterations and constraint
rows of every world, and every world's fall (warp_solver_options.py times such runs):
  - climb: a Sobol draw over sweeps/full.toml's space at its seven angles for --duration-s;
  - bench: `wallbot bench`'s designs around the baseline at 90 deg, as many worlds, 200 steps.
For each it prints, per --segment-s of the run, the mean and the pace of iterations (the most of
any world, step by step), the rows of a world (mean and most) and the share fallen.

    python benchmarks/warp_pace.py --designs 1170 --duration-s 16 --out pace.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from engine_agreement import panel
from warp_solver_options import variant_options

import wallbot_mjx  # noqa: F401  (CPU-safe XLA flags before JAX starts)
from wallbot_mjx.engines import benchmark, mjx_private, warp
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.robot import spec
from wallbot_mjx.robot.design import Params

ANGLES = (0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0)


class Steps(NamedTuple):
    """Every step of one world."""

    iterations: jnp.ndarray  # (n,) int16 Newton iterations
    rows: jnp.ndarray  # (n,) int16 constraint rows
    fell: jnp.ndarray  # (n,) bool, the fold's fall verdict after the step


def recorded(t: warp.Template, cfg: RunConfig):
    """jit of (data, params (w,), inclinations (w,)) -> Steps (w, n): the engine's rollout
    (warp.rollout_world's start and steps), recording each step."""

    def one(data, p, inclination_deg):
        mx = warp.world_model(t, p, inclination_deg)

        def body(s, i):
            s, _ = warp.step(t, mx, p, cfg, s, i)
            d = s.data
            return s, Steps(
                mjx_private.solver_iterations(d).astype(jnp.int16),
                mjx_private.constraint_rows(d).astype(jnp.int16),
                s.acc.fell,
            )

        _, steps = jax.lax.scan(body, warp.initial_state(t, mx, data, p, cfg), jnp.arange(cfg.n_steps))
        return steps

    return jax.jit(jax.vmap(one, in_axes=(None, 0, 0)))


def measure(t: warp.Template, designs, angles, duration_s: float, segment_s: float) -> dict:
    """Rate and per-segment pace of every design at every angle (world w = design * k + angle)."""
    cfg = RunConfig(duration_s=duration_s, warmup_cycles=0)
    worlds = len(designs) * len(angles)
    params = Params.from_designs([d for d in designs for _ in angles])
    inclinations = jnp.asarray(np.tile(np.asarray(angles, np.float32), len(designs)))
    data = warp.make_data(t, worlds)
    run = recorded(t, cfg)
    began = time.perf_counter()
    steps = jax.tree.map(np.asarray, jax.block_until_ready(run(data, params, inclinations)))
    seconds = time.perf_counter() - began  # with the compile, Warp's kernels and graph capture
    per = max(1, round(segment_s / spec.TIMESTEP_S))
    segments = []
    for first in range(0, cfg.n_steps, per):
        cut = slice(first, first + per)
        niter, rows = steps.iterations[:, cut], steps.rows[:, cut]
        pace = niter.max(axis=0)  # the most iterations of any world, step by step
        segments.append(
            {
                "t_s": [first * spec.TIMESTEP_S, min(first + per, cfg.n_steps) * spec.TIMESTEP_S],
                "iterations_mean": float(niter.mean()),
                "iterations_pace": float(pace.mean()),
                "iterations_pace_p50_p90_max": [
                    float(np.median(pace)),
                    float(np.percentile(pace, 90)),
                    int(pace.max()),
                ],
                "rows_mean": float(rows.mean()),
                "rows_most": int(rows.max()),
                "fell_fraction": float(steps.fell[:, cut][:, -1].mean()),
            }
        )
    return {
        "worlds": worlds,
        "steps": cfg.n_steps,
        "seconds_with_compile": seconds,
        "iterations_mean": float(steps.iterations.mean()),
        "iterations_pace": float(steps.iterations.max(axis=0).mean()),
        "segments": segments,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=1170, help="1170 x 7 angles = 8190 worlds")
    parser.add_argument("--seed", type=int, default=11)
    parser.add_argument("--duration-s", type=float, default=16.0)
    parser.add_argument("--segment-s", type=float, default=2.0)
    parser.add_argument("--options", default="ref", help="warp.Options as k=v,k=v (warp_solver_options.py's)")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    t = warp.template(variant_options(args.options))
    designs, _ = panel(args.designs, args.seed)
    result = {"device": str(jax.devices()[0].device_kind), "options": args.options, "seed": args.seed}
    worlds = len(designs) * len(ANGLES)
    sets = {
        "bench": (benchmark.designs_around_baseline(worlds), (benchmark.BENCH_INCLINATION_DEG,), 200 * spec.TIMESTEP_S),
        "climb": (designs, ANGLES, args.duration_s),
    }
    for name, (these, angles, duration_s) in sets.items():
        result[name] = measure(t, these, angles, duration_s, min(args.segment_s, duration_s))
        print(name, json.dumps({k: v for k, v in result[name].items() if k != "segments"}), flush=True)
        for row in result[name]["segments"]:
            print(" ", json.dumps(row), flush=True)
        if args.out:
            args.out.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
