"""`wallbot export [--design D.toml | --pareto CSV --row K] --out models/<name>`: MJCF, gait.csv, metrics."""

from __future__ import annotations

from pathlib import Path

from wallbot_mjx import cli
from wallbot_mjx.robot.design import Design, parse_overrides


def add_arguments(parser) -> None:
    """Adds the export command's arguments (the design, --set, angle, duration, engine, --out) to its parser."""
    parser.add_argument("--design", metavar="TOML", help="a design TOML (default: the baseline)")
    parser.add_argument("--pareto", metavar="CSV", help="a pareto.csv of a sweep or search")
    parser.add_argument("--row", type=int, help="row of --pareto, 0 = fastest")
    cli.add_set_argument(parser)
    parser.add_argument(
        "--inclination", type=cli.inclination, default=90.0, help="climb angle, deg (90 = vertical wall)"
    )
    parser.add_argument(
        "--duration", type=cli.positive, default=12.0, help="simulated seconds of gait.csv and the prediction"
    )
    cli.add_engine_argument(parser, "the prediction in metrics.json; ")
    cli.add_calibration_argument(parser)
    parser.add_argument("--out", type=cli.folder, help="output folder (default models/<name>/)")


def main(args) -> int:
    """Writes a design's export folder (MJCF, gait.csv, metrics.json's prediction); returns the exit status."""
    from wallbot_mjx.engines import fold
    from wallbot_mjx.export import layout, mjcf

    if args.pareto:  # the front's numbers: those its folder was run on
        cli.apply_folder_calibration(Path(args.pareto).parent, args.calibration)
    else:
        cli.apply_calibration(args.calibration)
    design, name = mjcf.choose(args.design, args.pareto, args.row)
    if args.set:
        if not args.out:
            raise ValueError("--set changes the design: give --out for it")
        design = Design.from_dict(parse_overrides(args.set), base=design)
    fold.check_duration(design, fold.RunConfig(duration_s=args.duration))  # before the progress line: one line
    engine = cli.engine_name(args.engine)
    cli.warn_weak_hold(design, engine)
    cli.starting(engine, f"the prediction, {args.duration:g} s at {args.inclination:g} deg")
    out = layout.write(args.out or Path("models") / name, mjcf.files(design, args.inclination, args.duration, engine))
    print(f"wrote {out}/: {', '.join(layout.FILES)} (prediction: {engine})")
    return 0
