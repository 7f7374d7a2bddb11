"""`wallbot calibrate MEASURED_DIR --design DESIGN.toml --fit full_torque_error_deg friction ...`: fit the
model's estimates to a prototype's measured climbs (docs/calibration.md)."""

from __future__ import annotations

from pathlib import Path

from wallbot_mjx.cli import add_engine_argument, folder
from wallbot_mjx.study import calibration_options as offered


def add_arguments(parser) -> None:
    """Adds the calibrate command's arguments (measured, --design, --fit, --front, fit options, --out, engine)."""
    parser.add_argument(
        "measured",
        type=Path,
        help=f"folder of measured runs ({offered.RUNS_TOML} and its CSV files; docs/calibration.md)",
    )
    parser.add_argument("--design", type=Path, help="the prototype's design TOML (default: the baseline)")
    parser.add_argument(
        "--fit",
        nargs="+",
        required=True,
        choices=offered.ESTIMATES,
        metavar="ESTIMATE",
        help=f"data-file estimates to fit: {', '.join(offered.ESTIMATES)}",
    )
    parser.add_argument(
        "--front",
        type=Path,
        metavar="RESULTS_DIR",
        help="a sweep's or search's folder whose designs to re-run on the fitted numbers: which "
        "front designs stay on the front and which leave it",
    )
    parser.add_argument("--bin", type=float, default=offered.BIN_S, help="seconds a comparison bin spans")
    parser.add_argument(
        "--max-iters",
        type=int,
        default=offered.MAX_ITERS,
        help="Levenberg-Marquardt iterations at most (each one engine call for its Jacobian)",
    )
    parser.add_argument(
        "--jitter-runs",
        type=int,
        default=offered.JITTER_REPLICAS,
        help="runs that measure the model's own jitter, at the start and at the fit",
    )
    parser.add_argument(
        "--restarts",
        type=int,
        default=offered.RESTARTS,
        help="fits started again, from the best of spread points, where the first leaves a run unexplained",
    )
    parser.add_argument(
        "--out",
        type=folder,
        help="folder for calibration.toml and report.html (default: results/calibration-<MEASURED_DIR's name>/)",
    )
    add_engine_argument(parser)
    parser.set_defaults(engine="mujoco_c")  # the fastest on a CPU; every engine returns the traces a fit compares


def main(args) -> int:
    """Fits the estimates and writes calibration.toml and report.html; returns 0 where they reproduce the runs.

    Returns 1 where the fit leaves a measured run unexplained (a residual RMS above REPRODUCE_RMS).
    """
    from wallbot_mjx import engines
    from wallbot_mjx.export import calibration
    from wallbot_mjx.robot import components
    from wallbot_mjx.robot.design import Design
    from wallbot_mjx.study import calibrate
    from wallbot_mjx.study import config as sweep_config
    from wallbot_mjx.study.tables import text_table

    calibrate.require_toolbox()
    design = Design.from_toml(args.design) if args.design else Design.baseline()
    measured = calibrate.read_measured(args.measured)
    if not args.bin > 0 or args.max_iters < 1 or args.jitter_runs < 2 or args.restarts < 0:
        raise ValueError("--bin must be > 0 s, --max-iters >= 1, --jitter-runs >= 2 and --restarts >= 0")
    evaluate = engines.choose(args.engine)
    out = args.out or Path("results") / f"calibration-{args.measured.resolve().name}"
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "optimiser.log", "w") as log:
        options = calibrate.FitOptions(args.bin, args.max_iters, log, args.jitter_runs, args.restarts)
        cal = calibrate.calibrate(design, measured, args.fit, evaluate, options)
    front = None
    if args.front is not None and cal.reproduces:
        components.apply_overlay(cal.overlay, str(out / calibration.CALIBRATION_TOML))
        config = sweep_config.of_folder(args.front)
        front = calibrate.front_shift(args.front, config, evaluate)
        calibrate.write_front(out, front, config)
    path = calibration.write(out, cal, args.measured, args.engine, front)
    print(
        text_table(
            ["estimate", "entry", "nominal", "fitted", "95 % +-", "low", "high", "identified"],
            [[e.name, e.entry, e.nominal, e.value, e.half_width, e.low, e.high, e.identified] for e in cal.estimates],
        )
    )
    print(text_table(["run", "travel_rms", "current_rms"], [[r.name, r.travel_rms, r.current_rms] for r in cal.runs]))
    if cal.predictions:
        rows = [
            [p.inclination_deg, *(p.no_interval or f"{v:.4g} +- {h:.2g}" for v, h in zip(p.value, p.half_width))]
            for p in cal.predictions
        ]
        print(text_table(["predicted at deg", *(f"{m} (95 % +-)" for m in offered.PREDICTED)], rows))
    print("\n".join(f"- {f}" for f in cal.findings + ((front.sentence(),) if front else ())))
    print(f"wrote {path} and {out / calibration.REPORT_HTML}")
    return 0 if cal.reproduces else 1
