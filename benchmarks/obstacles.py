"""Crossing obstacles on a wall: the baseline over a step, a ridge and a crack, and a shorter-legged
design (link a3 at 12 mm) on a flat wall and at a 20 mm step, on the MuJoCo C engine; the README's
Markdown table.

    python benchmarks/obstacles.py --inclination 90
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import wallbot_mjx  # noqa: F401  (CPU-safe XLA flags before JAX starts)
from wallbot_mjx.engines import mujoco_c
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.robot.design import Design

# Foothold feedback on: open loop the body falls behind its plan and its cups miss the footholds.
BASE = Design.baseline().replace(foothold_feedback=1.0)
SHORT = {"a3_m": 0.012, "lift_height_m": 0.012}  # lifts a cup at most 18 mm above its stance
DESIGNS = {
    "baseline, flat wall": BASE,
    "baseline, 20 mm step": BASE.replace(obstacle="step", obstacle_height_m=0.02),
    "baseline, 30 mm step": BASE.replace(obstacle="step", obstacle_height_m=0.03),
    "baseline, ridge 20 mm high, 50 mm wide": BASE.replace(
        obstacle="ridge", obstacle_height_m=0.02, obstacle_width_m=0.05
    ),
    "baseline, crack 30 mm wide": BASE.replace(obstacle="crack", obstacle_width_m=0.03),
    "a3 = 12 mm, lift 12 mm, flat wall": BASE.replace(**SHORT),
    "a3 = 12 mm, lift 12 mm, 20 mm step": BASE.replace(obstacle="step", obstacle_height_m=0.02, **SHORT),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--inclination", type=float, default=90.0)
    parser.add_argument("--duration", type=float, default=56.0, help="s: the baseline's rear cups clear at ~47 s")
    args = parser.parse_args()
    start = time.perf_counter()
    out, _ = mujoco_c.simulate_batch(list(DESIGNS.values()), [args.inclination], RunConfig(duration_s=args.duration))
    print(
        f"{len(DESIGNS)} runs of {args.duration:g} s at {args.inclination:g} deg: {time.perf_counter() - start:.0f} s"
    )
    print("| design | crossed | crossing time | delay vs. flat | climb speed | fell | min. cups |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for i, name in enumerate(DESIGNS):
        row = {k: np.asarray(v)[i, 0] for k, v in out.items()}
        time_s, delay = row["crossing_time_s"], row["crossing_delay_s"]
        print(
            f"| {name} | {'yes' if row['crossed'] else 'no'} | {'–' if np.isnan(time_s) else f'{time_s:.1f} s'} "
            f"| {'–' if np.isnan(delay) else f'{delay:+.2f} s'} | {1e3 * row['climb_speed_m_s']:.2f} mm/s "
            f"| {'yes' if row['fell'] else 'no'} | {row['min_attached_cups']} |"
        )


if __name__ == "__main__":
    main()
