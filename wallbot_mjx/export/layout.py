"""An export folder's files: their names, the gait table's format, writing them.

robot.xml    the robot, its servos and native adhesion actuators, the `start` keyframe
scene.xml    includes robot.xml; the wall, the wall contact pairs, gravity, lights
gait.csv     time_s, every actuator's control (actuator order), gravity_scale; a row per step
design.toml  the design
metrics.json the prediction of the engine export ran (its `engine`), as `wallbot simulate` writes it
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from wallbot_mjx.engines.open_loop import OpenLoop

REPLAY_JSON = "replay.json"  # what `wallbot replay FOLDER --out FOLDER/replay.json` writes into an export
PICTURES = (".gif", ".png", ".mp4")  # `wallbot render`'s pictures
ROBOT_XML, SCENE_XML, GAIT_CSV, DESIGN_TOML, METRICS_JSON = FILES = (
    "robot.xml",
    "scene.xml",
    "gait.csv",
    "design.toml",
    "metrics.json",
)
START_KEY = "start"
TIME_COLUMN, GRAVITY_COLUMN = "time_s", "gravity_scale"


def gait_csv(actuator_names: list[str], table: OpenLoop) -> str:
    """Returns gait.csv's text: time_s, every actuator's control (actuator order), gravity_scale.

    One row per physics step.
    """
    out = io.StringIO()
    out.write(",".join([TIME_COLUMN, *actuator_names, GRAVITY_COLUMN]) + "\n")
    rows = np.column_stack([table.ctrl, table.gravity_scale])
    for t, row in zip(table.time_s, rows):
        out.write(f"{t:.3f}," + ",".join(f"{x:.9g}" for x in row) + "\n")
    return out.getvalue()


def read_gait(path) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Reads gait.csv -> (actuator names, ctrl (n, nu), gravity_scale (n,))."""
    with open(path, newline="") as f:
        header = next(csv.reader(f), None)
    if not header:
        raise ValueError(f"{path}: empty; expected columns {TIME_COLUMN}, actuators..., {GRAVITY_COLUMN}")
    if header[0] != TIME_COLUMN or header[-1] != GRAVITY_COLUMN:
        raise ValueError(f"{path}: expected columns {TIME_COLUMN}, actuators..., {GRAVITY_COLUMN}")
    try:
        values = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as err:  # a row cut short or a cell not a number
        reason = str(err).splitlines()[0].split("; use `usecols`")[0]  # numpy's advice is to a programmer
        raise ValueError(f"{path}: {reason}") from None
    if values.shape[1] != len(header) or not np.isfinite(values).all():
        raise ValueError(f"{path}: every row must hold {len(header)} finite numbers")
    return header[1:-1], values[:, 1:-1], values[:, -1]


def write(folder, contents: dict[str, str]) -> Path:
    """Writes `contents` (file name -> text) into `folder`, creating it; returns the folder.

    Over an export of another design, the replay check and the pictures made of that one go."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    earlier = folder / DESIGN_TOML
    if earlier.is_file() and earlier.read_text() != contents.get(DESIGN_TOML):
        for stale in [folder / REPLAY_JSON, *(p for p in folder.iterdir() if p.suffix in PICTURES)]:
            stale.unlink(missing_ok=True)
    for name, text in contents.items():
        (folder / name).write_text(text)
    return folder
