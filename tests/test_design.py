"""Design validation, the mass model against closed-form densities, and one-line CLI errors."""

import math
import subprocess
import sys

import numpy as np
import pytest

from wallbot_mjx.robot import components, mass, spec
from wallbot_mjx.robot.design import Design, Params


def structure_volume(d: Design) -> float:
    """Plate plus 16 square tubes, from the design's dimensions (written out here on purpose)."""
    section = d.link_width_m**2 - (d.link_width_m - 2 * d.link_wall_m) ** 2
    return d.body_length_m * d.body_width_m * d.body_thickness_m + 4 * section * (d.a1_m + d.a2_m + d.a3_m + d.a4_m)


def test_carbon_fibre_is_lighter_by_what_the_densities_say():
    al = Design.baseline()
    cf = al.replace(material="carbon_fibre")
    rho = {n: components.spec("material", n)["density_kg_m3"] for n in ("aluminium_6061", "carbon_fibre")}
    expected = (rho["aluminium_6061"] - rho["carbon_fibre"]) * structure_volume(al)
    # Total mass from the MuJoCo model compiled from MjSpec: float32 parameters, ~1e-6 relative.
    total = lambda d: float(np.sum(spec.compile_model(d).body_mass))
    assert total(al) - total(cf) == pytest.approx(expected, rel=1e-4)
    assert total(al) == pytest.approx(float(mass.total_mass_kg(Params.from_designs(al))), rel=1e-5)


def test_mass_budget_adds_up_to_the_model():
    d = Design.baseline().replace(payload_kg=0.3, battery="lipo_3s_5000")
    budget = mass.budget(Params.from_designs(d))
    assert sum(float(v) for v in budget.values()) == pytest.approx(
        float(np.sum(spec.compile_model(d).body_mass)), rel=1e-4
    )


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"a1_m": -0.05}, "a1_m"),
        ({"vacuum_kpa": -5}, "vacuum_kpa"),
        ({"material": "wood"}, "material"),
        ({"surface": "ice"}, "surface"),
        ({"effector": "glue"}, "effector"),
        ({"wingspan_m": 1.0}, "wingspan_m"),
        ({"vacuum_kpa": 90}, "vacuum_kpa"),
        ({"cup_area_factor": 1.5}, "cup_area_factor"),
        ({"n_pumps": 1.5}, "n_pumps"),
        ({"period_s": math.nan}, "period_s"),
    ],
)
def test_bad_design_values_name_the_field(changes, field):
    with pytest.raises(ValueError, match=field):
        Design.from_dict(changes)


def test_design_toml_round_trip(tmp_path):
    d = Design.baseline().replace(a2_m=0.083, servo="ds3218")
    path = tmp_path / "d.toml"
    path.write_text(d.to_toml())
    assert Design.from_toml(path) == d


@pytest.mark.parametrize(
    "argv, field",
    [
        (["--set", "bogus_key=1"], "bogus_key"),
        (["--set", "a3_m=-0.1"], "a3_m"),
        (["--set", "vacuum_kpa=-1"], "vacuum_kpa"),
        (["--inclination", "200"], "inclination"),
        (["--heading", "400"], "heading_deg"),
        (["--turn", "-120"], "turn_deg_s"),
    ],
)
def test_simulate_bad_input_is_a_one_line_error(argv, field, tmp_path):
    run = subprocess.run(
        [sys.executable, "-m", "wallbot_mjx.cli", "simulate", "--out", str(tmp_path), *argv],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 2
    lines = [line for line in run.stderr.splitlines() if line.strip() and "warp" not in line]
    assert len(lines) == 1 and field in lines[0] and "Traceback" not in run.stderr, run.stderr
    assert not (tmp_path / "metrics.json").exists()


@pytest.mark.parametrize(
    "text, message",
    [
        ("a1_m = 0.08\n[design]\na2_m = 0.06\n", r"a1_m outside \[design\]"),  # dropped without a word before
        ("design = 3\n", "design must be a table"),
    ],
)
def test_a_design_file_outside_its_table_is_refused(tmp_path, text, message):
    path = tmp_path / "d.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        Design.from_toml(path)
