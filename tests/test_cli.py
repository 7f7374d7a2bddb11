"""The command line as a designer first meets it: one `--set` syntax in every command, a run too
short to measure refused, no rate or margin after a fall, a flat stretch of wall before an
obstacle climbed exactly as a flat wall, a warning where MJX-JAX cannot hold a claw; `--help`
and input errors answered without starting JAX. Physics here is MuJoCo C's (seconds on a CPU).
"""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wallbot_mjx import LONGEST_RUN_S, cli
from wallbot_mjx.engines import fold, mujoco_c
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.robot.design import Design, Params, parse_overrides
from wallbot_mjx.study import tables

BASELINE_FOLDER = Path(__file__).parents[1] / "models" / "baseline"
MEASURED_S = 8.0  # the baseline's 4 s gait cycle: one of warm-up, one measured


def one_line(capsys) -> str:
    (line,) = capsys.readouterr().err.strip().splitlines()
    return line


@pytest.mark.parametrize("command", ["simulate", "export"])
def test_set_pairs_add_up_repeated_or_space_separated(command):
    args = cli.parser(command).parse_args(
        [command, "--set", "effector=magnet", "--set", "surface=painted_steel", "a1_m=0.08"]
    )
    assert parse_overrides(args.set) == {"effector": "magnet", "surface": "painted_steel", "a1_m": "0.08"}


@pytest.mark.parametrize("command", ["simulate", "export"])
def test_a_field_set_twice_is_a_one_line_error(command, capsys, tmp_path):
    assert cli.main([command, "--set", "a1_m=0.08", "--set", "a1_m=0.09", "--out", str(tmp_path / "x")]) == 2
    assert "--set a1_m: given twice" in one_line(capsys)
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("command", ["simulate", "export"])
def test_a_run_too_short_to_measure_is_refused_naming_the_shortest(command, capsys, tmp_path):
    """The first gait cycle is warm-up (fold.window): 4 s of the baseline's 4 s cycle measure nothing."""
    assert cli.main([command, "--duration", "4", "--out", str(tmp_path / "x")]) == 2
    line = one_line(capsys)
    assert "4 s measures nothing" in line and line.endswith(f"give at least {MEASURED_S:g} s")
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("command", ["simulate", "export"])
def test_a_run_too_long_to_hold_is_refused_in_one_line(command, capsys, tmp_path):
    """A step count past int32 crashed inside JAX; anything past LONGEST_RUN_S is refused first."""
    assert cli.main([command, "--duration", "1e9", "--out", str(tmp_path / "x")]) == 2
    assert f"is longer than a run may last ({LONGEST_RUN_S:g} s" in one_line(capsys)
    assert not (tmp_path / "x").exists()


def test_a_gait_too_slow_for_the_longest_run_names_no_duration_to_give(capsys, tmp_path):
    """A 2 m cup pumps down for hours (its attach dwell waits for it): no run can measure a cycle."""
    assert cli.main(["simulate", "--set", "cup_diameter_m=2", "--out", str(tmp_path / "x")]) == 2
    assert f"past the longest run ({LONGEST_RUN_S:g} s)" in one_line(capsys)


def test_a_fall_leaves_no_rate_and_no_margin():
    """The magnet on the baseline's MG996R servos falls off painted steel at 90 deg (README: it
    climbs only with DS3218 servos; MuJoCo C): every rate and margin of the run is undefined, not
    the speed of its fall or a best-case margin; the baseline, beside it, keeps its numbers."""
    magnet = Design.baseline().replace(effector="magnet", surface="painted_steel")
    out, trace = mujoco_c.simulate_batch(
        [magnet, Design.baseline()], [90.0], RunConfig(duration_s=MEASURED_S, trace_every=10)
    )
    fell, held = ({k: v[i, 0] for k, v in out.items()} for i in range(2))
    assert fell["fell"] and not held["fell"]
    assert fold.SETTLE_S < fell["fell_at_s"] < MEASURED_S and np.isinf(held["fell_at_s"])
    assert all(np.isnan(fell[k]) for k in fold.WINDOW_METRICS if k not in ("crossing_time_s", "crossing_delay_s"))
    assert np.isfinite(held["climb_speed_m_s"]) and np.isfinite(held["min_adhesion_margin"])
    (row,) = fold.records({k: v[0] for k, v in out.items()}, [90.0], magnet, "mujoco_c")
    assert all(row[k] is None for k in fold.WINDOW_METRICS)
    assert row["fell_at_s"] == pytest.approx(float(fell["fell_at_s"])) and tables.display(row["endurance_s"]) == "–"
    # the trace runs on past the fall (the plots cut it there, from fell_at_s)
    assert trace.time_s.shape == (2, 1, round(MEASURED_S / 0.02))
    assert trace.time_s[0, 0, -1] == pytest.approx(MEASURED_S)


def test_a_run_that_measured_nothing_has_no_rate_and_no_margin():
    """summarize of a window without a step (fold.window: shorter than the warm-up and one cycle)."""
    p = Params.from_designs(Design.baseline())
    acc = fold.initial_accumulator(np.zeros((4, 3)), np.ones(4, bool))
    out = fold.summarize(p, acc, 4.0, 4.0)
    assert all(np.isnan(float(out[k])) for k in fold.WINDOW_METRICS)
    assert not bool(out["fell"]) and float(out["measured_s"]) == 0.0


def test_a_flat_stretch_before_an_obstacle_climbs_as_a_flat_wall():
    """A step 1 m ahead, never reached in 8 s, open loop and with foothold feedback: the run is the
    flat wall's (MuJoCo C, the same steps: equal but for float32 rounding; the extra landing press
    applied everywhere changed the power by 3.6 % and the margin by 5 %), and `crossed` says not reached."""
    base = Design.baseline()
    far = {"obstacle": "step", "obstacle_height_m": 0.02, "obstacle_at_m": 1.0}
    fed = base.replace(foothold_feedback=1.0)
    designs = [base, base.replace(**far), fed, fed.replace(**far)]
    out, _ = mujoco_c.simulate_batch(designs, [90.0], RunConfig(duration_s=MEASURED_S))
    for flat, stepped in ((0, 1), (2, 3)):
        for key in set(fold.METRICS) - {"crossed", "obstacle_reached_s"}:
            # The two gait programs (with and without the obstacle's branch) fuse differently, so
            # float32 positions of ~0.1 m (an ulp: 7.5e-9 m) round apart: measured, a slip of 5e-4 m
            # differed by 8.8e-9 m, a heading error of 0.12 deg by 2.3e-6 of itself, a drift of
            # 2e-5 m/s by 5e-11 m/s; the landing press the test guards against moved power 3.6 %.
            np.testing.assert_allclose(out[key][stepped], out[key][flat], rtol=1e-5, atol=3e-8, err_msg=key)
        (row,) = fold.records({k: v[stepped] for k, v in out.items()}, [90.0], designs[stepped], "mujoco_c")
        assert row["crossed"] is None and row["obstacle_reached_s"] is None  # not reached
        (row,) = fold.records({k: v[flat] for k, v in out.items()}, [90.0], designs[flat], "mujoco_c")
        assert row["crossed"] is True  # a flat wall: three cups kept, no fall


def test_mjx_warns_of_a_claw_it_cannot_hold(capsys):
    """README: MJX-JAX lets a claw held by a few newtons (8 N on bark) float off where MuJoCo C holds it."""
    claw = Design.baseline().replace(effector="claw", surface="tree_bark")
    cli.warn_weak_hold(claw, "mjx")
    assert one_line(capsys).startswith("warning: a claw on tree_bark holds 8 N")
    cli.warn_weak_hold(claw, "mujoco_c")
    cli.warn_weak_hold(Design.baseline(), "mjx")
    cli.warn_weak_hold(Design.baseline().replace(effector="magnet", surface="painted_steel"), "mjx")  # 79 N
    assert capsys.readouterr().err == ""


def test_help_and_input_errors_start_no_jax():
    """What makes them answer at once: JAX (seconds to import) is not imported before a command runs."""
    code = """if True:
        import sys
        from wallbot_mjx import cli
        for argv in (["--help"], ["simulate", "--help"], ["simulate", "--set", "bogus=1"],
                     ["simulate", "--inclination", "200"], ["export", "--duration", "-1"],
                     ["replay", "x", "--inclination", "300"], ["calibrate", "--help"]):
            try:
                cli.main(argv)
            except SystemExit:
                pass
        print(sorted(m for m in ("jax", "mujoco.mjx", "matplotlib") if m in sys.modules))
    """
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert run.stdout.strip().splitlines()[-1] == "[]", run.stderr
    assert cli.DESCRIPTION.split(":")[0] in " ".join(run.stdout.split())
    errors = [line for line in run.stderr.splitlines() if "error" in line]
    assert len(errors) == 4 and all(line.startswith("wallbot ") for line in errors), run.stderr


def test_replay_refuses_an_angle_simulate_refuses_and_a_folder_that_is_not_an_export(capsys, tmp_path):
    with pytest.raises(SystemExit):
        cli.main(["replay", str(BASELINE_FOLDER), "--inclination", "300"])
    assert "outside [0, 180]" in one_line(capsys)
    assert cli.main(["replay", str(tmp_path)]) == 2
    assert "not an export folder" in one_line(capsys)


@pytest.mark.parametrize(
    "name, edit, says",
    [
        ("gait.csv", lambda text: text[: len(text) // 2], "gait.csv: "),  # cut mid-row
        ("gait.csv", lambda text: text.replace(text.splitlines()[1].split(",")[1], "nan", 1), "finite numbers"),
        ("robot.xml", lambda text: "<mujoco", "scene.xml: XML Error"),  # the scene includes it
    ],
)
def test_replay_of_a_damaged_export_is_one_line_naming_the_file(capsys, tmp_path, name, edit, says):
    folder = shutil.copytree(BASELINE_FOLDER, tmp_path / "damaged")
    (folder / name).write_text(edit((folder / name).read_text()))
    assert cli.main(["replay", str(folder)]) == 2
    assert says in one_line(capsys)


@pytest.mark.parametrize(
    "argv, says",
    [
        (["simulate"], "is a file; give a folder"),
        (["export"], "is a file; give a folder"),
        (["sweep", "sweeps/quick.toml"], "is a file; give a folder"),
        (["search", "sweeps/quick.toml"], "is a file; give a folder"),
        (["calibrate", "measured", "--fit", "friction"], "is a file; give a folder"),
        (["replay", str(BASELINE_FOLDER)], "is a folder; give a file name"),
        (["render", str(BASELINE_FOLDER)], "is a folder; give a file name"),
    ],
)
def test_an_out_of_the_wrong_kind_is_refused_before_anything_runs(argv, says, capsys, tmp_path):
    """simulate used to run its climbs and then fail to write them (FileExistsError) into a file."""
    target = tmp_path / "taken"
    if "file;" in says:
        target.write_text("")
    else:
        target.mkdir()
    with pytest.raises(SystemExit):
        cli.main([*argv, "--out", str(target)])
    assert says in one_line(capsys)


@pytest.mark.parametrize("command", sorted(set(cli.COMMANDS) - {"bench"}))
def test_every_option_has_its_own_help(command):
    (sub,) = [a for a in cli.parser(command)._actions if a.choices and command in a.choices]
    options = [a for a in sub.choices[command]._actions if a.option_strings and a.dest != "help"]
    texts = [a.help for a in options]
    assert all(texts) and len(set(texts)) == len(texts), [a.dest for a in options]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["bench", "--engine", "mujoco_c", "--solver", "cg"], "the MuJoCo C engine runs the export's solver"),
        (["bench", "--engine", "mjx", "--iterations", "-3"], "--iterations: must be > 0"),
        (["bench", "--engine", "mjx", "--c-engine", "--c-batch", "0"], "--c-engine needs at least 1"),
        (["explore", "results/none", "--serve", "--port", "70000"], "--port: must be in [0, 65535]"),
        (["simulate", "--set", "stride_m=0.05", "--turn", "3"], "--turn turns in place"),
        (["report", "results/none", "--engine", "mjx"], "only with --robust"),
        (["report", "results/none"], "no designs.csv; not a results folder"),
        (["sweep", "sweeps/quick.toml", "--processes", "0"], "processes: must be >= 1"),
        (["search", "sweeps/quick.toml", "--learning-rate", "inf"], "learning_rate: must be a finite number > 0"),
    ],
)
def test_an_option_the_command_would_ignore_is_refused(argv, message, capsys):
    """Each was run as if it were not given (or ran on with it: an infinite learning rate, a folder
    that is none); now one line and status 2, before anything runs."""
    assert cli.main(argv) == 2
    assert message in capsys.readouterr().err
