"""What closed-loop footholds recover: a results folder's front, each design with
`foothold_feedback` 0 (the paper's open-loop IK) and 1 (the moving leg's foothold corrected by
the body's measured place, gait.command), at the sweep's climb angles on the default engine.

    python benchmarks/foothold_feedback.py results/quick --out benchmarks/results/foothold_feedback.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import wallbot_mjx  # noqa: F401  (CPU-safe XLA flags before JAX starts)
from wallbot_mjx import engines
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.study import tables


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="a results folder of `wallbot sweep`")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    stamp = json.loads((args.folder / "config.json").read_text())  # SweepConfig.to_dict() of the sweep
    front = [tables.design_from_row(r) for r in tables.read_csv(args.folder / "pareto.csv")]
    designs = [d.replace(foothold_feedback=g) for d in front for g in (0.0, 1.0)]
    out, _ = engines.choose("auto")(designs, stamp["inclinations_deg"], RunConfig(duration_s=stamp["duration_s"]))
    rows = []
    for i, design in enumerate(front):
        row = {"design": design.to_dict(), "inclinations_deg": stamp["inclinations_deg"]}
        for j, label in enumerate(("open_loop", "feedback")):
            row[label] = {
                k: np.asarray(out[k][2 * i + j]).tolist()
                for k in ("climb_speed_m_s", "mean_power_w", "peak_torque_ratio", "min_adhesion_margin", "fell")
            }
        commanded = design.stride_m / float(np.asarray(out["cycle_period_s"][2 * i, 0]))
        row["commanded_speed_m_s"] = commanded
        rows.append(row)
        print(
            f"front design {i}: commanded {1e3 * commanded:.2f} mm/s; speed open loop "
            f"{np.round(1e3 * np.asarray(row['open_loop']['climb_speed_m_s']), 2)} -> feedback "
            f"{np.round(1e3 * np.asarray(row['feedback']['climb_speed_m_s']), 2)} mm/s; power "
            f"{np.round(row['open_loop']['mean_power_w'], 1)} -> {np.round(row['feedback']['mean_power_w'], 1)} W"
        )
    if args.out:
        args.out.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
