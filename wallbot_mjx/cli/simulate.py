"""`wallbot simulate`: one design at one or more inclinations; a table, metrics.json and plots."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from wallbot_mjx import cli
from wallbot_mjx.robot.design import Design, parse_overrides

TRACE_EVERY = 10  # one plot point per 20 ms
CROSSING = ("crossed", "obstacle_reached_s", "crossing_time_s", "crossing_delay_s")  # shown with an obstacle
MOTION = ("speed_m_s", "lateral_drift_m_s", "heading_error_deg", "yaw_rate_deg_s")  # shown off the straight climb
TABLE = (
    "climb_speed_m_s",
    "mean_power_w",
    "servo_power_w",
    "energy_per_m_j",
    "slip_m",
    "fell",
    "peeled",
    "peak_torque_ratio",
    "min_adhesion_margin",
    "endurance_s",
)
# The margins against the data file's safety factors ([safety_factors]), as the sweep's constraints hold them.
MARGINS = {"min_adhesion_margin": "combined", "min_shear_margin": "shear", "min_pull_off_margin": "pull_off"}


def add_arguments(parser):
    """Adds the simulate command's arguments (the design, --set, angles, heading, turn, duration, engine, --out)."""
    parser.add_argument("--design", type=Path, help="design TOML ([design] table); default: the baseline")
    cli.add_set_argument(parser)
    parser.add_argument(
        "--inclination",
        nargs="+",
        type=cli.inclination,
        default=[90.0],
        help="climb angles in degrees: 0 floor, 90 vertical wall, 180 ceiling",
    )
    parser.add_argument(
        "--heading",
        type=float,
        metavar="DEG",
        help="direction of travel in the wall plane: 0 up-slope, 90 right, 180 down-slope",
    )
    parser.add_argument(
        "--turn",
        type=float,
        metavar="DEG_PER_S",
        help="turn in place about the wall normal at this yaw rate (counter-clockwise > 0)",
    )
    parser.add_argument(
        "--duration",
        type=cli.positive,
        default=12.0,
        help="simulated seconds: the first gait cycle is warm-up, then whole cycles are measured",
    )
    parser.add_argument("--hold", action="store_true", help="all cups attached, no gait: report the drift")
    cli.add_engine_argument(parser)
    parser.add_argument(
        "--out",
        type=cli.folder,
        default=Path("results/simulate"),
        help="folder for metrics.json, trace.npz and the plots",
    )
    cli.add_calibration_argument(parser)


def main(args) -> int:
    """Simulates one design at each inclination, writes metrics.json and plots; returns the exit status."""
    cli.apply_calibration(args.calibration)
    design = Design.from_toml(args.design) if args.design else Design.baseline()
    overrides = parse_overrides(args.set)
    design = Design.from_dict(overrides, base=design)
    if args.heading is not None:
        design = design.replace(heading_deg=args.heading)
    if args.turn is not None:
        if float(overrides.get("stride_m", 0)) != 0.0:
            raise ValueError("--turn turns in place (stride_m = 0): drop --set stride_m, or --set turn_deg_s for both")
        design = design.replace(turn_deg_s=args.turn, stride_m=0.0)
    angles = list(dict.fromkeys(args.inclination))

    from wallbot_mjx import engines
    from wallbot_mjx.engines import fold
    from wallbot_mjx.engines.fold import RunConfig

    cfg = RunConfig(duration_s=args.duration, hold=args.hold, trace_every=TRACE_EVERY)
    fold.check_duration(design, cfg)
    engine = cli.engine_name(args.engine)
    if engine != "mujoco_c":
        engines.refuse_obstacles([design], engine)
    cli.warn_weak_hold(design, engine)
    start = cli.starting(engine, f"1 design x {len(angles)} inclination{'s' * (len(angles) > 1)} x {args.duration:g} s")
    batch, trace = engines.get(engine)([design], angles, cfg)
    print(f"done in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    out = {k: v[0] for k, v in batch.items()}
    rows = fold.records(out, angles, design, engine)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "metrics.json").write_text(json.dumps(rows, indent=2) + "\n")
    print_table(rows, design)
    from wallbot_mjx.study.plots import write_traces

    write_traces({k: v[0] for k, v in trace._asdict().items()}, rows, design, args.out, args.hold)
    print(f"wrote {args.out / 'metrics.json'} and plots in {args.out}")
    return 0


def print_table(rows: list[dict], design: Design) -> None:
    """Prints the run's table, then a line per angle for a fall and for each margin below its safety factor."""
    from wallbot_mjx.robot import components
    from wallbot_mjx.study.tables import display, text_table

    shown = TABLE[:1] + MOTION + TABLE[1:] if design.heading_deg or design.turn_deg_s else TABLE
    shown += CROSSING if design.obstacle != "none" else ()
    factors = components.catalogue()["safety_factors"]
    notes = []
    cells = []
    for row in rows:
        low = {k for k, name in MARGINS.items() if row[k] is not None and row[k] < factors[name]}
        cells.append([row["inclination_deg"]] + [_cell(row, k) + (" !" if k in low else "") for k in shown])
        angle = f"{row['inclination_deg']:g}°"
        if row["fell"]:
            notes.append(f"{angle}: fell at {display(row['fell_at_s'])} s: no rates or margins (–)")
        notes += [
            f"{angle}: {k} {row[k]:.3g} is below its safety factor {factors[name]:g}" + (" (!)" if k in shown else "")
            for k, name in MARGINS.items()
            if k in low
        ]
    if design.obstacle != "none" and design.foothold_feedback == 0:
        notes.append(
            "open loop (foothold_feedback = 0) the body lags its plan and its cups miss the footholds "
            "planned over the obstacle: --set foothold_feedback=1 crosses it (docs/commands.md)"
        )
    print(text_table(["incl_deg", *shown], cells))
    for note in notes:
        print(note)


def _cell(row: dict, key: str) -> str:
    from wallbot_mjx.study.tables import display

    if key == "crossed" and row[key] is None:
        return "not reached"
    return display(row[key])
