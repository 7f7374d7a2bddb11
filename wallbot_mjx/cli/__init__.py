"""`wallbot COMMAND ...`: each command lives in its own module of this package, which provides
`add_arguments(parser)` and `main(args) -> int` (arguments, a call into the library, printing);
bad input ends as a one-line error. Only this package imports the command modules."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from pathlib import Path

COMMANDS = {
    "simulate": ("wallbot_mjx.cli.simulate", "run one design at one or more inclinations"),
    "sweep": ("wallbot_mjx.cli.sweep", "run a design sweep from a sweeps/*.toml config"),
    "search": ("wallbot_mjx.cli.search", "search a sweep's design space at a budget of simulations (TPE, NSGA-II, ...)"),
    "export": ("wallbot_mjx.cli.export", "write a design as MJCF with its gait for plain MuJoCo"),
    "replay": ("wallbot_mjx.cli.replay", "run an exported model and its gait.csv in MuJoCo C"),
    "render": ("wallbot_mjx.cli.render", "render an exported model climbing to a GIF, MP4 or PNG"),
    "report": ("wallbot_mjx.cli.report", "write a Markdown design report for a results folder"),
    "bench": ("wallbot_mjx.cli.bench", "benchmark the engines against each other"),
    "calibrate": ("wallbot_mjx.cli.calibrate", "fit the model's estimates to a prototype's measured climbs"),
}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="wallbot", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    argv = sys.argv[1:] if argv is None else argv
    chosen = next((a for a in argv if not a.startswith("-")), None)
    for name, (module, help_text) in COMMANDS.items():
        command = sub.add_parser(name, help=help_text)
        if name == chosen:
            mod = importlib.import_module(module)
            mod.add_arguments(command)
            command.set_defaults(func=mod.main)
    args = parser.parse_args(argv)
    _persistent_compile_cache()
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError) as err:
        print(f"wallbot {args.command}: error: {err}", file=sys.stderr)
        return 2


def add_engine_argument(parser) -> None:
    """--engine, shared by the commands that simulate many designs."""
    from wallbot_mjx.engines import ENGINES

    parser.add_argument("--engine", default="auto", choices=("auto", *ENGINES),
                        help="auto: Warp on a CUDA GPU where warp is installed, MJX on another accelerator, "
                             "MuJoCo C where JAX runs on the CPU (the fastest there)")


def add_calibration_argument(parser) -> None:
    """--calibration, shared by the commands that simulate."""
    parser.add_argument("--calibration", type=Path, metavar="CALIBRATION_TOML",
                        help="run on the numbers `wallbot calibrate` fitted (its [overlay] over data/components.toml)")


def apply_calibration(path: Path | None) -> None:
    """A calibration's overlay over the data file, before anything is simulated."""
    if path is not None:
        from wallbot_mjx.robot import components

        components.load_overlay(path)
        replaced = components.overlay_record()[-1]["overlay"]
        print(f"on the calibrated numbers of {path}: " + ", ".join(
            f"{table}.{name}.{key} = {value:g}" for table, entries in replaced.items()
            for name, values in entries.items() for key, value in values.items()))


def _persistent_compile_cache() -> None:
    """A second run with the same shapes reuses the first one's XLA programs (compiles of
    30-60 s on a CPU). WALLBOT_JAX_CACHE names the folder; an empty value turns it off."""
    folder = os.environ.get("WALLBOT_JAX_CACHE", str(Path.home() / ".cache" / "wallbot_mjx" / "jax"))
    if folder:
        import jax

        jax.config.update("jax_compilation_cache_dir", folder)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)

