"""`wallbot COMMAND ...`: each command lives in its own module of this package, which provides
`add_arguments(parser)` and `main(args) -> int` (arguments, a call into the library, printing);
bad input ends as a one-line error. Only this package imports the command modules.

A command module imports the library (JAX, MuJoCo, matplotlib: seconds) inside `main`, after its
arguments are checked, so that `--help` and a one-line input error answer at once. The argument
types and helpers every command shares are below the command table.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import math
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from wallbot_mjx.robot.design import Design

DESCRIPTION = (
    "Design search for a four-legged suction-cup wall-climbing robot in MuJoCo: simulate a design, "
    "sweep or search a design space, export the chosen design as MJCF. "
    "`wallbot COMMAND --help` tells more."
)
COMMANDS = {  # name: (module, one line of help); one line per command
    "simulate": ("wallbot_mjx.cli.simulate", "run one design at one or more inclinations"),
    "sweep": ("wallbot_mjx.cli.sweep", "run a design sweep from a sweeps/*.toml config"),
    "search": (
        "wallbot_mjx.cli.search",
        "search a sweep's design space at a budget of simulations (TPE, NSGA-II, ...)",
    ),
    "export": ("wallbot_mjx.cli.export", "write a design as MJCF with its gait for plain MuJoCo"),
    "replay": ("wallbot_mjx.cli.replay", "run an exported model and its gait.csv in MuJoCo C"),
    "render": ("wallbot_mjx.cli.render", "render an exported model climbing to a GIF, MP4 or PNG"),
    "report": ("wallbot_mjx.cli.report", "write a Markdown design report for a results folder"),
    "explore": ("wallbot_mjx.cli.explore", "write a results folder's interactive explorer (HTML), --serve it live"),
    "bench": ("wallbot_mjx.cli.bench", "benchmark the engines against each other"),
    "calibrate": ("wallbot_mjx.cli.calibrate", "fit the model's estimates to a prototype's measured climbs"),
}


class _Help(argparse.ArgumentDefaultsHelpFormatter):
    """--help with each option's default, where it has one (not None, off or empty)."""

    def _get_help_string(self, action):
        if action.default in (None, False, [], argparse.SUPPRESS):
            return action.help
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose error is one line, as every other input error is (usage: --help)."""

    def error(self, message):
        """Exits with status 2 on a one-line error that points to --help."""
        self.exit(2, f"{self.prog}: error: {message} ({self.prog} --help tells the options)\n")


def main(argv=None) -> int:
    """Runs the `wallbot` command line `argv` (default: sys.argv[1:]); returns the exit status.

    A ValueError or an OSError (a path missing, a file where a folder goes, no permission, a full
    disk) from the command is one line on stderr and status 2.
    """
    argv = sys.argv[1:] if argv is None else argv
    args = parser(next((a for a in argv if not a.startswith("-")), None)).parse_args(argv)
    _persistent_compile_cache()
    try:
        return int(args.func(args) or 0)
    except (ValueError, OSError) as err:
        print(f"wallbot {args.command}: error: {err}", file=sys.stderr)
        return 2


def parser(command: str | None = None) -> argparse.ArgumentParser:
    """Builds the `wallbot` parser, with the arguments of `command` (the one given; only its module is imported)."""
    top = _Parser(prog="wallbot", description=DESCRIPTION)
    sub = top.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        command_parser = sub.add_parser(name, help=help_text, description=help_text, formatter_class=_Help)
        if name == command:
            # quietly: a module that imports MJX at the top (bench) would print mujoco.mjx's
            # 'Failed to import warp' where warp is absent (wallbot_mjx.import_mjx_quietly)
            with contextlib.redirect_stdout(io.StringIO()):
                mod = importlib.import_module(module)
            mod.add_arguments(command_parser)
            command_parser.set_defaults(func=mod.main)
    return top


def add_cluster_argument(parser) -> None:
    """Adds --cluster, shared by sweep and search: their chunks as tasks on a Ray cluster."""
    parser.add_argument(
        "--cluster",
        metavar="ADDRESS",
        default=os.environ.get("RAY_ADDRESS") or None,
        help="run the chunks on a Ray cluster: auto (the one `ray start` runs here) or HEAD:6379 "
        "(default: $RAY_ADDRESS, else on this machine); needs pip install -e '.[cluster]'",
    )


def add_calibration_argument(parser) -> None:
    """Adds --calibration, shared by the commands that simulate."""
    parser.add_argument(
        "--calibration",
        type=Path,
        metavar="CALIBRATION_TOML",
        help="run on the numbers `wallbot calibrate` fitted (its [overlay] over data/components.toml)",
    )


def apply_calibration(path: Path | None) -> None:
    """Applies a calibration's overlay over the data file, before anything is simulated."""
    if path is not None:
        from wallbot_mjx.robot import components

        components.load_overlay(path)
        _say_calibrated(str(path), components.overlay_record()[-1:])


def apply_folder_calibration(folder: Path, calibration: Path | None = None) -> None:
    """Applies the calibration a results folder was run on (its config.json's record), before
    anything is simulated: a report's re-runs or an export of its designs use the folder's numbers.
    A --calibration given as well is refused: the folder's numbers are its own."""
    import json

    from wallbot_mjx.robot import components

    stamp = Path(folder) / "config.json"
    try:
        data = json.loads(stamp.read_text()) if stamp.is_file() else {}
    except ValueError as err:
        raise ValueError(f"{stamp}: not valid JSON ({err})") from None
    record = data.get("calibration", []) if isinstance(data, dict) else []
    if calibration is not None:
        raise ValueError(f"--calibration: a design of {folder} runs on the numbers the folder was run on; drop it")
    if record:
        components.apply_record(record)
        _say_calibrated(f"{folder} (as it was run)", record)


def _say_calibrated(where: str, record: list[dict]) -> None:
    print(
        f"on the calibrated numbers of {where}: "
        + ", ".join(
            f"{table}.{name}.{key} = {value:g}"
            for entry in record
            for table, entries in entry["overlay"].items()
            for name, values in entries.items()
            for key, value in values.items()
        )
    )


def _persistent_compile_cache() -> None:
    """A second run with the same shapes reuses the first one's XLA programs (compiles of
    30-60 s on a CPU). WALLBOT_JAX_CACHE names the folder; an empty value turns it off. Set
    through JAX's environment variables, read when JAX is first imported: a command that never
    needs JAX never imports it."""
    folder = os.environ.get("WALLBOT_JAX_CACHE", str(Path.home() / ".cache" / "wallbot_mjx" / "jax"))
    if not folder:
        return
    settings = {"jax_compilation_cache_dir": folder, "jax_persistent_cache_min_compile_time_secs": 0.0}
    if "jax" in sys.modules:  # started already (a test calling main): its config is live
        import jax

        for key, value in settings.items():
            jax.config.update(key, value)
    else:
        for key, value in settings.items():
            os.environ.setdefault(key.upper(), str(value))


# Arguments the commands share: argparse types (a bad value is argparse's one-line error,
# before anything is imported) and the options of more than one command.


def inclination(text: str) -> float:
    """Parses a climb angle in [0, 180] degrees (0 floor, 90 wall, 180 ceiling): an argparse type."""
    angle = _number(text)
    if not 0.0 <= angle <= 180.0:
        raise argparse.ArgumentTypeError(f"{text} deg is outside [0, 180] (0 floor, 90 vertical wall, 180 ceiling)")
    return angle


def positive(text: str) -> float:
    """Parses a finite number > 0: an argparse type."""
    value = _number(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def folder(text: str) -> Path:
    """Parses an output folder: not a file that exists (found before a run, not after it): an argparse type."""
    return _output(text, folder=True)


def out_file(text: str) -> Path:
    """Parses an output file: not a folder that exists: an argparse type."""
    return _output(text, folder=False)


def _output(text: str, folder: bool) -> Path:
    path = Path(text)
    if path.exists() and path.is_dir() != folder:
        mismatch = "file; give a folder" if folder else "folder; give a file name"
        raise argparse.ArgumentTypeError(f"{text} is a {mismatch}")
    return path


def count(text: str) -> int:
    """Parses a whole number >= 1: an argparse type."""
    value = _number(text)
    if value != int(value):
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text}")
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text}")
    return int(value)


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text}")
    return value


def add_set_argument(parser) -> None:
    """Adds --set KEY=VALUE ...: repeated and space-separated pairs add up.

    design.parse_overrides refuses a key given twice.
    """
    parser.add_argument(
        "--set",
        action="extend",
        nargs="+",
        default=[],
        metavar="KEY=VALUE",
        help="override design fields: --set a1_m=0.08 material=carbon_fibre, or --set repeated; each field once",
    )


def add_engine_argument(parser, what: str = "") -> None:
    """Adds --engine, shared by the commands that simulate; `what` says what the engine computes there."""
    from wallbot_mjx.engines import ENGINES

    parser.add_argument(
        "--engine",
        default="auto",
        choices=("auto", *ENGINES),
        help=f"{what}auto: MuJoCo C where JAX runs on the CPU (seconds; the fastest there), "
        "Warp on a CUDA GPU where warp is installed, MJX on another accelerator",
    )


# MJX-JAX lets a foot held by fewer newtons than this float off the wall where MuJoCo C holds it
# (README, "Surfaces, end effectors and payload": claws on rough concrete or bark, 4-8 N; 20 N holds in both).
MJX_WEAK_HOLD_N = 20.0


def engine_name(name: str) -> str:
    """Returns the engine `name` stands for ('auto' resolved: engines.auto_name)."""
    from wallbot_mjx import engines

    return engines.auto_name() if name == "auto" else name


def starting(engine: str, runs: str) -> float:
    """Prints a progress line on stderr before an engine runs; returns the time it started.

    The line says what runs and what its first run costs (the MJX engines compile for minutes on a
    CPU, cached on disk for the next run of the same shapes; MuJoCo C's metrics fold for seconds).
    """
    cost = {
        "mujoco_c": "seconds",
        "mjx": "1-3 min to compile on a CPU the first time, then cached",
        "warp": "a minute or more of kernel builds the first time",
    }[engine]
    print(f"simulating {runs} on {engine} ({cost}) ...", file=sys.stderr, flush=True)
    return time.perf_counter()


def warn_weak_hold(design: Design, engine: str) -> None:
    """Warns on stderr where the MJX-JAX engine runs a claw or magnet too weak for it.

    Too weak: its hold on this surface is under MJX_WEAK_HOLD_N.
    """
    if engine != "mjx" or design.effector == "suction_cup":
        return
    from wallbot_mjx.robot.design import Params

    hold = float(Params.from_designs(design).effector_hold_n)
    if hold < MJX_WEAK_HOLD_N:
        print(
            f"warning: a {design.effector} on {design.surface} holds {hold:.3g} N; MJX-JAX lets a foot held by "
            f"under {MJX_WEAK_HOLD_N:g} N float off the wall where MuJoCo C holds it: judge it with "
            "--engine mujoco_c",
            file=sys.stderr,
        )
