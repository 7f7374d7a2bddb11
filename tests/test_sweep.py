"""Sweeps: files, flags, one batch shape, resume after a kill; and real MJX batches.

The file and resume tests use `fake_evaluate`, a fast function with simulate_batch's
signature whose numbers follow the design the way the physics does; the tests after the
"real MJX" line run the real rollout, briefly (each batch shape is one jit compile).
"""

import dataclasses
import functools
import gzip
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from helpers import FAKE, NAN_ABOVE_A1_M, fake_evaluate, final_files
from wallbot_mjx import engines
from wallbot_mjx.engines.fold import METRICS, RunConfig
from wallbot_mjx.engines.mjx import simulate, simulate_batch
from wallbot_mjx.robot.design import Design
from wallbot_mjx.study import config, pareto, sweep, tables


@pytest.fixture(scope="module")
def fake_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("fake")
    calls = []
    table = sweep.run_sweep(FAKE, out, evaluate=functools.partial(fake_evaluate, calls=calls))
    return out, table, calls


def test_one_shape_padding_dropped(fake_run):
    out, table, calls = fake_run
    assert [len(c) for c in calls] == [16, 16, 16]  # 40 designs: the last chunk padded
    rows = tables.read_csv(out / "results.csv")
    assert len(rows) == 40 * 3 and list(rows[0]) == list(tables.RESULT_COLUMNS)
    assert [int(r["design_id"]) for r in rows] == [i for i in range(40) for _ in range(3)]
    assert sorted(p.name for p in (out / "chunks").glob("*.csv")) == [f"chunk_0000{k}.csv" for k in range(3)]


def test_rows_flagged_and_baseline_first(fake_run):
    out, table, _ = fake_run
    designs = tables.read_csv(out / "designs.csv")
    assert len(designs) == 40 and list(designs[0]) == list(tables.DESIGN_COLUMNS)
    assert {k: tables.typed(designs[0])[k] for k in Design.baseline().to_dict()} == Design.baseline().to_dict()
    invalid = [d for d in table if d["link_wall_m"] * 2 >= d["link_width_m"]]
    assert invalid and all(
        not d["feasible"] and d["reason"].startswith("invalid design: link_wall_m") and d["climb_speed_m_s"] is None
        for d in invalid
    )
    diverged = [d for d in table if d["a1_m"] > NAN_ABOVE_A1_M and d not in invalid]
    assert diverged and all(
        not d["finite"] and not d["feasible"] and "not finite at 0, 45, 90 deg" in d["reason"] for d in diverged
    )
    unmeasured = [d for d in table if d["finite"] and d["measured_s"] == 0]
    assert unmeasured and all("not measured at 0, 45, 90 deg" in d["reason"] for d in unmeasured)
    slipped = [d for d in table if d["finite"] and not d["feasible"] and d not in unmeasured]
    assert slipped and all("at 90 deg" in d["reason"] for d in slipped)
    feasible = [d for d in table if d["feasible"]]
    assert feasible and all(d["pareto_rank"] >= 0 for d in feasible)


def test_pareto_csv_is_the_front_fastest_first(fake_run):
    out, table, _ = fake_run
    front = [tables.typed(r) for r in tables.read_csv(out / "pareto.csv")]
    assert len(front) >= 2 and all(d["pareto_rank"] == 0 and d["feasible"] for d in front)
    assert front == pareto.front(table)
    speeds = [d["climb_speed_m_s"] for d in front]
    assert speeds == sorted(speeds, reverse=True)


def test_a_gzipped_table_reads_back_as_written(fake_run):
    out, _, _ = fake_run
    (out / "designs.csv.gz").write_bytes(gzip.compress((out / "designs.csv").read_bytes()))
    assert tables.read_csv(out / "designs.csv.gz") == tables.read_csv(out / "designs.csv")
    (out / "designs.csv.gz").unlink()  # the module's other tests compare the folder's files


def test_manifest_and_plots(fake_run):
    import json

    out, _, _ = fake_run
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["config"] == FAKE.to_dict() and manifest["seed"] == 0
    assert {"jax", "mujoco", "mujoco-mjx", "numpy", "scipy"} <= set(manifest["packages"])
    assert manifest["device"].startswith("cpu") and "git_commit" in manifest
    assert manifest["timings"]["designs_computed"] == 40 and manifest["timings"]["designs_per_s"] > 0
    # every chunk's record: its rows and the SHA-256 of its file (hashlib's, of the bytes on disk)
    for k, n_designs in enumerate((16, 16, 8)):
        record = manifest["chunks"][f"chunk_0000{k}.csv"]
        data = (out / "chunks" / f"chunk_0000{k}.csv").read_bytes()
        assert record["rows"] == n_designs * 3 == data.count(b"\n") - 1
        assert record["sha256"] == hashlib.sha256(data).hexdigest() and record["attempts"] == [record["node"]]
    assert manifest["timings"]["retries"] == 0 and manifest["timings"]["chunks_damaged"] == []
    pngs = sorted(p.name for p in (out / "plots").iterdir())
    assert pngs == [
        "pareto.png",
        "power_by_parameter.png",
        "power_vs_angle.png",
        "speed_by_parameter.png",
        "speed_vs_angle.png",
    ]
    assert all((out / "plots" / p).read_bytes()[:4] == b"\x89PNG" for p in pngs)


KILLED_RUN = """
import functools, sys
sys.path.insert(0, {tests!r})
from helpers import FAKE, fake_evaluate
from wallbot_mjx.study import sweep
sweep.run_sweep(FAKE, {out!r}, evaluate=functools.partial(fake_evaluate, delay_s=2.0))
"""


def test_resume_after_kill_gives_identical_files(fake_run, tmp_path):
    reference, _, reference_calls = fake_run
    out = tmp_path / "killed"
    script = KILLED_RUN.format(tests=str(Path(__file__).parent), out=str(out))
    child = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.DEVNULL)
    first = out / "chunks" / "chunk_00000.csv"
    deadline = time.monotonic() + 120
    while not first.exists() and child.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    os.kill(child.pid, signal.SIGKILL)  # mid-way through the second chunk's 2 s
    child.wait()
    finished = sorted(p.name for p in (out / "chunks").glob("*.csv"))
    assert 1 <= len(finished) < 3, finished
    assert not (out / "results.csv").exists()
    (out / "chunks" / "chunk_00002.csv.tmp").write_text("half a chunk")  # killed mid-write

    calls = []
    sweep.run_sweep(FAKE, out, evaluate=functools.partial(fake_evaluate, calls=calls))
    assert calls == reference_calls[len(finished) :]  # finished chunks are not computed again
    assert not list((out / "chunks").glob("*.tmp"))
    assert final_files(out) == final_files(reference)


def _cut_short(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])  # mid-row, as a disk filled up or a copy stopped


def _edited(path: Path) -> None:
    rows = tables.read_csv(path)
    rows[4]["climb_speed_m_s"] = str(float(rows[4]["climb_speed_m_s"]) * 1.01)  # a plausible number
    path.write_text(tables.to_csv(rows, tables.RESULT_COLUMNS))


def _other_columns(path: Path) -> None:
    path.write_text(tables.to_csv(tables.read_csv(path), [c for c in tables.RESULT_COLUMNS if c != "mean_power_w"]))


def _cut_short_without_record(path: Path) -> None:
    sweep.record_path(path).unlink()
    _cut_short(path)


def _not_a_number_without_record(path: Path) -> None:
    sweep.record_path(path).unlink()
    path.write_text(path.read_text().replace(",True,", ",yes,", 1).replace(",0.0,", ",zero,", 1))


@pytest.mark.parametrize(
    "damage, why",
    [
        (_cut_short, "whole rows of 48"),
        (_edited, "SHA-256"),
        (_other_columns, "columns are not this sweep's"),
        (_cut_short_without_record, "whole rows of 48"),
        (_not_a_number_without_record, "not a number"),
        (lambda path: path.write_bytes(b""), "not a CSV file"),
    ],
)
def test_a_damaged_chunk_is_simulated_again(fake_run, tmp_path, damage, why):
    """A chunk file damaged on disk is found on resume against its record (or, without one, the
    sweep's shape), named in a warning and simulated again: the folder ends as the undisturbed run's."""
    reference, _, reference_calls = fake_run
    out = tmp_path / "damaged"
    shutil.copytree(reference, out)
    damage(out / "chunks" / "chunk_00001.csv")
    calls = []
    with pytest.warns(sweep.DamagedChunkWarning, match=rf"chunk_00001\.csv: .*{why}.*simulating it again"):
        sweep.run_sweep(FAKE, out, evaluate=functools.partial(fake_evaluate, calls=calls))
    assert calls == reference_calls[1:2]  # that chunk only
    assert final_files(out) == final_files(reference)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["timings"]["chunks_damaged"] == ["chunk_00001.csv"]
    assert manifest["chunks"] == json.loads((reference / "manifest.json").read_text())["chunks"] | {
        "chunk_00001.csv": manifest["chunks"]["chunk_00001.csv"]
    }


def test_a_sound_chunk_without_a_record_is_kept(fake_run, tmp_path):
    """A chunk file whose record is gone (a run killed between the two, or a folder of an older
    version) is checked by shape, kept and given a record with its hash; nothing is simulated."""
    reference, _, _ = fake_run
    out = tmp_path / "unrecorded"
    shutil.copytree(reference, out)
    sweep.record_path(out / "chunks" / "chunk_00001.csv").unlink()
    calls = []
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sweep.run_sweep(FAKE, out, evaluate=functools.partial(fake_evaluate, calls=calls))
    assert calls == [] and final_files(out) == final_files(reference)
    record = json.loads((out / "manifest.json").read_text())["chunks"]["chunk_00001.csv"]
    assert record["node"] is None and record["rows"] == 48
    assert record["sha256"] == hashlib.sha256((out / "chunks" / "chunk_00001.csv").read_bytes()).hexdigest()


def test_a_folder_of_another_config_is_refused(fake_run):
    out, _, _ = fake_run
    before = final_files(out)
    with pytest.raises(ValueError, match="holds a sweep of another config"):
        sweep.run_sweep(dataclasses.replace(FAKE, seed=1), out, evaluate=fake_evaluate)
    assert final_files(out) == before


def test_cli_runs_a_sweep_and_prints_the_best(tmp_path, monkeypatch, capsys):
    from wallbot_mjx import cli

    path = tmp_path / "s.toml"
    path.write_text(
        'name = "cli"\nsamples = 6\nsampler = "lhs"\ninclinations_deg = [0, 90]\nduration_s = 8.0\n'
        "[design]\ncup_diameter_m = [0.03, 0.05]\nstride_m = [0.02, 0.06]\n"
    )
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(engines, "choose", lambda name: fake_evaluate)
    assert cli.main(["sweep", str(path)]) == 0
    captured = capsys.readouterr()
    assert "6 designs" in captured.out and "results in results/cli/" in captured.out
    assert "designs/s" in captured.err
    assert (tmp_path / "results" / "cli" / "pareto.csv").exists()


# ---- real MJX, kept short: each distinct batch shape costs one jit compile (~1 min here) ----

VARIANTS = config.parse(
    {
        "name": "variants",
        "samples": 64,
        "sampler": "sobol",
        "inclinations_deg": [90],
        "duration_s": 8.0,
        "design": {
            "a1_m": [0.06, 0.08],
            "cup_diameter_m": [0.035, 0.05],
            "stride_m": [0.03, 0.05],
            "material": ["aluminium_6061", "carbon_fibre"],
            "servo": ["mg996r", "ds3218"],
        },
    }
)
HOLD = RunConfig(duration_s=1.0, hold=True)  # on the wall, cups loaded, no gait: quasi-static


@pytest.fixture(scope="module")
def variants():
    from wallbot_mjx.study import sampling

    designs = [Design.from_dict(p) for p in sampling.points(VARIANTS)]
    metrics, _ = simulate_batch(designs, VARIANTS.inclinations_deg, HOLD)
    return designs, metrics


def test_a_batch_of_64_variants_runs_on_the_cpu(variants):
    designs, metrics = variants
    assert len(designs) == 64 and len({d for d in designs}) == 64
    assert all(metrics[m].shape == (64, 1) for m in METRICS)
    assert metrics["finite"].all() and not metrics["fell"].any()
    assert np.unique(metrics["mean_power_w"]).size > 32  # the variants differ


# A batch of 64 and a batch of one vectorise float32 sums differently (last-bit differences),
# which 500 contact steps carry along. Well-conditioned metrics (mass, power, cup force,
# torque) agree within 0.2 % (contact-force metrics, 1 % allowed) and 6e-3 % (power): 8 designs
# measured on this CPU; the 64 designs spread 3.4 in margin and 11 W in power, so a design
# given another's numbers fails. The hold drift is not well conditioned: it is float32 noise
# around zero (design 17 drifted -8.5e-5 m/s alone and +3.3e-5 m/s in the batch, on this CPU
# and on another x86-64 machine, while the 64 designs' drifts spread 7e-5 m/s), so the drift and
# what divides by it are checked as a verdict: the robot holds, both ways. The drift's other
# components (along the heading, across it, its direction, the yaw) are the same noise.
DRIFT_METRICS = (
    "climb_speed_m_s",
    "slip_m",
    "climb_height_per_charge_m",
    "energy_per_m_j",
    "cost_of_transport",
    "speed_m_s",
    "lateral_drift_m_s",
    "heading_error_deg",
    "yaw_rate_deg_s",
)
HOLD_DRIFT_M_S = 5e-4  # 4x the largest batch-vs-alone difference seen; a slipping cup drifts > 1e-3 m/s
HOLD_SLIP_M = 1e-4  # over the 0.5 s window; slip differences measured < 2e-6 m
CONTACT_RTOL = {
    "peak_torque_ratio": 1e-2,
    "min_adhesion_margin": 1e-2,
    "mean_power_w": 1e-2,
    "servo_power_w": 2e-2,  # design 17: 26.60 vs 26.68 W (0.3 %) here
    # the limits' contact-force and torque metrics, as the margin and peak torque: 8 designs
    # measured 0.48 % (pull-off), 0.31 % (shear), 0.29 % (RMS torque); currents 0.05 %
    "min_shear_margin": 1e-2,
    "min_pull_off_margin": 1e-2,
    "rms_torque_ratio": 1e-2,
    # from the margins, m (margin / S - 1): design 17 measured 0.13 % (3.073 vs 3.069 kg)
    "max_payload_kg": 1e-2,
}
# time_above_continuous_s is 0 or inf for a held servo away from its rating (designs 0, 17, 42: inf,
# 0, 0) and equal so; next to the rating it counts steps of a flickering crossing (design 50, at
# 1.0005 of its rating: 0.280 s alone vs 0.286 s in the batch), so no design near it is checked.


def test_batch_gives_each_design_its_own_metrics(variants):
    designs, batch = variants
    for i in (0, 17, 42):
        alone, _ = simulate(designs[i], VARIANTS.inclinations_deg, HOLD)
        for run in (alone, {m: v[i] for m, v in batch.items()}):
            assert abs(run["climb_speed_m_s"][0]) < HOLD_DRIFT_M_S and run["slip_m"][0] < HOLD_SLIP_M, i
        for m in METRICS:
            if m in DRIFT_METRICS:
                continue
            if batch[m].dtype == bool or m == "min_attached_cups":
                assert alone[m][0] == batch[m][i, 0], (i, m)
            else:
                np.testing.assert_allclose(
                    alone[m][0], batch[m][i, 0], rtol=CONTACT_RTOL.get(m, 1e-3), err_msg=f"design {i}: {m}"
                )


QUICK_LIKE = dataclasses.replace(
    config.load(Path(__file__).parent.parent / "sweeps" / "quick.toml"),
    name="quick_like",
    samples=9,
    sampler="grid",
    inclinations_deg=(0.0, 90.0),
    ranges={"cup_diameter_m": (0.025, 0.046), "stride_m": (0.03, 0.05)},
    choices={"material": ("aluminium_6061", "carbon_fibre")},
    fixed={"servo": "ds3218", "period_s": 5.0},
)


def test_quick_like_sweep_follows_the_physics(tmp_path):
    """Real climbs (12 s, the quick sweep's duration) of a 2 x 2 x 2 grid and the baseline,
    all with the stronger DS3218 servo and a 5 s gait cycle (at 4 s the 46 mm cups' longer
    pump-down squeezes the swing until the servos stall): carbon fibre is never worse than
    aluminium of the same geometry, and a 25 mm cup cannot hold the ~2 kg robot on a wall.
    On the engine the quick sweep runs on here (`--engine auto` on a CPU: MuJoCo C)."""
    table = sweep.run_sweep(QUICK_LIKE, tmp_path, evaluate=engines.choose("auto"))
    rows = [tables.typed(r) for r in tables.read_csv(tmp_path / "results.csv")]
    geometry = lambda d: (d["cup_diameter_m"], d["stride_m"])
    carbon = {geometry(d): d for d in table[1:] if d["material"] == "carbon_fibre"}
    for al in (d for d in table[1:] if d["material"] == "aluminium_6061"):
        cf = carbon[geometry(al)]
        assert cf["mass_kg"] < al["mass_kg"]
        assert al["fell"] or not cf["fell"]  # the lighter robot stays on wherever the heavier one does
        if not al["fell"]:  # the speed of a fall means nothing
            # same gait, lighter robot: no slower (0.2 mm/s: the contact creep between runs), less power
            assert cf["climb_speed_m_s"] >= al["climb_speed_m_s"] - 2e-4, (cf, al)
            assert cf["mean_power_w"] <= al["mean_power_w"], (cf, al)
    weak = [r for r in rows if r["cup_diameter_m"] == 0.025 and r["inclination_deg"] == 90.0]
    assert len(weak) == 4 and not any(r["feasible"] for r in weak)
    assert any(r["feasible"] for r in rows if r["cup_diameter_m"] == 0.025 and r["inclination_deg"] == 0.0)
    front = pareto.front(table)
    assert any(d["material"] == "carbon_fibre" for d in front)
    assert all(d["cup_diameter_m"] != 0.025 for d in front)
    assert 0 < sum(d["feasible"] for d in table) < len(table)


def test_manifest_of_a_source_tree_run(tmp_path, monkeypatch):
    """Run from a checkout on PYTHONPATH (not pip-installed), the package has no version: the
    manifest says so instead of failing a finished sweep (seen on the GPU host's CPU)."""

    def not_installed(name):
        raise tables.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(tables.metadata, "version", not_installed)
    tables.write_manifest(tmp_path, FAKE, {})
    assert set(json.loads((tmp_path / "manifest.json").read_text())["packages"].values()) == {None}


def test_a_folder_resumes_on_its_own_engine_alone(tmp_path):
    """A folder begun on one engine refuses another (its rows would mix two engines' physics) and
    names the engine it was run on."""
    out = tmp_path / "engine"
    sweep.run_sweep(FAKE, out, fake_evaluate, engine="mujoco_c")
    sweep.run_sweep(FAKE, out, fake_evaluate, engine="mujoco_c")  # the same engine resumes
    with pytest.raises(ValueError, match="holds this sweep run on mujoco_c: resume it on that engine"):
        sweep.run_sweep(FAKE, out, fake_evaluate, engine="mjx")


def test_the_summary_shows_the_second_objective_it_ranks_by(fake_run):
    _, table, _ = fake_run
    ranked = dataclasses.replace(FAKE, objectives={"climb_speed_m_s": "max", "climb_height_per_charge_m": "max"})
    header = sweep.summary(table, ranked).splitlines()[1]
    assert header.split()[:3] == ["design_id", "climb_speed_m_s", "climb_height_per_charge_m"]
