"""Does a compliant cup lip change how cups seat? Measured before modelling it.

A real cup's lip compresses along its axis when pressed and pulled. The model's cups are
rigid cylinders on a MuJoCo soft contact whose normal stiffness follows the pair's solref
(time constant 0.02 s by default). This runs a front and the baseline on the MuJoCo C engine
with the cup and seal pairs' normal time constant at its default and 2.5x and 5x longer (a
softer, lip-like seat: at 5x the 45 N suction presses a cup ~25x deeper into the wall) and
prints what moves: verdicts, climb speed, power, the adhesion margins.

    python benchmarks/lip_compliance.py results/quick --out benchmarks/results/lip_compliance.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import wallbot_mjx  # noqa: F401  (CPU-safe XLA flags before JAX starts)
from wallbot_mjx.engines import mujoco_c
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.robot import spec
from wallbot_mjx.robot.design import Design
from wallbot_mjx.study import tables

TIME_CONSTANTS_S = (0.02, 0.05, 0.1)
KEYS = ("climb_speed_m_s", "mean_power_w", "fell", "peeled", "min_shear_margin", "min_pull_off_margin")


def softened(timeconst: float):
    """spec.mujoco_c_spec with the cup and seal pairs' normal solref at `timeconst`."""
    plain = spec.mujoco_c_spec

    def build(design, inclination_deg):
        s = plain(design, inclination_deg)
        for pair in s.pairs:
            if pair.geomname2 != "torso_plate":
                pair.solref = [timeconst, 1.0]
        return s

    return build


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="a results folder: its front, and the baseline")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    designs = [Design.baseline()] + [tables.design_from_row(r) for r in tables.read_csv(args.folder / "pareto.csv")]
    angles = json.loads((args.folder / "config.json").read_text())["inclinations_deg"]
    results = {}
    for tc in TIME_CONSTANTS_S:
        spec.mujoco_c_spec = softened(tc)  # the engine builds its scenes through this name
        out, _ = mujoco_c.simulate_batch(designs, angles, RunConfig())
        results[tc] = {k: np.asarray(out[k]).tolist() for k in KEYS}
        print(
            f"normal time constant {tc:g} s: "
            + "; ".join(f"{k} {np.round(np.asarray(out[k], float), 4).tolist()}" for k in KEYS),
            flush=True,
        )
    if args.out:
        args.out.write_text(
            json.dumps(
                {
                    "designs": [d.to_dict() for d in designs],
                    "angles": angles,
                    "runs": {str(k): v for k, v in results.items()},
                },
                indent=1,
            )
            + "\n"
        )


if __name__ == "__main__":
    main()
