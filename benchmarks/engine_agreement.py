"""The engine-agreement panel: the same designs on every engine, nobody's choice of designs.

A Sobol draw (fixed seed) of `--designs` designs over sweeps/full.toml's whole design space,
each at 0, 45 and 90 deg for 12 s, on each engine named (`--engines mujoco_c mjx [warp]`);
with `--perturb 1e-6`, each engine also against itself with every design's a1_m moved that much.
Printed and written as JSON (every metric of every run, so each figure can be recomputed):
how many runs change their verdict (fell, peeled, feasible under the file's constraints)
between engines, and over the runs that stay on the wall on both, the largest and the 95th
percentile relative difference of climb speed and mean power (speeds are compared against
max(|speed|, 1 mm/s): a design that barely moves is not judged by its relative noise).

    python benchmarks/engine_agreement.py --engines mujoco_c mjx --out benchmarks/results/agreement_cpu.json
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import time
from pathlib import Path

import numpy as np

import wallbot_mjx  # noqa: F401  (CPU-safe XLA flags before JAX starts)
from wallbot_mjx import engines
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.study import config as sweep_config
from wallbot_mjx.study import sampling, sweep, tables

ROOT = Path(__file__).parents[1]
ANGLES = (0.0, 45.0, 90.0)


def panel(n: int, seed: int):
    """(the valid designs of a Sobol draw of n over the full space, the config judging them)."""
    full = sweep_config.load(ROOT / "sweeps" / "full.toml")
    config = dataclasses.replace(full, samples=n + 1, seed=seed, inclinations_deg=ANGLES, duration_s=12.0)
    candidates = [sweep.candidate(p) for p in sampling.points(config)[1:]]  # the draws, not the baseline
    return [c.design for c in candidates if c.design is not None], config


def verdicts(out: dict, config) -> dict:
    rows = [{m: out[m][i, j] for m in out} for i, j in itertools.product(*map(range, out["fell"].shape))]
    return {
        "fell": out["fell"].ravel(),
        "peeled": out["peeled"].ravel(),
        "feasible": np.array([not config.constraints.violations(r) for r in rows]),
    }


def compare(a: dict, b: dict, config) -> dict:
    va, vb = verdicts(a, config), verdicts(b, config)
    stayed = ~(va["fell"] | va["peeled"] | vb["fell"] | vb["peeled"])
    diffs = {}
    for key, floor in (("climb_speed_m_s", 1e-3), ("mean_power_w", 0.0)):
        x, y = a[key].ravel()[stayed], b[key].ravel()[stayed]
        measured = np.isfinite(x) & np.isfinite(y)  # a run too short for its gait cycle measures none
        x, y = x[measured], y[measured]
        rel = np.abs(y - x) / np.maximum(np.abs(x), floor)
        diffs[key] = {"max": float(rel.max()), "p95": float(np.percentile(rel, 95)), "median": float(np.median(rel))}
    return {
        "runs": int(stayed.size),
        "on_the_wall_both": int(stayed.sum()),
        **{f"{k}_flips": int(np.sum(va[k] != vb[k])) for k in va},
        "relative_difference": diffs,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--engines", nargs="+", default=["mujoco_c", "mjx"], choices=tuple(engines.ENGINES))
    parser.add_argument("--designs", type=int, default=32)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument(
        "--perturb",
        type=float,
        default=0.0,
        help="also run each engine with every design's a1_m times (1 + PERTURB): each engine against "
        "itself, how far a change that small moves its metrics (the panel's floor)",
    )
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    designs, config = panel(args.designs, args.seed)
    cfg = RunConfig(duration_s=config.duration_s)
    runs, seconds, floors = {}, {}, {}
    for name in args.engines:
        start = time.perf_counter()
        runs[name] = {k: np.asarray(v) for k, v in engines.get(name)(designs, ANGLES, cfg)[0].items()}
        seconds[name] = time.perf_counter() - start
        print(f"{name}: {len(designs)} designs x {len(ANGLES)} angles in {seconds[name]:.1f} s", flush=True)
        if args.perturb:
            moved = [d.replace(a1_m=d.a1_m * (1.0 + args.perturb)) for d in designs]
            out = {k: np.asarray(v) for k, v in engines.get(name)(moved, ANGLES, cfg)[0].items()}
            floors[f"{name} vs {name} with a1_m x (1 + {args.perturb:g})"] = compare(runs[name], out, config)
    result = {
        "designs": [d.to_dict() for d in designs],
        "angles": ANGLES,
        "seed": args.seed,
        "seconds": seconds,
        "metrics": {name: {k: v.tolist() for k, v in out.items()} for name, out in runs.items()},
        "comparisons": {
            f"{a} vs {b}": compare(runs[a], runs[b], config) for a, b in itertools.combinations(args.engines, 2)
        }
        | floors,
    }
    for pair, row in result["comparisons"].items():
        print(pair, json.dumps(row))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=1, default=tables.csv_cell) + "\n")


if __name__ == "__main__":
    main()
