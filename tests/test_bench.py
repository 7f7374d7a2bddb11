"""`wallbot bench`: the parts that need no MJX compile (the MJX figures come from benchmarks/)."""

import argparse
import json

import mujoco

from wallbot_mjx import bench


def test_solver_knobs_reach_the_template():
    opt = bench.tuned_template({"iterations": 4, "ls_iterations": 3, "cone": "pyramidal"}).opt
    assert (opt.iterations, opt.ls_iterations) == (4, 3)
    assert opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
    assert bench.tuned_template({}).opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC  # the reference is untouched


def test_mujoco_c_baseline_row_is_written_as_it_is_measured(tmp_path):
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    out = tmp_path / "bench.json"
    args = parser.parse_args(["--batch", "1", "--steps", "20", "--c-batch", "4", "--threads", "2", "--out", str(out)])
    args.batch = []  # the MuJoCo C row alone: no MJX compile in the default suite
    assert bench.main(args) == 0
    (row,) = json.loads(out.read_text())
    assert row["engine"] == "mujoco_c" and row["batch"] == 4 and row["steps"] == 20
    assert row["steps_per_s"] > 0
