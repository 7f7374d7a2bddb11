"""Sweep configs: the shipped ones load; broken ones fail at once, name the key and write nothing."""

import dataclasses
from pathlib import Path

import pytest
import tomllib

from wallbot_mjx.robot.design import Design
from wallbot_mjx.study import config, sampling, sweep

SWEEPS = Path(__file__).parent.parent / "sweeps"

GOOD = """
name = "t"
samples = 9
sampler = "sobol"
inclinations_deg = [0, 90]
duration_s = 12.0
[design]
a1_m = [0.05, 0.09]
n_pumps = [1, 3]
material = ["aluminium_6061", "carbon_fibre"]
payload_kg = 0.1
"""


def parse(text: str) -> config.SweepConfig:
    return config.parse(tomllib.loads(text))


def test_shipped_sweeps_load():
    for path in sorted(SWEEPS.glob("*.toml")):
        cfg = config.load(path)
        assert cfg.chunk_size >= 16 and cfg.samples >= cfg.chunk_size, path
        assert sampling.points(cfg)[0] == {**Design.baseline().to_dict(), **cfg.fixed}


def test_good_config_and_defaults():
    cfg = parse(GOOD)
    assert cfg.ranges == {"a1_m": (0.05, 0.09), "n_pumps": (1, 3)}
    assert cfg.choices == {"material": ("aluminium_6061", "carbon_fibre")}
    assert cfg.fixed == {"payload_kg": 0.1}
    assert cfg.varied == ("a1_m", "material", "n_pumps")  # Design field order, not file order
    assert (cfg.seed, cfg.chunk_size, cfg.aggregate) == (0, 16, "mean")
    assert cfg.constraints == config.Constraints(True, True, True, 1.0, 1.5)
    assert cfg.objectives == {"climb_speed_m_s": "max", "mean_power_w": "min"}


@pytest.mark.parametrize("sampler", config.SAMPLERS)
def test_samplers_stay_in_the_space(sampler):
    cfg = parse(GOOD.replace('"sobol"', f'"{sampler}"'))
    points = sampling.points(cfg)
    assert points[0]["a1_m"] == Design.baseline().a1_m and points[0]["payload_kg"] == 0.1
    drawn = points[1:]
    assert len(drawn) == (8 if sampler != "grid" else 2 * 2 * 2)
    assert all(0.05 <= p["a1_m"] <= 0.09 and p["n_pumps"] in (1, 2, 3) and p["payload_kg"] == 0.1 for p in drawn)
    assert {p["material"] for p in drawn} == {"aluminium_6061", "carbon_fibre"}
    assert all(isinstance(p["n_pumps"], int) for p in drawn)
    assert sampling.points(cfg) == points  # seeded


def test_seed_changes_draws():
    cfg = parse(GOOD)
    assert sampling.points(cfg) != sampling.points(dataclasses.replace(cfg, seed=1))


BROKEN = [
    ("samples = 9", "samples = 9\nsample = 3", "sample: unknown key"),
    ('name = "t"', 'name = "../t"', "name:"),
    ("samples = 9", 'samples = "9"', "samples: expected a whole number"),
    ("samples = 9", "samples = 9.5", "samples: expected a whole number"),
    ("samples = 9", "samples = true", "samples: expected a whole number"),
    ('sampler = "sobol"', 'sampler = "halton"', "sampler: expected one of grid, random, sobol, lhs"),
    ("inclinations_deg = [0, 90]", "inclinations_deg = [0, 200]", "inclinations_deg[1]: must be <= 180"),
    ("inclinations_deg = [0, 90]", "inclinations_deg = []", "inclinations_deg: expected a non-empty list"),
    ("inclinations_deg = [0, 90]", "inclinations_deg = [90, 90]", "inclinations_deg: angles repeat"),
    ("duration_s = 12.0", "duration_s = 0", "duration_s: must be > 0"),
    ("duration_s = 12.0", "duration_s = nan", "duration_s: expected a number"),
    ("duration_s = 12.0", "duration_s = 1e9", "duration_s: must be <= 3600"),
    ("samples = 9", "samples = 1000000000000", "samples: must be <= 1000000"),
    ("samples = 9", "samples = -3", "samples: must be >= 2"),
    ("[design]", "seed = -1\n[design]", "seed: must be >= 0"),
    ("[design]", "chunk_size = 100000000\n[design]", "chunk_size: must be <= 65536"),
    ("inclinations_deg = [0, 90]", "inclinations_deg = [0, nan]", "inclinations_deg[1]: expected a number"),
    ("inclinations_deg = [0, 90]", "inclinations_deg = [-10, 90]", "inclinations_deg[0]: must be >= 0"),
    ("inclinations_deg = [0, 90]", "inclinations_deg = 90", "inclinations_deg: expected a non-empty list"),
    ("a1_m = [0.05, 0.09]", "a1_m = [-0.05, 0.09]", "design.a1_m: range min -0.05: a1_m: must be > 0"),
    ("a1_m = [0.05, 0.09]", "a1_m = [0.05, inf]", "design.a1_m[1]: expected a number"),
    (
        "a1_m = [0.05, 0.09]",
        "a1_m = [0.05, 0.09]\nreach_fraction = [0.5, 1.5]",
        "design.reach_fraction: range max 1.5: reach_fraction: must be within [0.05, 0.99]",
    ),
    ("n_pumps = [1, 3]", "n_pumps = [0, 3]", "design.n_pumps: range min 0: n_pumps: must be within [1, 8]"),
    ("payload_kg = 0.1", "payload_kg = -0.1", "design.payload_kg: payload_kg: must be >= 0"),
    ("payload_kg = 0.1", "vacuum_kpa = 90.0", "design.vacuum_kpa: vacuum_kpa: 90.0 exceeds"),
    ("payload_kg = 0.1", "link_wall_m = 0.02", "design.link_wall_m: link_wall_m: 0.02 leaves no hollow"),
    ("duration_s = 12.0\n", "", "duration_s: required key is missing"),
    ("a1_m = [0.05, 0.09]", "a1_m = [0.09, 0.05]", "design.a1_m: range min 0.09 must be below max 0.05"),
    ("a1_m = [0.05, 0.09]", "a1_m = [0.05, 0.07, 0.09]", "design.a1_m: a range is [min, max]"),
    ("a1_m = [0.05, 0.09]", 'a1_m = ["a", 0.09]', "design.a1_m[0]: expected a number"),
    ("a1_m = [0.05, 0.09]", 'a1_m = "long"', "design.a1_m: expected a number"),
    ("n_pumps = [1, 3]", "n_pumps = [1, 2.5]", "design.n_pumps[1]: expected a whole number"),
    ("a1_m = [0.05, 0.09]", "a9_m = [0.05, 0.09]", "design.a9_m: unknown design field"),
    ('"carbon_fibre"]', '"balsa"]', "design.material[1]: unknown choice 'balsa'"),
    ('"carbon_fibre"]', '"aluminium_6061"]', "design.material: expected two or more distinct choices"),
    ("payload_kg = 0.1", "servo = 7", "design.servo: expected a non-empty string"),
    ("[design]", "chunk_size = 0\n[design]", "chunk_size: must be >= 1"),
    ("[design]", 'aggregate = "median"\n[design]', "aggregate: expected one of mean, worst"),
    (
        "[design]",
        'objectives = {climb_speed_m_s = "min", mean_power_w = "min"}\n[design]',
        "objectives: the sweep optimises",
    ),
    ("[design]", 'constraints = {no_fall = "yes"}\n[design]', "constraints.no_fall: expected true or false"),
    (
        "[design]",
        'constraints = {peak_torque_ratio_below = "1"}\n[design]',
        "constraints.peak_torque_ratio_below: expected a number",
    ),
    ("[design]", "constraints = {adhesion_margin = 2.0}\n[design]", "constraints.adhesion_margin: unknown key"),
]


@pytest.mark.parametrize("old, new, message", BROKEN, ids=[b[2].split(":")[0] for b in BROKEN])
def test_broken_configs_fail_fast_name_the_key_and_write_nothing(tmp_path, old, new, message):
    assert old in GOOD
    path = tmp_path / "broken.toml"
    path.write_text(GOOD.replace(old, new, 1))
    with pytest.raises(ValueError) as err:
        sweep.run_sweep(config.load(path), tmp_path / "out", evaluate=_never)
    text = str(err.value)
    assert "\n" not in text and text.startswith(f"{path}: ") and message in text, text
    assert not (tmp_path / "out").exists()


def test_nothing_varied_and_bad_toml(tmp_path):
    with pytest.raises(ValueError, match="design: nothing varies"):
        parse(GOOD.split("[design]")[0] + "[design]\npayload_kg = 0.1\n")
    path = tmp_path / "bad.toml"
    path.write_text("name = ")
    with pytest.raises(ValueError, match="not valid TOML"):
        config.load(path)


def test_grid_too_small_fails_before_writing(tmp_path):
    cfg = parse(GOOD.replace('"sobol"', '"grid"').replace("samples = 9", "samples = 8"))
    with pytest.raises(ValueError, match="samples: a grid over a1_m, material, n_pumps needs at least 9 designs"):
        sweep.run_sweep(cfg, tmp_path / "out", evaluate=_never)
    assert not (tmp_path / "out").exists()


def test_cli_error_is_one_line(tmp_path, capsys):
    from wallbot_mjx import cli

    path = tmp_path / "broken.toml"
    path.write_text(GOOD.replace("samples = 9", "samples = -1"))
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"wallbot sweep: error: {path}: samples: must be >= 2, got -1"
    assert not (tmp_path / "out").exists()


def _never(*_):
    raise AssertionError("a broken config must not reach the simulator")


@pytest.mark.parametrize(
    "space, duration, shortest",
    [
        ("", 4.0, 8.0),  # the baseline's 4 s cycle: one of warm-up, one measured
        ("period_s = [3.0, 6.0]\n", 10.0, 12.0),  # the range's slowest end sets it
    ],
)
def test_a_duration_that_measures_nothing_is_refused_naming_the_shortest(space, duration, shortest, tmp_path):
    """The first gait cycle is warm-up (fold.window): a shorter run measures nothing, and its metrics
    would all be None. The shortest duration is the gait's own arithmetic (gait.timing)."""
    text = GOOD.replace("duration_s = 12.0", f"duration_s = {duration}").replace("[design]\n", "[design]\n" + space)
    message = rf"^duration_s: {duration:g} s measures nothing .*give at least {shortest:g} s$"
    with pytest.raises(ValueError, match=message):
        sweep.run_sweep(parse(text), tmp_path / "out", evaluate=_never)
    assert not (tmp_path / "out").exists()  # refused before anything is written
    config.check_duration(parse(text.replace(f"duration_s = {duration}", f"duration_s = {shortest}")))


def test_a_config_json_of_another_shape_is_a_one_line_error(tmp_path):
    (tmp_path / "config.json").write_text("{}")
    with pytest.raises(ValueError, match="not the config.json"):
        config.of_folder(tmp_path)
