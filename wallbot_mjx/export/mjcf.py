"""One design as MJCF in the MuJoCo Menagerie layout, with its gait, for plain MuJoCo (`wallbot export`).

The folder holds `robot.xml` (the robot, its servos and native adhesion actuators, the
start keyframe), `scene.xml` (includes the robot; adds the wall, the wall contact pairs,
gravity for the inclination, lights), `gait.csv` (every actuator's control at every
physics step, open loop: the gait's IK targets and the vacuum each cup would reach if it
sealed whenever its valve is open, plus the let-go gravity ramp), `design.toml` and
`metrics.json` (the prediction of the engine chosen, as `wallbot simulate` writes it; the
replay of the folder in plain MuJoCo is the check against it).

An infeasible design (invalid, out of reach at the stance or during the gait, or falling
in the prediction) raises ValueError before anything is written.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from wallbot_mjx import engines
from wallbot_mjx.engines import fold, mujoco_c
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.engines.open_loop import OpenLoop, check_reachable, open_loop
from wallbot_mjx.export.layout import DESIGN_TOML, GAIT_CSV, METRICS_JSON, ROBOT_XML, SCENE_XML, START_KEY, gait_csv
from wallbot_mjx.robot import spec
from wallbot_mjx.robot.design import Design, Params
from wallbot_mjx.study import tables


def scene_spec(design: Design, inclination_deg: float, table: OpenLoop) -> mujoco.MjSpec:
    """Builds the whole scene as one spec: the robot with its keyframe, the wall, lights."""
    scene = spec.mujoco_c_spec(design, inclination_deg)
    start = mujoco_c.start(scene.compile(), table.servo[0])
    scene.add_key(name=START_KEY, qpos=start.qpos.tolist(), ctrl=table.ctrl[0].astype(np.float64).tolist())

    scene.add_texture(
        name="wall",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        mark=mujoco.mjtMark.mjMARK_EDGE,
        rgb1=[0.78, 0.78, 0.75],
        rgb2=[0.7, 0.7, 0.67],
        markrgb=[0.5, 0.5, 0.5],
        width=300,
        height=300,
    )
    scene.add_material(name="wall", textures=["", "wall"], texuniform=True, texrepeat=[10, 10])
    scene.geom("wall").material = "wall"
    scene.add_texture(
        name="skybox",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.3, 0.5, 0.7],
        rgb2=[0, 0, 0],
        width=512,
        height=3072,
    )
    scene.worldbody.add_light(
        name="key", pos=[0.3, -0.6, 1.2], dir=[-0.2, 0.5, -1.0], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    )
    scene.visual.headlight.ambient = [0.3, 0.3, 0.3]
    scene.visual.global_.offwidth, scene.visual.global_.offheight = 1280, 960
    return scene


def _robot_spec(scene: mujoco.MjSpec) -> mujoco.MjSpec:
    """The scene without what belongs to the world: wall, pairs, lights, assets, gravity, visual."""
    robot = scene.copy()
    for element in [*robot.pairs, *robot.lights, *robot.materials, *robot.textures, robot.geom("wall")]:
        robot.delete(element)
    robot.option.gravity = mujoco.MjSpec().option.gravity
    robot.visual = mujoco.MjSpec().visual
    return robot


def _minus(scene: ET.Element, robot: ET.Element) -> ET.Element:
    """`scene` with what `robot` declares replaced by `<include file=robot.xml>`.

    Named elements that robot.xml has are dropped from each section; unnamed settings
    (compiler, option) keep only the attributes that differ from robot.xml's."""
    for section in list(scene):
        twin = robot.find(section.tag)
        if twin is None:
            continue
        if len(section):
            names = {(c.tag, c.get("name")) for c in twin}
            for child in list(section):
                if (child.tag, child.get("name")) in names:
                    section.remove(child)
        else:
            for key, value in list(section.attrib.items()):
                if twin.get(key) == value:
                    del section.attrib[key]
        if not len(section) and not section.attrib:
            scene.remove(section)
    scene.insert(0, ET.Element("include", file=ROBOT_XML))
    return scene


def mjcf(scene: mujoco.MjSpec) -> tuple[str, str]:
    """Returns the (robot.xml, scene.xml) text of a scene_spec, both from MjSpec.to_xml."""
    robot_xml = _robot_spec(scene).to_xml()
    tree = _minus(ET.fromstring(scene.to_xml()), ET.fromstring(robot_xml))
    ET.indent(tree)
    return robot_xml, ET.tostring(tree, encoding="unicode") + "\n"


def files(
    design: Design, inclination_deg: float = 90.0, duration_s: float = 12.0, engine: str = "mujoco_c"
) -> dict[str, str]:
    """Builds every file of the export folder, name -> text.

    Args:
        design: the design to export.
        inclination_deg: the climb angle of the scene and the prediction, deg.
        duration_s: simulated seconds of gait.csv and the prediction.
        engine: the engine of the prediction (metrics.json), a name of engines.ENGINES.

    Raises:
        ValueError: if the design is infeasible.
    """
    cfg = RunConfig(duration_s=duration_s)
    fold.check_duration(design, cfg)
    if engine != "mujoco_c":
        engines.refuse_obstacles([design], engine)
    p = Params.from_designs(design)
    table = open_loop(p, cfg.n_steps)
    check_reachable(p, table)
    scene = scene_spec(design, inclination_deg, table)
    robot_xml, scene_xml = mjcf(scene)
    batch, _ = engines.get(engine)([design], [inclination_deg], cfg)
    prediction = {k: v[0] for k, v in batch.items()}
    if bool(prediction["fell"][0]) or not bool(prediction["finite"][0]):
        raise ValueError(f"infeasible: the design falls at {inclination_deg:g} deg in the {engine} prediction")
    return {
        ROBOT_XML: robot_xml,
        SCENE_XML: scene_xml,
        GAIT_CSV: gait_csv([actuator.name for actuator in scene.actuators], table),
        DESIGN_TOML: design.to_toml(),
        METRICS_JSON: json.dumps(
            [row | tables.calibration_stamp() for row in fold.records(prediction, [inclination_deg], design, engine)],
            indent=2,
        )
        + "\n",
    }


def choose(design_toml=None, pareto_csv=None, row=None) -> tuple[Design, str]:
    """Returns (design, default folder name) from a design TOML, a pareto.csv row, or the baseline."""
    if design_toml and pareto_csv:
        raise ValueError("give --design or --pareto, not both")
    if row is not None and not pareto_csv:
        raise ValueError("--row needs --pareto")
    if design_toml:
        return Design.from_toml(design_toml), Path(design_toml).stem
    if pareto_csv:
        rows = tables.read_csv(pareto_csv)
        if not rows:
            raise ValueError(f"{pareto_csv} has no designs (no feasible design made the front): export one by --design")
        if row is None or not 0 <= row < len(rows):
            raise ValueError(f"--row: give a row of {pareto_csv}, 0 (fastest) to {len(rows) - 1}")
        chosen = rows[row]
        return tables.design_from_row(chosen), f"{Path(pareto_csv).parent.name}_{chosen.get('design_id', row)}"
    return Design.baseline(), "baseline"
