"""How much of the Warp engine's step is the JAX glue around MuJoCo Warp's physics.

Times, in one process on the same worlds (designs around the baseline at 90 deg):
  - the engine's rollout (engines/warp.py: gait, IK, vacuum, the fold and solver statistics
    in JAX around each `mjx.step`);
  - the same rollout with `mjx.step` replaced by a no-op: the glue alone, doing the same
    arithmetic on the start state. (Holding the controls instead would change the physics'
    own cost: Warp's solver stops each world when it converges.)
The glue's share says whether fusing it into fewer kernels (or into Warp) can pay.

    python benchmarks/warp_glue.py --batch 32768 131072 --steps 200 --out glue.json
"""

from __future__ import annotations

import argparse
import functools
import json
import time
from pathlib import Path
from unittest import mock

import jax
import jax.numpy as jnp

import wallbot_mjx  # noqa: F401  (CPU-safe XLA flags before JAX starts)
from wallbot_mjx.engines import benchmark, warp
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.robot import spec
from wallbot_mjx.robot.design import Params


def glue_only(t: warp.Template, cfg: RunConfig):
    """The engine's batched rollout traced with `mjx.step` a no-op; call it inside `no_physics`."""
    return jax.jit(jax.vmap(functools.partial(warp.rollout_world, t, cfg=cfg), in_axes=(None, 0, 0)))


def timed(fn, *args) -> float:
    """Seconds of a second call (the first compiles, builds Warp's kernels and captures graphs)."""
    jax.block_until_ready(fn(*args))
    start = time.perf_counter()
    jax.block_until_ready(fn(*args))
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", nargs="+", type=int, default=[8192])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    t = warp.template()
    cfg = RunConfig(duration_s=args.steps * spec.TIMESTEP_S, warmup_cycles=0)
    rows = []
    for batch in args.batch:
        params = Params.from_designs(benchmark.designs_around_baseline(batch))
        angles = jnp.full((batch,), benchmark.BENCH_INCLINATION_DEG, jnp.float32)
        data = warp.make_data(t, batch)
        engine_s = timed(warp.batched_rollout(cfg), data, params, angles)
        with mock.patch.object(warp.mjx, "step", lambda m, d: d):  # traced on the first call, in here
            glue_s = timed(glue_only(t, cfg), data, params, angles)
        steps = batch * args.steps
        row = {"device": str(jax.devices()[0].device_kind), "batch": batch, "steps": args.steps,
               "engine_steps_per_s": steps / engine_s, "glue_only_steps_per_s": steps / glue_s,
               "glue_share": glue_s / engine_s}
        rows.append(row)
        print("  ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()), flush=True)
        if args.out:
            args.out.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
