"""`wallbot simulate`: one design at one or more inclinations; a table, metrics.json and plots."""

from __future__ import annotations

import json
from pathlib import Path

from wallbot_mjx import engines
from wallbot_mjx.cli import add_calibration_argument, apply_calibration
from wallbot_mjx.engines import fold
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.engines.mjx import simulate
from wallbot_mjx.robot.design import Design, parse_overrides
from wallbot_mjx.robot.spec import check_inclinations
from wallbot_mjx.study.plots import write_traces
from wallbot_mjx.study.tables import text_table

TRACE_EVERY = 10  # one plot point per 20 ms
CROSSING = ("crossed", "crossing_time_s", "crossing_delay_s")  # shown with an obstacle
MOTION = ("speed_m_s", "lateral_drift_m_s", "heading_error_deg", "yaw_rate_deg_s")  # shown off the straight climb
TABLE = ("climb_speed_m_s", "mean_power_w", "servo_power_w", "energy_per_m_j", "slip_m", "fell", "peeled",
         "peak_torque_ratio", "min_adhesion_margin", "endurance_s")


def add_arguments(parser):
    parser.add_argument("--design", type=Path, help="design TOML ([design] table); default: the baseline")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="override design fields")
    parser.add_argument("--inclination", nargs="+", type=float, default=[90.0],
                        help="climb angles in degrees: 0 floor, 90 vertical wall, 180 ceiling")
    parser.add_argument("--heading", type=float, metavar="DEG",
                        help="direction of travel in the wall plane: 0 up-slope, 90 right, 180 down-slope")
    parser.add_argument("--turn", type=float, metavar="DEG_PER_S",
                        help="turn in place about the wall normal at this yaw rate (counter-clockwise > 0)")
    parser.add_argument("--duration", type=float, default=12.0, help="simulated seconds")
    parser.add_argument("--hold", action="store_true", help="all cups attached, no gait: report the drift")
    parser.add_argument("--out", type=Path, default=Path("results/simulate"))
    add_calibration_argument(parser)


def main(args) -> int:
    apply_calibration(args.calibration)
    design = Design.from_toml(args.design) if args.design else Design.baseline()
    design = Design.from_dict(parse_overrides(args.set), base=design)
    if args.heading is not None:
        design = design.replace(heading_deg=args.heading)
    if args.turn is not None:
        design = design.replace(turn_deg_s=args.turn, stride_m=0.0)
    angles = check_inclinations(args.inclination)
    if not args.duration > 0:
        raise ValueError(f"duration: must be > 0, got {args.duration}")
    cfg = RunConfig(duration_s=args.duration, hold=args.hold, trace_every=TRACE_EVERY)
    if design.obstacle == "none":
        out, trace = simulate(design, angles, cfg)
    else:  # MJX runs a flat wall only: MuJoCo C runs the obstacle's scene, without trace rows (no plots)
        batch, trace = engines.get("mujoco_c")([design], angles, cfg)
        out = {k: v[0] for k, v in batch.items()}
    rows = fold.records(out, angles, design)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "metrics.json").write_text(json.dumps(rows, indent=2) + "\n")
    shown = TABLE[:1] + MOTION + TABLE[1:] if design.heading_deg or design.turn_deg_s else TABLE
    shown += CROSSING if design.obstacle != "none" else ()
    print(text_table(["incl_deg", *shown], [[row["inclination_deg"]] + [row[k] for k in shown] for row in rows]))
    if trace is None:
        print(f"wrote {args.out / 'metrics.json'}")
        return 0
    write_traces(trace, angles, args.out)
    print(f"wrote {args.out / 'metrics.json'} and plots in {args.out}")
    return 0
