"""`wallbot calibrate` (study/calibrate.py) against a synthetic truth, the measured-data format, the
overlay over the data file, and the sweep that runs on it.

The truth: the baseline simulated on MuJoCo C with a hidden value of an estimate drawn at random
(seeded) inside the data file's range, sampled at 50 Hz with Gaussian noise of a stated size;
the fit starts from the data file's value. benchmarks/calibration.py runs the same at scale (20
draws of three estimates at two inclinations, a held-out third); this is its small version.
"""

import json
import math

import numpy as np
import pytest
import tomllib
from mujoco import sysid

from wallbot_mjx import cli, engines
from wallbot_mjx.export import calibration
from wallbot_mjx.robot import components, spec
from wallbot_mjx.robot.design import Design, Params
from wallbot_mjx.study import calibrate, calibration_options, tables
from wallbot_mjx.study import config as sweep_config

needs_toolbox = pytest.mark.skipif(
    not hasattr(sysid, "optimize"), reason="mujoco.sysid's needs are not installed (pip install -e '.[calibrate]')"
)
BASE = Design.baseline()
NOISE = (5e-4, 0.05)  # a string potentiometer's 0.5 mm and a hall current sensor's 0.05 A, one sample
DURATION_S = 4.0  # one gait cycle: each leg's move, and the sag after it
FAST = ["--jitter-runs", "4", "--max-iters", "8"]  # the suite's budget; the benchmark runs the defaults
ENGINE = engines.get("mujoco_c")


@pytest.fixture
def data_file():
    """The data file as shipped, restored afterwards: an overlay changes it for the process."""
    yield components.catalogue()
    components.reset()


def stiffness_truth(seed: int = 28) -> float:
    """A hidden full-torque error drawn uniformly inside the MG996R's range (seeded, not chosen)."""
    low, high = components.bounds("servo", "mg996r", "full_torque_error_deg")
    return float(np.random.default_rng(seed).uniform(low, high))


def measured_run(design: Design, truth: float, inclination_deg: float, tmp_path):
    """A synthetic bench folder: one climb of `design` with the hidden stiffness `truth`."""
    measured, metrics = calibrate.synthesize(
        design,
        {"full_torque_error_deg": truth},
        [("wall", inclination_deg, 0.0)],
        DURATION_S,
        NOISE,
        np.random.default_rng(1),
        ENGINE,
    )
    return calibrate.write_measured(tmp_path / "bench", measured), metrics


# --- the format and the overlay (no simulation) --------------------------------------------------


def test_measured_runs_read_back_as_written(tmp_path):
    t = np.linspace(0.0, 2.0, 101)
    run = calibrate.Run("wall45", 45.0, 90.0, t, 0.004 * t, 3.0 + 0 * t, (calibrate.Event(1.5, "rear_left", "slip"),))
    calibrate.write_measured(tmp_path, calibrate.Measured((run,), 5e-4, 0.05, 0.004))
    back = calibrate.read_measured(tmp_path)
    assert back.travel_noise_m == 5e-4 and back.current_noise_a == 0.05 and back.slip_seen_m == 0.004
    (got,) = back.runs
    assert got.name == "wall45" and got.inclination_deg == 45.0 and got.heading_deg == 90.0 and got.events == run.events
    for key in ("time_s", "travel_m", "current_a"):  # CSV cells are exact: the numbers read back
        np.testing.assert_array_equal(getattr(got, key), getattr(run, key))


@pytest.mark.parametrize(
    "edit, named",
    [
        (lambda d: d / calibrate.RUNS_TOML, "runs.toml"),  # removed
        (lambda d: d / calibrate.RUNS_TOML, "travel_noise_m"),
        (lambda d: d / calibrate.RUNS_TOML, "wingspan"),
        (lambda d: d / calibrate.RUNS_TOML, "cup"),
        (lambda d: d / "wall90.csv", "time_s"),
        (lambda d: d / "wall90.csv", "longer than a run may last"),
        (lambda d: d / "wall90.csv", "line 52 has 2 cells, the header 3"),  # the last line cut short
    ],
)
def test_a_bad_measured_folder_is_a_one_line_error_naming_it(tmp_path, edit, named):
    t = np.linspace(0.0, 2.0, 51)
    calibrate.write_measured(tmp_path, calibrate.Measured((calibrate.Run("wall90", 90.0, 0.0, t, t, t),), 5e-4, 0.05))
    path = edit(tmp_path)
    text = path.read_text()
    if named == "runs.toml":
        path.unlink()
    elif named == "travel_noise_m":
        path.write_text(text.replace("travel_noise_m = 0.0005", "travel_noise_m = 0"))
    elif named == "wingspan":
        path.write_text("wingspan = 1\n" + text)
    elif named == "cup":
        path.write_text(text + '[[run.event]]\ntime_s = 1.0\ncup = "middle"\nkind = "slip"\n')
    elif named == "time_s":
        lines = text.splitlines()
        path.write_text("\n".join(lines[:3] + [lines[2]] + lines[3:]) + "\n")  # a time repeated
    elif named.startswith("line"):
        path.write_text(text.rstrip("\n").rsplit(",", 1)[0] + "\n")
    else:
        path.write_text(text + "5000.0,1.0,1.0\n")  # a sample after an hour and more
    with pytest.raises(ValueError) as err:
        calibrate.read_measured(tmp_path)
    assert "\n" not in str(err.value) and named in str(err.value)


def test_a_run_sampled_too_sparsely_to_compare_is_a_one_line_error():
    """Samples at 0, 0.6 and 20 s leave one bin from 0.5 s on (an empty bin joins the last; the
    last sample closes the range): no travel to compare. It used to end in an IndexError."""
    t = np.array([0.0, 0.6, 20.0])
    run = calibrate.Run("sparse", 90.0, 0.0, t, 0.001 * t, 3.0 + 0 * t)
    with pytest.raises(ValueError, match=r"^run sparse: too few samples .* every 0.25 s$"):
        calibrate.run_bins(run, calibrate.Measured((run,), 5e-4, 0.05), 20.0, 0.25)


def test_an_overlay_replaces_the_entries_every_engine_reads(data_file):
    before = Params.from_designs(BASE)
    overlay = {"servos": {"mg996r": {"full_torque_error_deg": 4.0}}, "surfaces": {"painted_wall": {"friction": 0.7}}}
    components.apply_overlay(overlay, "cal.toml")
    after = Params.from_designs(BASE)
    stall = components.spec("servo", "mg996r")["stall_torque_nm"]
    assert float(after.servo_kp_nm_rad) == pytest.approx(stall / math.radians(4.0), rel=1e-6)  # float32 Params
    assert float(after.friction) == pytest.approx(0.7, rel=1e-6) and float(before.friction) == pytest.approx(0.6)
    assert tables.calibration_stamp()["calibration"][0]["overlay"] == overlay
    # a fit at its bound, rescaled from the lip gap to Ra, can round a float off the range: accepted
    low, high = components.bounds("surface", "painted_wall", "ra_um")
    for ra_um in (math.nextafter(low, 0.0), math.nextafter(high, math.inf)):
        components.apply_overlay({"surfaces": {"painted_wall": {"ra_um": ra_um}}}, "cal.toml")
    with pytest.raises(ValueError, match="outside its range"):  # beyond rounding: refused
        components.apply_overlay({"surfaces": {"painted_wall": {"ra_um": high * 1.001}}}, "cal.toml")
    for bad, named in (
        (({"servos": {"mg99": {"mass_kg": 1.0}}}), "mg99"),
        (({"servos": {"mg996r": {"wingspan": 1.0}}}), "wingspan"),
        (({"servos": {"mg996r": {"mass_kg": "heavy"}}}), "mass_kg"),
        (({"servos": {"mg996r": {"full_torque_error_deg": -5.0}}}), r"-5 is outside its range \[3, 12\]"),
        (({"servos": {"mg996r": {"stall_torque_nm": float("nan")}}}), "must be a finite number"),
        (({"servos": {"mg996r": {"mass_kg": 0.0}}}), "must be > 0 as the data file's"),
    ):
        with pytest.raises(ValueError, match=named):
            components.apply_overlay(bad, "cal.toml")


@needs_toolbox
def test_the_modifiers_write_into_the_mjspec_what_the_engines_build():
    """A candidate's numbers reach MuJoCo two ways: the sysid Parameter's modifier writes them into
    the run's MjSpec, the engines build the candidate design (its own data-file entries). Compiled
    by MuJoCo, both give the same actuator gains and pair friction (float32 Params: 1e-6)."""
    names = ["full_torque_error_deg", "friction"]
    values = np.array([[8.5, 0.52]])
    params = calibrate.parameters(BASE, names)
    params.update_from_vector(values[0])
    modified = sysid.apply_param_modifiers(params, spec.mujoco_c_spec(BASE, 90.0))
    with calibrate.candidates(BASE, names, values) as (design,):
        built = spec.mujoco_c_spec(design, 90.0).compile()
    for field in ("actuator_gainprm", "actuator_biasprm", "pair_friction"):
        np.testing.assert_allclose(getattr(modified, field), getattr(built, field), rtol=1e-6, atol=1e-9)
    assert not np.allclose(modified.actuator_gainprm, spec.mujoco_c_spec(BASE, 90.0).compile().actuator_gainprm)


def test_the_command_offers_the_estimates_the_fit_knows():
    """`wallbot calibrate --help` reads calibration_options, which imports nothing heavy."""
    assert calibration_options.ESTIMATES == tuple(calibrate.KNOBS)
    assert calibrate.FitOptions().max_iters == calibration_options.MAX_ITERS


def test_each_estimate_has_a_range_around_its_value_in_the_data_file():
    for name, knob in calibrate.KNOBS.items():
        for entry in components.choices(knob.field):
            if knob.key not in components.spec(knob.field, entry):
                continue
            low, high = components.bounds(knob.field, entry, knob.key)
            assert low < components.spec(knob.field, entry)[knob.key] < high, (name, entry)


# --- against a synthetic truth ---------------------------------------------------------------------


@needs_toolbox
def test_calibrate_recovers_a_hidden_stiffness_within_its_interval(tmp_path):
    """One climb at 45 deg (where the robot stays on the wall over the whole range), the stiffness
    alone: the 95 % interval holds the hidden value, which the data file's estimate (6 deg) is far
    from, and the verdict is that the fit reproduces the run."""
    truth = stiffness_truth()
    bench, metrics = measured_run(BASE, truth, 45.0, tmp_path)
    assert not metrics["fell"][0] and not metrics["peeled"][0]
    out = tmp_path / "cal"
    assert cli.main(["calibrate", str(bench), "--fit", "full_torque_error_deg", "--out", str(out), *FAST]) == 0
    written = tomllib.loads((out / "calibration.toml").read_text())
    fit = written["fit"]["full_torque_error_deg"]
    low, high = fit["interval_95"]
    assert fit["identified"] and low <= truth <= high, (truth, fit)
    assert not low <= fit["nominal"] <= high  # the run moved the estimate off the data file's value
    assert written["calibration"]["reproduces"]
    assert written["overlay"]["servos"]["mg996r"]["full_torque_error_deg"] == fit["value"]
    assert "Findings" in (out / "report.html").read_text()
    # a climb at each angle not measured (a 4 s run measures no gait cycle: values nan, no interval)
    predicted = [p["inclination_deg"] for p in written["predicted"]]
    assert predicted == [a for a in calibrate.CANDIDATE_INCLINATIONS_DEG if a != 45.0]


@needs_toolbox
def test_a_run_no_estimate_explains_gets_a_verdict_not_a_fit(tmp_path):
    """The bench robot strides 60 mm a cycle where the design says 40: no stiffness in its range
    makes the baseline climb that fast, and the calibration says so instead of fitting (exit 1,
    no overlay)."""
    bench, _ = measured_run(BASE.replace(stride_m=0.06), 6.0, 45.0, tmp_path)
    out = tmp_path / "cal"
    # No restarts and the least budget (the suite's): 2 iterations leave it at 26x the noise, 8 at 13x
    # (measured); benchmarks/calibration.py runs restarts.
    assert (
        cli.main(
            [
                "calibrate",
                str(bench),
                "--fit",
                "full_torque_error_deg",
                "--out",
                str(out),
                "--jitter-runs",
                "2",
                "--max-iters",
                "2",
                "--restarts",
                "0",
            ]
        )
        == 1
    )
    written = tomllib.loads((out / "calibration.toml").read_text())
    assert not written["calibration"]["reproduces"] and "overlay" not in written
    assert written["calibration"]["findings"][0].startswith("the model cannot reproduce run wall: residual")


# --- a sweep on the calibrated numbers ----------------------------------------------------------------

SMALL = {
    "name": "calibrated",
    "samples": 4,
    "sampler": "sobol",
    "inclinations_deg": [90],
    "duration_s": 8.0,
    "chunk_size": 4,
    "design": {"stride_m": [0.03, 0.06], "servo": ["mg996r", "ds3218"]},
}


def test_a_sweep_runs_on_a_calibration_records_it_and_shows_the_front_it_moves(tmp_path, data_file):
    """A calibration file's overlay (softer MG996R servos) runs the sweep on its numbers; the
    manifest and config.json record it, so the plain sweep's folder refuses it; front_shift of the
    plain folder on the calibrated numbers finds the calibrated sweep's front."""
    path = tmp_path / "small.toml"
    path.write_text(
        "\n".join(f"{k} = {json.dumps(v)}" for k, v in SMALL.items() if k != "design")
        + "\n[design]\n"
        + "\n".join(f"{k} = {json.dumps(v)}" for k, v in SMALL["design"].items())
        + "\n"
    )
    plain, calibrated = tmp_path / "plain", tmp_path / "calibrated"
    assert cli.main(["sweep", str(path), "--out", str(plain), "--engine", "mujoco_c"]) == 0
    overlay = tmp_path / "calibration.toml"
    overlay.write_text("[overlay.servos.mg996r]\nfull_torque_error_deg = 8.0\n")
    assert (
        cli.main(["sweep", str(path), "--out", str(calibrated), "--engine", "mujoco_c", "--calibration", str(overlay)])
        == 0
    )
    manifest = json.loads((calibrated / "manifest.json").read_text())
    assert manifest["calibration"][0]["overlay"] == {"servos": {"mg996r": {"full_torque_error_deg": 8.0}}}
    assert "calibration" not in json.loads((plain / "manifest.json").read_text())
    # The calibration stays in force in this process: the plain sweep's folder refuses the run.
    assert cli.main(["sweep", str(path), "--out", str(plain), "--engine", "mujoco_c"]) == 2
    shift = calibrate.front_shift(plain, sweep_config.of_folder(plain), ENGINE)
    front = {int(r["design_id"]) for r in tables.read_csv(calibrated / "pareto.csv")}
    assert set(shift.stay) | set(shift.join) == front
    old = {int(r["design_id"]) for r in tables.read_csv(plain / "pareto.csv")}
    assert set(shift.stay) | set(shift.leave) == old
    rows = {int(r["design_id"]): tables.typed(r) for r in tables.read_csv(calibrated / "designs.csv")}
    soft = [d for d in shift.table if d["servo"] == "mg996r"]
    # The same engine on the same numbers: equal to the CSV's digits (None where the run fell).
    assert soft and all(
        rows[d["design_id"]]["climb_speed_m_s"] == pytest.approx(d["climb_speed_m_s"], nan_ok=True) for d in soft
    )


# --- what the data can and cannot tell (no simulation) -------------------------------------------


def linear_fit(jac: np.ndarray, rng: np.random.Generator):
    """A linear model y = J x + noise fitted by scipy's curve_fit (the reference): its estimate,
    its covariance, and the residual variance per degree of freedom."""
    from scipy.optimize import curve_fit

    truth = np.array([1.0, -0.5])
    y = jac @ truth + rng.normal(0.0, 1.0, len(jac))
    x, cov = curve_fit(lambda j, *p: j @ np.array(p), jac, y, p0=np.zeros(2))
    res = y - jac @ x
    return x, cov, float(res @ res) / (len(y) - 2)


def test_the_covariance_is_the_least_squares_one_and_names_what_the_runs_cannot_separate():
    """posterior(), given ranges far wider than the data's spread, is scipy curve_fit's covariance
    of a linear model; where two estimates move the signal the same way (stiffness and friction
    from speed alone: nearly collinear columns) their correlation exceeds CORRELATED, the findings
    say the runs cannot separate them and name a bench test for each estimate they leave open."""
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 1.0, 200)
    wide = np.array([-1e6, -1e6]), np.array([1e6, 1e6])  # a prior variance of 3e11
    for columns in (np.stack([t, 1.0 - t], 1), np.stack([t, 1.02 * t + 0.01], 1)):
        _, reference, s2 = linear_fit(columns, rng)
        # the prior moves the covariance by its variance ratio, < 1e-9 (collinear: 225 / 3e11): 1e-6
        np.testing.assert_allclose(calibrate.posterior(columns.T @ columns, s2, *wide), reference, rtol=1e-6)
    correlation = calibrate._correlation(reference)
    assert abs(correlation[0, 1]) > calibrate.CORRELATED
    cov = calibrate.posterior(columns.T @ columns, s2, np.array([3.0, 0.45]), np.array([12.0, 0.85]))
    open_ = ~calibrate.pinned(cov, np.array([3.0, 0.45]), np.array([12.0, 0.85]))
    estimates = tuple(
        calibrate.Estimate(n, "", 0.0, 0.0, np.inf, lo, hi, not o)
        for n, lo, hi, o in zip(("full_torque_error_deg", "friction"), (3.0, 0.45), (12.0, 0.85), open_)
    )
    findings = calibrate._findings(estimates, correlation, (calibrate.RunFit("wall", 1.0, 1.0, ()),), (), (), True)
    assert any("cannot separate full_torque_error_deg from friction" in f for f in findings)
    assert open_.any() and all(
        any(f"{e.name} is not pinned down" in f and calibrate.KNOBS[e.name].measure in f for f in findings)
        for e, o in zip(estimates, open_)
        if o
    )


def test_a_prediction_carries_the_covariance_through_the_gentler_slope_and_adds_the_jitter():
    """predict() on climbs whose metrics are linear in two estimates (no simulation): the 95 %
    half-width is the closed form 1.96 sqrt(g' C g + jitter variance); a slope that is steeper back
    than ahead (a cliff on that side) takes the gentler one; a climb where a step makes the robot
    fall has no interval, and the TOML writes a NaN as nan, not as a number."""
    x, ahead, back = np.array([6.0, 0.6]), np.array([0.9, 0.04]), np.array([-0.9, -0.04])
    cov = np.array([[0.04, -0.001], [-0.001, 1e-4]])
    slope = {"climb_speed_m_s": np.array([-4e-4, 2e-3]), "mean_power_w": np.array([0.5, -3.0])}
    jitter = np.array([-1.0, 1.0, -1.0, 1.0])  # replicas about the fit, variance 4/3 (ddof 1) of the scale
    scale = {"climb_speed_m_s": 1e-5, "mean_power_w": 0.01}
    columns = np.vstack([x, x + np.diag(ahead), x + np.diag(back), np.tile(x, (4, 1))])
    metrics = {}
    for m, g in slope.items():
        value = 1.0 + (columns - x) @ g
        value[3] += 10 * g[0] * back[0]  # run 1 steeper back along estimate 0: the gentler (ahead) slope is kept
        value[5:] += scale[m] * jitter
        metrics[m] = np.stack([value, value], 1)  # (C, R): two climbs
    fell = np.zeros((len(columns), 2))
    fell[2, 1] = 1.0  # the second climb falls a step ahead of estimate 1
    metrics |= {"fell": fell, "peeled": np.zeros_like(fell)}
    extra = calibrate.Extra(
        tuple(calibrate.Run(f"extra_{a}", a, 0.0, np.zeros(1), np.zeros(1), np.zeros(1)) for a in (60.0, 135.0)),
        ahead,
        back,
        calibrate.Outcome(None, None, None, metrics),
    )
    first, second = calibrate.predict(extra, cov)
    for k, (m, g) in enumerate(slope.items()):
        expected = 1.96 * np.sqrt(g @ cov @ g + np.var(scale[m] * jitter, ddof=1))
        assert first.value[k] == pytest.approx(1.0) and first.half_width[k] == pytest.approx(expected, rel=1e-9)
    assert first.climbs and not second.climbs and np.isinf(second.half_width).all()
    assert calibration._number(float("nan")) == "nan"


def test_an_export_and_a_report_of_a_calibrated_folder_run_on_its_numbers(tmp_path, data_file):
    """A calibrated sweep's front exports on the folder's numbers, whatever this process applied:
    the prediction is the sweep's row, metrics.json records the overlay and the replay runs on it;
    the report names it; a --calibration beside --pareto is refused."""
    path = tmp_path / "small.toml"
    path.write_text(
        "\n".join(f"{k} = {json.dumps(SMALL[k])}" for k in ("name", "sampler", "duration_s", "chunk_size"))
        + '\nsamples = 2\ninclinations_deg = [45]\n[design]\nservo = "mg996r"\nstride_m = [0.03, 0.06]\n'
        + "[constraints]\nshear_margin_at_least = 0.0\nrms_torque_ratio_at_most = 10.0\n"  # a front to export
    )
    overlay = tmp_path / "calibration.toml"
    overlay.write_text("[overlay.servos.mg996r]\nfull_torque_error_deg = 5.0\n")
    folder = tmp_path / "calibrated"
    sweep = ["sweep", str(path), "--out", str(folder), "--engine", "mujoco_c", "--calibration", str(overlay)]
    assert cli.main(sweep) == 0
    components.reset()  # a new process: the data file as shipped
    front = tables.read_csv(folder / "pareto.csv")
    assert front, "the calibrated sweep's front is empty"
    export = tmp_path / "export"
    pareto = ["export", "--pareto", str(folder / "pareto.csv"), "--row", "0", "--duration", "8", "--inclination", "45"]
    pareto += ["--out", str(export)]
    assert cli.main([*pareto, "--calibration", str(overlay)]) == 2
    assert cli.main(pareto) == 0
    predicted = json.loads((export / "metrics.json").read_text())[0]
    assert predicted["calibration"][0]["overlay"] == {"servos": {"mg996r": {"full_torque_error_deg": 5.0}}}
    row = next(r for r in tables.read_csv(folder / "results.csv") if r["design_id"] == front[0]["design_id"])
    # The overlay moves this climb's speed by 19 % (the same export on the shipped numbers, measured);
    # on the folder's numbers the export matched the sweep's row to 1e-8 here. 1e-3 leaves room for
    # another CPU's float32 gait tables in another batch shape and still tells the two apart.
    assert predicted["climb_speed_m_s"] == pytest.approx(float(row["climb_speed_m_s"]), rel=1e-3)
    components.reset()
    from wallbot_mjx.export import replay

    assert replay.load(export).calibration == predicted["calibration"]
    replay.replay_folder(export)
    assert components.catalogue()["servos"]["mg996r"]["full_torque_error_deg"] == 5.0
    components.reset()
    assert cli.main(["report", str(folder), "--export", str(export)]) == 0
    text = (folder / "report.md").read_text()
    assert f"Run on the calibrated numbers of `{overlay}`" in text
    assert "Export folder" in text  # the export holds the reported design: its replay check is shown
