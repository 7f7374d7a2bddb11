"""Speed and power against heading on a wall: climbing, traversing and descending load the cups
and servos differently. The baseline (open loop, and with foothold feedback) at every heading,
on the MuJoCo C engine; a JSON of the figures and a plot.

    python benchmarks/headings.py --inclination 90 --out benchmarks/results/headings
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import wallbot_mjx  # noqa: F401  (CPU-safe XLA flags before JAX starts)
from wallbot_mjx import engines
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.robot.design import Design

SHOWN = {
    "speed_m_s": ("speed along the heading", 1e3, "mm/s"),
    "mean_power_w": ("mean power", 1.0, "W"),
    "servo_power_w": ("servo power", 1.0, "W"),
    "min_shear_margin": ("smallest shear margin", 1.0, "mu F / T"),
    "lateral_drift_m_s": ("drift to the right of the heading", 1e3, "mm/s"),
    "rms_torque_ratio": ("servo RMS torque / rating", 1.0, ""),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--inclination", type=float, default=90.0)
    parser.add_argument("--step", type=float, default=22.5, help="heading step, deg")
    parser.add_argument("--engine", default="mujoco_c")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/headings"))
    args = parser.parse_args()
    headings = np.arange(0.0, 360.0 + 1e-9, args.step)
    gaits = {"open loop": Design.baseline(), "foothold feedback": Design.baseline().replace(foothold_feedback=1.0)}
    designs = [base.replace(heading_deg=float(h)) for base in gaits.values() for h in headings]
    out, _ = engines.choose(args.engine)(designs, [args.inclination], RunConfig(duration_s=12.0))
    figures = {
        label: {k: out[k][i * len(headings) : (i + 1) * len(headings), 0].tolist() for k in SHOWN}
        for i, label in enumerate(gaits)
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "headings.json").write_text(
        json.dumps(
            {
                "inclination_deg": args.inclination,
                "engine": args.engine,
                "headings_deg": headings.tolist(),
                "gaits": figures,
            },
            indent=1,
        )
        + "\n"
    )
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), sharex=True)
    for ax, (key, (title, scale, unit)) in zip(axes.flat, SHOWN.items()):
        for label, rows in figures.items():
            ax.plot(headings, np.asarray(rows[key]) * scale, marker="o", ms=3, label=label)
        ax.set_title(title)
        ax.set_ylabel(unit)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("heading, deg (0 up-slope, 90 right, 180 down-slope)")
        ax.set_xticks(np.arange(0, 361, 90))
    axes[0, 0].legend()
    fig.suptitle(f"Baseline at {args.inclination:g} deg, 12 s on {args.engine}")
    fig.tight_layout()
    fig.savefig(args.out / "headings.png", dpi=90)
    for label, rows in figures.items():
        print(label)
        for i, h in enumerate(headings):
            print(f"  {h:6.1f} deg: " + "  ".join(f"{k} {rows[k][i] * SHOWN[k][1]:.3g}" for k in SHOWN))
    print(f"wrote {args.out}/headings.json, headings.png")


if __name__ == "__main__":
    main()
