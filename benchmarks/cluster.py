"""Ray's overhead on a sweep, against the same sweep run locally, and what a real cluster would take.

One machine's cores are split into 1, 2 and 4 simulated Ray nodes (ray.cluster_utils; a head that
runs nothing), and a small MuJoCo C sweep (sweeps/quick.toml's design space) runs at several chunk
sizes on each, against run_local on every core in this process. Each cluster run is timed cold
(its workers import the package and compile the fold for the chunk's shape), then warm runs on
the cluster and locally alternate (so that both see the same load; the fastest of each counts);
the overhead is the warm cluster time over the local one, less 1. Ray's own cost per task comes
from chunks of one design and a simulator that costs nothing, hence the chunk size at which it
stays under 5 %; the local runs give the throughput per core, hence a paper estimate for a
cluster of 10 nodes x 16 cores on sweeps/full.toml and on a 100 000-simulation search.

    python benchmarks/cluster.py                                  # this 2-core CPU: 1 and 2 nodes
    JAX_PLATFORMS=cpu python benchmarks/cluster.py --designs 192 --chunks 8 32 96 --duration 4
                                                                  # a 16-core host: 1, 2, 4 nodes

    python benchmarks/cluster.py --estimate-only 39125 0.01 20   # the estimate from other figures

Prints a table and writes benchmarks/results/cluster_<cores>cores.json (needs the cluster extra).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import wallbot_mjx  # noqa: F401  (the XLA CPU flag, before JAX starts)
from wallbot_mjx import engines
from wallbot_mjx.robot import spec
from wallbot_mjx.study import cluster, config, sweep

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE.parent / "tests"))  # the tests' fake_evaluate: a simulator that costs nothing
OVERHEAD_LIMIT = 0.05
NOOP_TASKS = 48  # chunks of one design for Ray's cost a task
# The paper cluster, and what it runs: sweeps/full.toml (4 096 designs x 7 angles x 16 s) and a
# search of 100 000 simulations of 12 s at one angle (the 600 M steps; three angles: 3x).
CLUSTER_NODES, CLUSTER_CORES = 10, 16
SEARCH_SIMULATIONS, SEARCH_SIMULATION_S = 100_000, 12.0
# generations of the search: the default batch (--members 4 --pairs 4) and benchmarks/search_gpu.toml's
# (--members 80 --pairs 62), with the driver's own seconds a generation of 10 000 designs (es's
# ask/tell, tables and files: 12 s on one core of the 2-core CPU, README "The search's own time"),
# taken as proportional to the generation
SEARCH_BATCHES = (36, 10_000)
HOST_S_PER_DESIGN = 12.0 / 10_000


def sweep_config(designs: int, chunk: int, duration_s: float) -> config.SweepConfig:
    quick = config.load(HERE.parent / "sweeps" / "quick.toml")
    return dataclasses.replace(quick, name=f"bench{chunk}", samples=designs, chunk_size=chunk, duration_s=duration_s)


def timed(cfg: config.SweepConfig, runner, evaluate) -> float:
    """Seconds of the sweep's chunk loop (its manifest's simulate_s: submitting, running, writing)."""
    with tempfile.TemporaryDirectory() as out:
        sweep.run_sweep(cfg, out, evaluate, runner)
        return json.loads((Path(out) / "manifest.json").read_text())["timings"]["simulate_s"]


def against_local(cfg, runner, evaluate, repeats: int) -> dict:
    """The sweep on the cluster, cold, then `repeats` pairs of warm runs, locally and on the cluster
    one after the other (so that both see the same load): the fastest of each."""
    cold = timed(cfg, runner, evaluate)
    pairs = [(timed(cfg, sweep.run_local, evaluate), timed(cfg, runner, evaluate)) for _ in range(repeats)]
    local, warm = min(p[0] for p in pairs), min(p[1] for p in pairs)
    return {"cold_s": cold, "warm_s": warm, "local_s": local, "overhead": warm / local - 1}


def on_nodes(n_nodes: int, cores: int, args, evaluate) -> dict:
    """On a fresh cluster of n_nodes nodes of cores // n_nodes CPUs: Ray's seconds a task (chunks of
    one design and a simulator that costs nothing, the tests' fake_evaluate) and against_local of
    every chunk size of the real sweep."""
    import ray
    from ray.cluster_utils import Cluster
    from test_sweep import fake_evaluate

    ray.cloudpickle.register_pickle_by_value(sys.modules["test_sweep"])  # the workers cannot import tests/
    head = Cluster(initialize_head=True, head_node_args={"num_cpus": 0, "include_dashboard": False})
    try:
        for _ in range(n_nodes):
            head.add_node(num_cpus=cores // n_nodes)
        head.wait_for_nodes()
        runner = cluster.Cluster(head.address)
        noop = dataclasses.replace(sweep_config(NOOP_TASKS, 1, args.duration), name="noop")
        free = against_local(noop, runner, fake_evaluate, args.repeats)
        return {"ray_s_per_task": max(0.0, (free["warm_s"] - free["local_s"]) / NOOP_TASKS),
                "chunks": {chunk: against_local(sweep_config(args.designs, chunk, args.duration), runner, evaluate,
                                                args.repeats) for chunk in args.chunks}}
    finally:
        ray.shutdown()
        head.shutdown()


def chunk_wall(designs: int, chunk: int, runs_per_design: int, steps: float, nodes: int, cores: int,
               per_core: float, task_s: float) -> float:
    """Seconds for `designs` in chunks of `chunk` on nodes x cores: rounds of one chunk per node, each
    chunk's runs on its node's cores (a run is one thread's), plus Ray's cost per task."""
    rounds = math.ceil(math.ceil(designs / chunk) / nodes)
    run_rounds = math.ceil(min(chunk, designs) * runs_per_design / cores)
    return rounds * (run_rounds * steps / per_core + task_s)


def paper_estimate(per_core: float, task_s: float, startup_s: float, nodes: int = CLUSTER_NODES,
                   cores: int = CLUSTER_CORES) -> dict:
    """Minutes of sweeps/full.toml and of a 100 000-simulation search on nodes x cores at `per_core`
    physics steps/s a core, task_s of Ray a task and startup_s once (the workers' imports and
    compile), at the best chunk size of powers of two; and on one node of those cores, locally."""
    full = config.load(HERE.parent / "sweeps" / "full.toml")
    steps = full.duration_s / spec.TIMESTEP_S
    angles = len(full.inclinations_deg)
    sizes = [2**k for k in range(11)]
    walls = {c: chunk_wall(full.samples, c, angles, steps, nodes, cores, per_core, task_s) for c in sizes}
    best = min(walls, key=walls.get)
    total_steps = full.samples * angles * steps
    out = {"full_toml": {
        "physics_steps": total_steps,
        "one_core_h": total_steps / per_core / 3600,
        "one_node_min": total_steps / per_core / cores / 60,
        "cluster_min_at_its_chunk_size_512": (walls[512] + startup_s) / 60,
        "best_chunk_size": best, "cluster_min": (walls[best] + startup_s) / 60}}
    search_steps = SEARCH_SIMULATION_S / spec.TIMESTEP_S
    out["search_100k"] = {"physics_steps": SEARCH_SIMULATIONS * search_steps}
    for batch in SEARCH_BATCHES:
        generations = math.ceil(SEARCH_SIMULATIONS / batch)
        host = batch * HOST_S_PER_DESIGN
        by_chunk = {c: chunk_wall(batch, c, 1, search_steps, nodes, cores, per_core, task_s) for c in sizes if c <= batch}
        chunk = min(by_chunk, key=by_chunk.get)
        local = chunk_wall(batch, batch, 1, search_steps, 1, cores, per_core, 0.0)
        out["search_100k"][f"generations_of_{batch}"] = {
            "generations": generations, "best_chunk_size": chunk, "host_s_per_generation": host,
            "cluster_min": (generations * (by_chunk[chunk] + host) + startup_s) / 60,
            "one_node_min": generations * (local + host) / 60}
    return out


def _cpu_name() -> str:
    """The CPU's model name (/proc/cpuinfo), or the machine's architecture."""
    try:
        return next(line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name"))
    except (OSError, StopIteration):
        return os.uname().machine


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=24)
    parser.add_argument("--chunks", type=int, nargs="+", default=[2, 6, 24], help="chunk sizes (designs)")
    parser.add_argument("--duration", type=float, default=2.0, help="seconds of each climb")
    parser.add_argument("--nodes", type=int, nargs="+", default=[1, 2, 4],
                        help="simulated nodes (those that do not divide the cores are left out)")
    parser.add_argument("--repeats", type=int, default=2, help="warm pairs (local, cluster); the fastest of each")
    parser.add_argument("--estimate-only", nargs=3, type=float, metavar=("STEPS_PER_S_PER_CORE", "TASK_S", "STARTUP_S"),
                        help="print the paper estimate from these figures (e.g. another machine's) and stop")
    parser.add_argument("--out", type=Path, help="JSON (default benchmarks/results/cluster_<cores>cores.json)")
    args = parser.parse_args()
    if args.estimate_only:
        print(json.dumps(paper_estimate(*args.estimate_only), indent=2))
        return
    cores = len(os.sched_getaffinity(0))
    evaluate = engines.choose("mujoco_c")
    compiled = {c: timed(sweep_config(args.designs, c, args.duration), sweep.run_local, evaluate) for c in args.chunks}
    nodes = {n: on_nodes(n, cores, args, evaluate) for n in args.nodes if cores % n == 0}

    quick = sweep_config(args.designs, args.chunks[0], args.duration)
    steps = args.designs * len(quick.inclinations_deg) * args.duration / spec.TIMESTEP_S
    best_local = min(run["local_s"] for on in nodes.values() for run in on["chunks"].values())
    per_core = steps / best_local / cores
    task_s = max(on["ray_s_per_task"] for on in nodes.values())
    startup_s = statistics.median(r["cold_s"] - r["warm_s"] for on in nodes.values() for r in on["chunks"].values())
    # a quick.toml design (3 angles x 12 s) on every core of a node, and the chunk at which a task's
    # cost is 5 % of its chunk's
    design_s = len(quick.inclinations_deg) * 12.0 / spec.TIMESTEP_S / per_core / cores
    figures = {
        "machine": {"cores": cores, "cpu": _cpu_name(), "date": time.strftime("%Y-%m-%d"),
                    "load_average_1min_at_end": os.getloadavg()[0]},
        "sweep": {"designs": args.designs, "angles": len(quick.inclinations_deg), "duration_s": args.duration,
                  "physics_steps": steps, "repeats": args.repeats},
        "first_local_run_s": compiled, "nodes": nodes,
        "physics_steps_per_s_per_core": per_core,
        "ray_s_per_task": task_s,
        "startup_s": startup_s,
        "quick_toml_chunk_for_5_percent": math.ceil(task_s / (OVERHEAD_LIMIT * design_s)),
        "smallest_measured_chunk_under_5_percent": {
            n: min([c for c, run in on["chunks"].items() if run["overhead"] < OVERHEAD_LIMIT], default=None)
            for n, on in nodes.items()},
        f"estimate_{CLUSTER_NODES}x{CLUSTER_CORES}": paper_estimate(per_core, task_s, startup_s),
    }
    out = args.out or HERE / "results" / f"cluster_{cores}cores.json"
    out.write_text(json.dumps(figures, indent=2) + "\n")
    print(f"{cores} cores, {args.designs} designs x {len(quick.inclinations_deg)} angles x {args.duration:g} s; "
          "seconds of the chunk loop: the cluster cold / warm / local warm, and the warm overhead")
    print("chunk  " + "  ".join(f"{n} node{'s' * (n > 1)}".ljust(30) for n in nodes))
    for c in args.chunks:
        cells = [f"{r['cold_s']:6.2f} / {r['warm_s']:6.2f} / {r['local_s']:6.2f} {100 * r['overhead']:+5.1f}%"
                 for r in (on["chunks"][c] for on in nodes.values())]
        print(f"{c:5d}  " + "  ".join(cells))
    print(f"per core {per_core:,.0f} physics steps/s; Ray {1e3 * task_s:.1f} ms a task, {startup_s:.0f} s to start "
          f"the workers; a quick.toml sweep's "
          f"chunks of >= {figures['quick_toml_chunk_for_5_percent']} designs keep it under 5 %")
    print(json.dumps(figures[f"estimate_{CLUSTER_NODES}x{CLUSTER_CORES}"], indent=2))
    print(f"figures in {out}")


if __name__ == "__main__":
    main()
