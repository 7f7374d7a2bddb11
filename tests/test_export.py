"""Export to MJCF, replay in MuJoCo C, render and report.

The predictions (the export's default engine on a CPU, MuJoCo C with the closed-loop vacuum: 12 s
of simulated climb per design) are made once, by the module fixture that exports both designs: the
baseline and a design the search found. The replay of the files in plain MuJoCo is the check
against them.
"""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from helpers import AGREEMENT, BASELINE_FOLDER, CARBON, DURATION_S, SEARCHED_FOLDER
from wallbot_mjx import cli
from wallbot_mjx.engines import fold
from wallbot_mjx.export import layout, mjcf, render, replay, report
from wallbot_mjx.robot import mass, spec
from wallbot_mjx.robot.design import FIELD_TYPES, Design, Params
from wallbot_mjx.study import tables

DESIGNS = {"baseline": Design.baseline(), "searched": Design.from_toml(SEARCHED_FOLDER / "design.toml")}
COMMITTED = {"baseline": BASELINE_FOLDER, "searched": SEARCHED_FOLDER}


@pytest.fixture(scope="module")
def exported(tmp_path_factory) -> dict[str, Path]:
    return {
        name: layout.write(tmp_path_factory.mktemp(name), mjcf.files(design, 90.0, DURATION_S))
        for name, design in DESIGNS.items()
    }


# What an export reproduces on any x86-64 machine. design.toml is exact. The XML's and
# gait.csv's numbers come from float32 IK on the CPU: MjSpec.to_xml keeps 6 significant digits
# (a last-bit change can flip the 6th: 1e-5 relative), gait.csv 9 (float32's own ~6e-8, so a
# few ulps of another CPU's vector math: 1e-6); XLA's optimisation level reorders the IK's float32
# trig (measured: 2.2e-6 rad at most between XLA's default and cheap options), so gait angles also
# get 1e-5 rad absolute (0.0006 deg). metrics.json is the prediction, which the
# contact dynamics make sensitive to last-bit differences of the gait's float32 targets: the MJX
# prediction on another 2-core x86-64 machine put the baseline's climb speed 0.7 % off (3.549 vs
# 3.523 mm/s) and its power 0.1 %; MuJoCo C steps in float64 from the same targets, and
# keeps the same tolerances: speed-derived metrics 3 %, power 1 %, contact-force metrics (margins,
# torques, currents) 5 %, slip 0.5 mm, and the design's own numbers (mass, cup force, cycle) 1e-5.
# The straight climb's near-zero sideways motion follows the same noise as the speed (0.7 % of
# ~4 mm/s is 3e-5 m/s; here it is 5e-5 m/s, 0.7 deg off the heading, 0.01 deg/s of yaw):
# absolute tolerances a few times that.
XML_RTOL, GAIT_RTOL, GAIT_ATOL = 2e-5, 1e-6, 1e-5
PREDICTION_TOLERANCES = {  # metric: (rtol, atol)
    "climb_speed_m_s": (0.03, 0.0),
    "speed_m_s": (0.03, 0.0),
    "energy_per_m_j": (0.03, 0.0),
    "cost_of_transport": (0.03, 0.0),
    "climb_height_per_charge_m": (0.03, 0.0),
    "mean_power_w": (0.01, 0.0),
    "servo_power_w": (0.02, 0.0),
    "endurance_s": (0.01, 0.0),
    "slip_m": (0.0, 5e-4),
    "lateral_drift_m_s": (0.0, 2e-4),
    "heading_error_deg": (0.0, 3.0),
    "yaw_rate_deg_s": (0.0, 0.05),
}
DESIGN_NUMBERS = ("mass_kg", "cup_force_n", "cycle_period_s", "measured_s")  # no physics in these: 1e-5
CONTACT_RTOL = 0.05  # every other metric comes from the contact forces and torques
NUMBER = re.compile(r"-?\d+\.?\d*(?:e[-+]?\d+)?")


def assert_same_numbers(fresh: str, committed: str, rtol: float, what: str, atol: float = 1e-9) -> None:
    """Equal text around the numbers, numbers within rtol (and atol)."""
    assert NUMBER.sub("#", fresh) == NUMBER.sub("#", committed), f"{what}: the text changed"
    a = np.array(NUMBER.findall(fresh), float)
    b = np.array(NUMBER.findall(committed), float)
    np.testing.assert_allclose(a, b, rtol=rtol, atol=atol, err_msg=what)


@pytest.mark.parametrize("name", COMMITTED)
def test_exporting_again_reproduces_the_committed_models(exported, name):
    """If this fails beyond the tolerances, the model or MJX changed: re-export with `wallbot export`."""
    fresh, committed = exported[name], COMMITTED[name]
    assert (fresh / layout.DESIGN_TOML).read_text() == (committed / layout.DESIGN_TOML).read_text()
    for file in (layout.ROBOT_XML, layout.SCENE_XML):
        assert_same_numbers((fresh / file).read_text(), (committed / file).read_text(), XML_RTOL, file)
    assert_same_numbers(
        (fresh / layout.GAIT_CSV).read_text(),
        (committed / layout.GAIT_CSV).read_text(),
        GAIT_RTOL,
        layout.GAIT_CSV,
        GAIT_ATOL,
    )
    (new,), (old,) = (json.loads((folder / layout.METRICS_JSON).read_text()) for folder in (fresh, committed))
    assert new.keys() == old.keys() and new["design"] == old["design"] and new["engine"] == old["engine"]
    for key in fold.METRICS:
        if isinstance(old[key], (bool, type(None))) or key == "min_attached_cups":
            assert new[key] == old[key], key
        else:
            rtol, atol = PREDICTION_TOLERANCES.get(key, (1e-5 if key in DESIGN_NUMBERS else CONTACT_RTOL, 0.0))
            assert new[key] == pytest.approx(old[key], rel=rtol, abs=atol), key


@pytest.mark.parametrize("name", DESIGNS)
def test_mujoco_c_replay_agrees_with_the_prediction(exported, name):
    """The replay plays gait.csv's open-loop vacuum; the prediction closes the loop on the seal."""
    (c,) = replay.replay_folder(exported[name], 90.0)
    predicted = metrics_of(exported[name])
    assert c.keys() == predicted.keys() and c["inclination_deg"] == predicted["inclination_deg"] == 90.0
    assert predicted["engine"] == "mujoco_c" and c["engine"] == replay.REPLAY_ENGINE
    assert c["fell"] is predicted["fell"] is False
    assert c["climb_speed_m_s"] > 0.0
    for key, rtol in AGREEMENT.items():
        assert c[key] == pytest.approx(predicted[key], rel=rtol), key


@pytest.mark.parametrize("name", DESIGNS)
def test_exported_model_has_the_designs_mass_and_link_lengths(exported, name):
    design, p = DESIGNS[name], Params.from_designs(DESIGNS[name])
    m = mujoco.MjModel.from_xml_path(str(exported[name] / layout.SCENE_XML))
    # to_xml writes 6 significant digits: each number rounds by up to 5e-6 of itself
    digits = 5e-6
    assert m.body_mass.sum() == pytest.approx(float(mass.total_mass_kg(p)), rel=digits)
    lengths = [design.a1_m, design.a2_m, design.a3_m, design.a4_m]
    for leg in range(4):
        for j, length in enumerate(lengths):
            link = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, spec.name(leg, f"link{j + 1}"))
            child = spec.name(leg, f"link{j + 2}" if j < 3 else "cup")
            assert 2 * m.geom_size[link, 1] == pytest.approx(length, rel=digits)
            assert m.body(child).pos[0] == pytest.approx(length, rel=digits)


def test_export_folder_layout(exported):
    folder = exported["baseline"]
    scene = mujoco.MjModel.from_xml_path(str(folder / layout.SCENE_XML))
    robot = mujoco.MjModel.from_xml_path(str(folder / layout.ROBOT_XML))  # loads alone, as in Menagerie
    assert '<include file="robot.xml"' in (folder / layout.SCENE_XML).read_text()
    assert (robot.nbody, robot.nu, robot.npair, robot.ngeom) == (scene.nbody, scene.nu, 0, scene.ngeom - 1)
    np.testing.assert_allclose(scene.opt.gravity, spec.gravity(90.0), atol=1e-5)
    names, ctrl, gravity_scale = layout.read_gait(folder / layout.GAIT_CSV)
    assert names == [scene.actuator(i).name for i in range(scene.nu)]
    assert (scene.actuator_trntype[16:] == mujoco.mjtTrn.mjTRN_BODY).all()
    np.testing.assert_allclose(scene.actuator_gainprm[16:, 0], metrics_of(folder)["cup_force_n"], rtol=1e-5)
    assert len(ctrl) == round(DURATION_S / spec.TIMESTEP_S)
    assert gravity_scale[0] == 0.0 and gravity_scale[-1] == 1.0
    np.testing.assert_allclose(scene.key("start").ctrl, ctrl[0], atol=1e-5)
    assert ((ctrl >= scene.actuator_ctrlrange[:, 0] - 1e-5) & (ctrl <= scene.actuator_ctrlrange[:, 1] + 1e-5)).all()
    assert Design.from_toml(folder / layout.DESIGN_TOML) == Design.baseline()
    assert set(metrics_of(folder)) == {"inclination_deg", *fold.METRICS, "engine", "design"}


def metrics_of(folder: Path) -> dict:
    (row,) = json.loads((folder / layout.METRICS_JSON).read_text())
    return row


@pytest.mark.parametrize(
    "override, message",
    [
        ("cup_diameter_m=-0.04", "cup_diameter_m"),  # fails validation
        ("stride_m=0.3", "unreachable"),  # the gait's footholds are out of reach
        ("vacuum_kpa=10", "falls"),  # cups too weak: the prediction falls
    ],
)
def test_infeasible_export_says_so_and_writes_nothing(tmp_path, capsys, override, message):
    out = tmp_path / "model"
    assert cli.main(["export", "--set", override, "--out", str(out), "--duration", str(DURATION_S)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_export_chooses_a_pareto_row(tmp_path):
    folder = fake_results(tmp_path / "results" / "quick")
    design, name = mjcf.choose(pareto_csv=folder / "pareto.csv", row=0)
    assert (design, name) == (CARBON, "quick_1")
    with pytest.raises(ValueError, match="--row"):
        mjcf.choose(pareto_csv=folder / "pareto.csv", row=2)
    header = (folder / "pareto.csv").read_text().splitlines()[0]
    (folder / "pareto.csv").write_text(header + "\n")  # a front with no feasible design
    with pytest.raises(ValueError, match="pareto.csv has no designs"):
        mjcf.choose(pareto_csv=folder / "pareto.csv", row=0)


def test_render_png_shows_the_robot(tmp_path):
    out = tmp_path / "frame.png"
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    subprocess.run(
        [
            sys.executable,
            "-m",
            "wallbot_mjx.cli",
            "render",
            str(BASELINE_FOLDER),
            "--out",
            str(out),
            "--time",
            "1.0",
            "--width",
            "160",
            "--height",
            "120",
        ],
        check=True,
        env=env,
        timeout=300,
    )
    from PIL import Image

    image = np.asarray(Image.open(out))
    assert image.shape == (120, 160, 3)
    centre = image[40:80, 60:100].astype(float)  # the body plate, lighter than the wall's checks
    assert centre.std() > 1.0 or abs(centre.mean() - image.mean()) > 5.0


def test_render_writes_a_gif(tmp_path):
    out = tmp_path / "climb.gif"
    render.save([np.full((8, 8, 3), 80 * i, np.uint8) for i in range(3)], out, fps=10)
    from PIL import Image

    assert Image.open(out).n_frames == 3


def fake_results(folder: Path) -> Path:
    """A results folder in the sweep's layout: the baseline (id 0) and CARBON (id 1) at 45 and 90 deg."""
    designs, rows = [], []
    for design_id, (design, speed, watts) in enumerate([(Design.baseline(), 0.0035, 49.6), (CARBON, 0.0052, 38.2)]):
        p = Params.from_designs(design)
        values = {m: 0.0 for m in fold.METRICS}
        values.update(
            {m: False for m in tables.FLAGS},
            reachable=True,
            finite=True,
            mass_kg=float(mass.total_mass_kg(p)),
            climb_speed_m_s=speed,
            mean_power_w=watts,
        )
        for angle in (45.0, 90.0):
            rows.append(
                {
                    "design_id": design_id,
                    "inclination_deg": angle,
                    **design.to_dict(),
                    **values,
                    "feasible": True,
                    "reason": "",
                }
            )
        designs.append(
            {
                "design_id": design_id,
                **design.to_dict(),
                **values,
                "feasible": True,
                "pareto_rank": 1 - design_id,
                "reason": "",
            }
        )
    folder.mkdir(parents=True)
    (folder / "results.csv").write_text(tables.to_csv(rows, tables.RESULT_COLUMNS))
    (folder / "designs.csv").write_text(tables.to_csv(designs, tables.DESIGN_COLUMNS))
    (folder / "pareto.csv").write_text(tables.to_csv(designs[1:], tables.DESIGN_COLUMNS))
    (folder / "plots").mkdir()
    (folder / "plots" / "pareto_front.png").write_bytes(b"")
    return folder


def test_report_of_the_fastest_design_on_the_front(tmp_path):
    folder = fake_results(tmp_path / "quick")
    assert cli.main(["report", str(folder)]) == 0
    text = (folder / report.REPORT_MD).read_text()
    assert text.startswith("# Design 1 of `quick`")
    for section in (
        "Why this design",
        "Beside the runner-up and the baseline",
        "Where it sits on the front",
        "Parameters",
        "Mass budget",
        "Metrics per inclination",
        "The export: render and replay check",
        "Plots",
    ):
        assert f"## {section}" in text
    assert "| this design (1) | baseline (0) |" in text  # the front holds no other design: no runner-up
    assert "number 1 of 1 by climb speed" in text and "--row 0" in text
    assert "| material | carbon_fibre | aluminium_6061 | changed |" in text
    assert "| 45° | 90° |" in text
    assert "![pareto_front](plots/pareto_front.png)" in text
    total = float(mass.total_mass_kg(Params.from_designs(CARBON)))
    assert f"| **total** | {total:.4g} | 100 |" in text


def test_report_of_a_chosen_design(tmp_path):
    folder = fake_results(tmp_path / "quick")
    text = report.render(folder, design_id=0, out=tmp_path / "elsewhere" / "r.md")
    assert "Pareto rank 1" in text and "](../quick/plots/pareto_front.png)" in text
    with pytest.raises(ValueError, match="design_id 7"):
        report.render(folder, design_id=7)
    parameters = text.split("## Parameters")[1].split("## Mass budget")[0]
    shown = {line.split(" | ")[0].strip("| ") for line in parameters.splitlines() if line.startswith("| ")}
    assert shown - {"field", "---"} == {"a1_m", "a2_m", "material"}  # the fields that vary, no others
    assert set(FIELD_TYPES) >= shown - {"field", "---"}


def test_designs_keep_margins_and_payload_at_the_worst_angle():
    """A mean of minimum margins is a margin no angle has: over the angles designs.csv keeps the
    worst angle's margins and payload, and the mean of speed and power (aggregate = "mean")."""
    from wallbot_mjx.study import config as sweep_config

    cfg = sweep_config.parse(
        {
            "name": "t",
            "samples": 2,
            "sampler": "random",
            "inclinations_deg": [45, 90],
            "duration_s": 8.0,
            "design": {"a1_m": [0.05, 0.09]},
        }
    )
    values = {m: 1.0 for m in fold.METRICS}
    values.update({m: False for m in tables.FLAGS}, reachable=True, finite=True)
    rows = [
        {
            "design_id": 0,
            "inclination_deg": angle,
            **Design.baseline().to_dict(),
            **values,
            "min_adhesion_margin": margin,
            "max_payload_kg": payload,
            "climb_speed_m_s": speed,
            "feasible": True,
            "reason": "",
        }
        for angle, margin, payload, speed in ((45.0, 3.0, 1.7, 0.006), (90.0, 1.6, 0.25, 0.004))
    ]
    (design,) = tables.designs(rows, cfg)
    assert design["min_adhesion_margin"] == np.float32(1.6) and design["max_payload_kg"] == np.float32(0.25)
    assert design["climb_speed_m_s"] == np.float32(0.005)


def test_a_report_checks_the_export_holds_its_design(tmp_path, exported):
    """An export of another design (or a folder that is not an export) gives no replay check: the
    report says so, and an --export that is no export is refused."""
    folder = fake_results(tmp_path / "quick")
    other = tmp_path / "other"
    shutil.copytree(exported["baseline"], other)
    (other / report.REPLAY_JSON).write_text(json.dumps(json.loads((other / layout.METRICS_JSON).read_text())))
    text = report.render(folder, design_id=1, export=other)  # design 1 is CARBON, the export the baseline
    assert "holds another design than this one" in text and "replay (plain MuJoCo C" not in text
    assert cli.main(["report", str(folder), "--export", str(tmp_path / "nowhere")]) == 2


def test_exporting_another_design_over_an_export_drops_its_replay_and_pictures(tmp_path, exported):
    folder = tmp_path / "model"
    shutil.copytree(exported["baseline"], folder)
    for stale in (report.REPLAY_JSON, "climb.gif"):
        (folder / stale).write_text("of the baseline")
    layout.write(folder, {**{n: (folder / n).read_text() for n in layout.FILES}})  # the same design: kept
    assert (folder / report.REPLAY_JSON).exists() and (folder / "climb.gif").exists()
    contents = {n: (folder / n).read_text() for n in layout.FILES} | {layout.DESIGN_TOML: CARBON.to_toml()}
    layout.write(folder, contents)
    assert not (folder / report.REPLAY_JSON).exists() and not (folder / "climb.gif").exists()


@pytest.mark.parametrize("rows, message", [(0, "empty"), (1001, "measures nothing")])
def test_a_cut_gait_table_is_refused(tmp_path, exported, rows, message):
    """An empty gait.csv, or one too short for a gait cycle (a negative measured time before), is one line."""
    folder = tmp_path / "model"
    shutil.copytree(exported["baseline"], folder)
    lines = (folder / layout.GAIT_CSV).read_text().splitlines(keepends=True)
    (folder / layout.GAIT_CSV).write_text("".join(lines[:rows]))
    with pytest.raises(ValueError, match=message):
        replay.replay_folder(folder)


def test_a_row_without_a_front_is_refused():
    with pytest.raises(ValueError, match="--row needs --pareto"):
        mjcf.choose(design_toml="models/baseline/design.toml", row=3)


def test_osmesa_without_its_library_is_one_line(monkeypatch):
    """It ended in an OpenGL traceback (and another from MuJoCo's context at exit) before."""
    import ctypes.util

    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    monkeypatch.setattr(ctypes.util, "find_library", lambda name: None)
    with pytest.raises(ValueError, match="no OSMesa library"):
        render.check_gl()
