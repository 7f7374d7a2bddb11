"""Whether Warp's kernels can be kept between processes: a probe of the graph-capture failure.

Warp 1.18 failed the graph capture of a process's second compiled batch shape ("Warp error: unknown
stream") when its kernels came from an earlier process's cache (docs/gpu.md). This runs 3, 1 and 2
worlds, one shape after another, with the kernel cache in --cache, and prints each shape's outcome
and time. Run it more than once on one cache folder: the first process builds the kernels, the
others load them. The engine keeps JAX's stream registered in Warp
(warp.keep_foreign_streams_registered); --warp-streams undoes that, as Warp has it.

    python benchmarks/warp_kernel_cache.py --cache /tmp/kernels [--warp-streams]
"""

from __future__ import annotations

import argparse
import json
import time

import wallbot_mjx  # noqa: F401  (CPU-safe XLA flags before JAX starts)
from wallbot_mjx.engines import warp
from wallbot_mjx.engines.benchmark import designs_around_baseline
from wallbot_mjx.engines.fold import RunConfig


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cache", required=True, help="Warp's kernel cache folder, shared by the probe's processes")
    parser.add_argument("--warp-streams", action="store_true", help="Warp's own wp.Stream deletion")
    parser.add_argument("--worlds", type=int, nargs="+", default=[3, 1, 2])
    args = parser.parse_args()
    warp.wp.config.kernel_cache_dir = args.cache  # before Warp starts, in place of its default folder
    warp.keep_foreign_streams_registered(not args.warp_streams)
    designs = designs_around_baseline(max(args.worlds))
    cfg = RunConfig(duration_s=1.0, warmup_cycles=0)
    for n in args.worlds:
        start = time.perf_counter()
        try:
            warp.run_worlds(designs[:n], (90.0,), cfg)
            outcome = "ran"
        except Exception as error:  # noqa: BLE001  (the probe reports any failure and goes on)
            outcome = f"{type(error).__name__}: {str(error).splitlines()[0][:160]}"
        row = {"worlds": n, "warp_streams": args.warp_streams, "outcome": outcome, "s": time.perf_counter() - start}
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
