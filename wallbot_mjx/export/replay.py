"""An exported folder's scene.xml and gait.csv in MuJoCo C, judged with the MJX metrics.

The climb itself needs nothing of this package: load scene.xml, reset to the `start`
keyframe, and before each `mj_step` set `ctrl` to the next gait.csv row and gravity to
the scene's times the row's gravity_scale. The metrics are those of every engine (same
window, power model and checks): the state is recorded after each step
(mujoco_c.observe) and folded by the shared fold (mujoco_c.recorded_metrics).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np

from wallbot_mjx.engines import fold, mujoco_c
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.engines.open_loop import open_loop
from wallbot_mjx.export import layout
from wallbot_mjx.robot import components, spec
from wallbot_mjx.robot.design import Design, Params


class Export(NamedTuple):
    """An export folder, loaded."""

    model: mujoco.MjModel
    design: Design
    ctrl: np.ndarray  # (n, nu)
    gravity_scale: np.ndarray  # (n,)
    calibration: list[dict]  # the overlays of the numbers the export was made on (metrics.json's; [] without one)

    def start(self) -> mujoco.MjData:
        """Returns the start state (mujoco_c.start; the scene's `start` keyframe holds the same)."""
        return mujoco_c.start(self.model, self.ctrl[0, spec.index(self.model).servo_actuators])


REPLAY_ENGINE = "replay: plain MuJoCo C of scene.xml and gait.csv"  # the `engine` of a replay's records


def load(folder) -> Export:
    """Loads an export folder; ValueError naming what is missing if the folder is not one."""
    folder = Path(folder)
    missing = [
        name
        for name in (layout.SCENE_XML, layout.ROBOT_XML, layout.GAIT_CSV, layout.DESIGN_TOML)
        if not (folder / name).is_file()
    ]
    if missing:
        raise ValueError(f"{folder}: not an export folder of `wallbot export` (no {', '.join(missing)})")
    try:
        m = mujoco.MjModel.from_xml_path(str(folder / layout.SCENE_XML))
    except ValueError as err:  # MuJoCo's XML errors span lines
        raise ValueError(f"{folder / layout.SCENE_XML}: {' '.join(str(err).split())}") from None
    names, ctrl, gravity_scale = layout.read_gait(folder / layout.GAIT_CSV)
    expected = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(m.nu)]
    if names != expected:
        raise ValueError(f"{folder / layout.GAIT_CSV}: columns {names} are not the model's actuators {expected}")
    prediction = folder / layout.METRICS_JSON
    try:
        calibration = json.loads(prediction.read_text())[0].get("calibration", []) if prediction.is_file() else []
    except (ValueError, LookupError, AttributeError) as err:
        raise ValueError(f"{prediction}: not the prediction `wallbot export` writes ({err})") from None
    return Export(m, Design.from_toml(folder / layout.DESIGN_TOML), ctrl, gravity_scale, calibration)


def record(run: Export, inclination_deg: float) -> mujoco_c.Recording:
    """Runs the export at `inclination_deg`, recording the state before and after every step."""
    m, idx = run.model, spec.index(run.model)
    d = run.start()
    first = mujoco_c.observe(m, d, idx)
    rows = [
        mujoco_c.observe(m, d, idx)
        for _ in mujoco_c.play(m, d, run.ctrl, run.gravity_scale, spec.gravity(inclination_deg))
    ]
    return mujoco_c.Recording(*(np.stack(column) for column in zip(first, *rows)))


def replay_folder(folder, inclination_deg: float | None = None) -> list[dict]:
    """Runs an export folder in MuJoCo C, returning metrics.json records (one row).

    By default it runs at the scene's own inclination, on the calibrated numbers the export was
    made on where its metrics.json records them.
    """
    run = load(folder)
    components.apply_record(run.calibration)
    angle = spec.inclination_of(run.model) if inclination_deg is None else inclination_deg
    cfg = RunConfig(duration_s=len(run.ctrl) * spec.TIMESTEP_S)
    fold.check_duration(run.design, cfg, f"{Path(folder) / layout.GAIT_CSV}'s rows")
    p = Params.from_designs(run.design)
    table = open_loop(p, cfg.n_steps)
    values = mujoco_c.recorded_metrics(p, cfg, *mujoco_c.observations(p, table, record(run, angle)))
    return fold.records({k: np.asarray(v)[None] for k, v in values.items()}, [angle], run.design, REPLAY_ENGINE)
