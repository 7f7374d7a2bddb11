"""`wallbot report results/<name> [--design ID] [--robust]`: a Markdown page on one design of a sweep or search."""

from __future__ import annotations

from pathlib import Path

from wallbot_mjx.cli import add_engine_argument, engine_name, out_file, starting


def add_arguments(parser) -> None:
    """Adds the report command's arguments (folder, --design, --out, --export, --robust, engine) to its parser."""
    from wallbot_mjx.study.robust import ROBUSTNESS_CSV

    parser.add_argument("folder", help="a results folder (results/<name>/)")
    parser.add_argument("--design", type=int, help="design_id to report (default: the fastest on the front)")
    parser.add_argument("--out", type=out_file, help="Markdown file (default: <folder>/report.md)")
    parser.add_argument(
        "--export",
        type=Path,
        help="the design's export folder, for its render and replay check "
        "(default: models/<folder name>_<design_id>, if it exists)",
    )
    parser.add_argument(
        "--robust",
        action="store_true",
        help="first re-run the front at 30, 60, 75 deg and under manufacturing and payload "
        f"tolerances ({ROBUSTNESS_CSV}); the report says which designs stay feasible",
    )
    add_engine_argument(parser, "with --robust, the re-runs; ")


def main(args) -> int:
    """Writes the Markdown report on one design, re-running the front first with --robust; returns the exit status."""
    if args.export is not None and not (args.export / "metrics.json").is_file():  # export/layout.py's METRICS_JSON
        raise ValueError(f"--export: {args.export} is not an export folder of `wallbot export` (no metrics.json)")
    if not args.robust and args.engine != "auto":
        raise ValueError("--engine: the report simulates only with --robust")

    from wallbot_mjx import cli, engines
    from wallbot_mjx.export.report import REPORT_MD, render
    from wallbot_mjx.study import search

    cli.apply_folder_calibration(Path(args.folder))
    if args.robust:
        engine = engine_name(args.engine)
        starting(engine, "the front's designs off the nominal point")
        search.reevaluate_folder(args.folder, engines.get(engine))
    out = Path(args.out) if args.out else Path(args.folder) / REPORT_MD
    text = render(args.folder, args.design, out, args.export)
    out.write_text(text)
    print(f"wrote {out}")
    return 0
