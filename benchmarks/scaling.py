"""Evaluations per second of one batched sweep chunk against the number of devices.

    python benchmarks/scaling.py --batch 8192 --steps 500 [--devices 1 2 4 8]

Each row runs the same designs (a multiple of every device count) on the first k local
devices through `simulate_batch` (a 1-D mesh over the designs axis) and prints
evaluations/s and the efficiency against k x the one-device rate. On a CPU,
XLA_FLAGS=--xla_force_host_platform_device_count=4 makes four devices of one CPU (a
correctness check, not a speed-up).
"""

from __future__ import annotations

import argparse
import json
import time

import jax

from wallbot_mjx.engines.benchmark import designs_around_baseline
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.engines.mjx import simulate_batch
from wallbot_mjx.robot.spec import TIMESTEP_S


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=8192)
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--devices", type=int, nargs="+", default=None)
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    available = jax.local_devices()
    counts = args.devices or [k for k in (1, 2, 4, 8, 16) if k <= len(available)]
    designs = designs_around_baseline(args.batch)
    cfg = RunConfig(duration_s=args.steps * TIMESTEP_S, warmup_cycles=0)
    rows = []
    for k in counts:
        devices = available[:k]
        simulate_batch(designs, [90.0], cfg, devices=devices)  # compile and warm
        start = time.perf_counter()
        simulate_batch(designs, [90.0], cfg, devices=devices)
        seconds = time.perf_counter() - start
        rate = args.batch / seconds
        base = rows[0]["evals_per_s"] / rows[0]["devices"] if rows else rate / k
        rows.append(
            {
                "devices": k,
                "device_kind": available[0].device_kind,
                "batch": args.batch,
                "steps": args.steps,
                "seconds": seconds,
                "evals_per_s": rate,
                "steps_per_s": rate * args.steps,
                "efficiency": rate / (base * k),
            }
        )
        print(json.dumps(rows[-1]), flush=True)
    if args.out:
        with open(args.out, "w") as f:
            json.dump(rows, f, indent=2)


if __name__ == "__main__":
    main()
