"""How much the front rests on the servo stiffness estimate: the quick sweep with every servo's
`full_torque_error_deg` (data/components.toml; the error at which a servo reaches full torque,
so stiffness = stall torque / that angle) as sourced, halved (twice as stiff) and doubled.

Prints, for each scale, the front (design, speed, power) and which designs of the nominal
front stay on it, drop off or join; writes every run's designs.csv under --work and a JSON
summary. Each scale runs in a process of its own: the data file is read once per process.

    python benchmarks/stiffness_sensitivity.py sweeps/quick.toml --out benchmarks/results/stiffness_sensitivity.json
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

SCALES = (1.0, 0.5, 2.0)
_CHILD = """
import sys
import wallbot_mjx
from wallbot_mjx import engines
from wallbot_mjx.robot import components
from wallbot_mjx.study import config, sweep
for servo in components.catalogue()["servos"].values():
    servo["full_torque_error_deg"] *= float(sys.argv[1])
sweep.run_sweep(config.load(sys.argv[2]), sys.argv[3], evaluate=engines.choose("auto"))
"""


def front(folder: Path) -> list[dict]:
    from wallbot_mjx.study import tables

    return [tables.typed(r) for r in tables.read_csv(folder / "pareto.csv")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config")
    parser.add_argument("--work", type=Path, help="keep each scale's results folder here")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    work = args.work or Path(tempfile.mkdtemp())
    fronts = {}
    for scale in SCALES:
        folder = work / f"scale_{scale:g}"
        subprocess.run([sys.executable, "-c", _CHILD, str(scale), args.config, str(folder)], check=True)
        fronts[scale] = front(folder)
    nominal = {d["design_id"] for d in fronts[1.0]}
    summary = {}
    for scale, rows in fronts.items():
        ids = {d["design_id"] for d in rows}
        summary[f"{scale:g}"] = {
            "front": [
                (d["design_id"], round(1e3 * d["climb_speed_m_s"], 3), round(d["mean_power_w"], 3)) for d in rows
            ],
            "stay": sorted(ids & nominal),
            "drop": sorted(nominal - ids),
            "join": sorted(ids - nominal),
        }
        print(
            f"full-torque error x{scale:g}: front {summary[f'{scale:g}']['front']}; "
            f"stay {summary[f'{scale:g}']['stay']}, drop {summary[f'{scale:g}']['drop']}, "
            f"join {summary[f'{scale:g}']['join']}"
        )
    if args.out:
        args.out.write_text(json.dumps(summary, indent=1) + "\n")


if __name__ == "__main__":
    main()
