"""Where the Warp engine's step spends the GPU's time: every kernel of a sweep's climb, by name.

Runs the engine's rollout (engines/warp.py) on a Sobol draw over sweeps/full.toml's space at its
seven angles, every design x angle one world, under `jax.profiler.trace`, and sums each kernel's
device time from the trace (CUPTI's, read back with `jax.profiler.ProfileData`). Warp's graph
capture is off (`graph_mode="none"`): the kernels then run one launch at a time, so the wall time
is longer than the engine's, but each kernel's device time is its own and the trace names every
one. Kernels are grouped by name with Warp's hash suffix cut off; XLA's (the JAX glue: gait, IK,
vacuum, fold) are one group. Times are per physics step of the whole batch, and the engine's own
wall time per step (graph capture on, a second call) is timed beside them in the same process.
A kernel launched more than once a step (the solver's, once per Newton iteration while any world
of the batch is unconverged) is also timed by its launch's place in the step: whether the
iterations after most worlds have converged cost as much as the first.

    python benchmarks/warp_kernels.py --designs 4096 --duration-s 2 --out kernels.json
"""

from __future__ import annotations

import argparse
import collections
import json
import re
import tempfile
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from engine_agreement import panel
from warp_pace import ANGLES

import wallbot_mjx  # noqa: F401  (CPU-safe XLA flags before JAX starts)
from wallbot_mjx.engines import warp
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.robot.design import Params

# Warp names a CUDA kernel <python name>_<module hash>_cuda_kernel_forward
_WARP_KERNEL = re.compile(r"^(.*?)(?:_[0-9a-f]{7,})?_cuda_kernel_forward$")
STEP_MARKER = "_kinematics_branch"  # launched once at each step's start (mj_kinematics)
XLA = "XLA (the JAX glue, copies)"


def kernel_group(name: str) -> str:
    """A trace event's kernel name -> its group: the Warp kernel's Python name, else XLA."""
    match = _WARP_KERNEL.match(name)
    return match.group(1) if match else XLA


def device_kernels(trace_dir: str) -> list[tuple[str, float]]:
    """(kernel name, seconds) of every kernel on the trace's GPU stream lines, in launch order."""
    data = jax.profiler.ProfileData.from_file(str(max(Path(trace_dir).rglob("*.xplane.pb"))))
    events = []
    for plane in data.planes:
        if not plane.name.startswith("/device:GPU"):
            continue
        for line in plane.lines:
            if line.name.startswith("Stream"):  # other lines summarise the streams' kernels again
                events += [(event.start_ns, event.name, event.duration_ns * 1e-9) for event in line.events]
    return [(name, seconds) for _, name, seconds in sorted(events)]


def by_launch(events: list[tuple[str, float]], groups: set[str], most: int = 12) -> dict[str, list[float]]:
    """For each of `groups`: mean ms of its k-th launch in a step (k = 1..most), steps cut at STEP_MARKER."""
    sums = {g: np.zeros(most) for g in groups}
    counts = {g: np.zeros(most) for g in groups}
    seen = collections.Counter()
    for name, seconds in events:
        group = kernel_group(name)
        if group == STEP_MARKER:
            seen.clear()
        elif group in groups and seen[group] < most:
            sums[group][seen[group]] += seconds
            counts[group][seen[group]] += 1
            seen[group] += 1
    return {g: [round(1e3 * s / c, 4) if c else None for s, c in zip(sums[g], counts[g])] for g in groups}


def timed_call(fn, *args) -> float:
    start = time.perf_counter()
    jax.block_until_ready(fn(*args))
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=4096, help="4096 x 7 angles: the full sweep's chunk")
    parser.add_argument("--seed", type=int, default=11)
    parser.add_argument("--duration-s", type=float, default=2.0)
    parser.add_argument("--top", type=int, default=40)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    designs, _ = panel(args.designs, args.seed)
    worlds = len(designs) * len(ANGLES)
    params = Params.from_designs([d for d in designs for _ in ANGLES])
    inclinations = jnp.asarray(np.tile(np.asarray(ANGLES, np.float32), len(designs)))
    cfg = RunConfig(duration_s=args.duration_s, warmup_cycles=0)
    steps = worlds * cfg.n_steps
    result = {"device": str(jax.devices()[0].device_kind), "worlds": worlds, "steps": cfg.n_steps}

    captured = warp.Options()
    data = warp.make_data(warp.template(captured), worlds)
    run = warp.batched_rollout(cfg, captured)
    result["first_call_s"] = timed_call(run, data, params, inclinations)  # compile, kernels, capture
    result["engine_s"] = timed_call(run, data, params, inclinations)
    result["engine_steps_per_s"] = steps / result["engine_s"]
    print(json.dumps(result), flush=True)

    uncaptured = warp.Options(graph_mode="none")
    run = warp.batched_rollout(cfg, uncaptured)
    timed_call(run, data, params, inclinations)
    with tempfile.TemporaryDirectory() as trace_dir:
        with jax.profiler.trace(trace_dir):
            result["uncaptured_s"] = timed_call(run, data, params, inclinations)
        events = device_kernels(trace_dir)
    if not events:
        raise SystemExit("no GPU kernels in the trace: run this on a GPU")
    per_group = collections.defaultdict(lambda: [0.0, 0])
    for name, seconds in events:
        group = per_group[kernel_group(name)]
        group[0] += seconds
        group[1] += 1
    busy = sum(s for s, _ in per_group.values())
    result["kernel_s_per_step"] = busy / cfg.n_steps
    result["engine_s_per_step"] = result["engine_s"] / cfg.n_steps
    result["kernel_launches_per_step"] = len(events) / cfg.n_steps
    result["kernels"] = [
        {"kernel": name, "ms_per_step": 1e3 * s / cfg.n_steps, "share": s / busy, "launches_per_step": n / cfg.n_steps}
        for name, (s, n) in sorted(per_group.items(), key=lambda kv: -kv[1][0])
    ]
    repeated = {row["kernel"] for row in result["kernels"][: args.top] if row["launches_per_step"] > 1.5}
    result["ms_by_launch_in_step"] = by_launch(events, repeated - {XLA})
    print(json.dumps({k: v for k, v in result.items() if k != "kernels"}), flush=True)
    for row in result["kernels"][: args.top]:
        ms, share, launches = row["ms_per_step"], 100 * row["share"], row["launches_per_step"]
        print(f"{ms:8.3f} ms {share:5.1f} % {launches:7.2f}/step  {row['kernel']}")
    if args.out:
        args.out.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
