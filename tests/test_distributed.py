"""A batch sharded over several (forced host) devices equals the one-device batch."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.engines.mjx import simulate_batch
from wallbot_mjx.robot.design import Design

DESIGNS = [Design.baseline().replace(a1_m=0.06 + 0.005 * i, cup_diameter_m=0.035 + 0.002 * i) for i in range(6)]
CONFIG = RunConfig(duration_s=0.4, hold=True)
SHARDED_RUN = """
import json, sys, numpy as np
import wallbot_mjx, jax
from wallbot_mjx.robot.design import Design
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.engines.mjx import simulate_batch
designs = [Design.from_dict(d) for d in json.loads(sys.argv[1])]
out, _ = simulate_batch(designs, [90.0, 30.0], RunConfig(duration_s=0.4, hold=True))
print(json.dumps({"devices": len(jax.local_devices()), **{k: np.asarray(v).tolist() for k, v in out.items()}}))
"""


@pytest.mark.slow  # 2.5 min of MJX compiles on a 2-core CPU; the two-host test below runs in the default suite
def test_four_device_sharding_equals_one_device():
    env = dict(os.environ, XLA_FLAGS=os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=4")
    run = subprocess.run(
        [sys.executable, "-c", SHARDED_RUN, json.dumps([d.to_dict() for d in DESIGNS])],
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    sharded = json.loads(run.stdout.strip().splitlines()[-1])
    assert sharded.pop("devices") == 4
    single, _ = simulate_batch(DESIGNS, [90.0, 30.0], CONFIG)
    for key, value in single.items():
        # Same per-design program on every device: equal to the last bit, in the same order.
        np.testing.assert_array_equal(np.asarray(sharded[key], value.dtype), value, err_msg=key)


WORKER = """
import sys, time
sys.path.insert(0, {tests!r})
import wallbot_mjx
from wallbot_mjx.engines import distributed
from wallbot_mjx.study import sweep
import dataclasses
from helpers import FAKE, fake_evaluate
distributed.initialize({coordinator!r}, 2, int(sys.argv[1]))
slow = float(sys.argv[2])
config = dataclasses.replace(FAKE, chunk_size=8)  # 5 chunks: hosts 0 and 1 take 0, 2, 4 and 1, 3
table = sweep.run_sweep(config, {out!r}, evaluate=lambda *a: fake_evaluate(*a, delay_s=slow))
print("complete" if table is not None else "partial", flush=True)
"""


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_workers(tmp_path, out, delays):
    from pathlib import Path

    script = WORKER.format(tests=str(Path(__file__).parent), coordinator=f"127.0.0.1:{free_port()}", out=str(out))
    return [
        subprocess.Popen(
            [sys.executable, "-c", script, str(i), str(delay)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i, delay in enumerate(delays)
    ]


def final_files(folder):
    return {name: (folder / name).read_text() for name in ("results.csv", "designs.csv", "pareto.csv")}


def wait_for(paths, seconds=300):
    import time

    deadline = time.time() + seconds
    while not all(p.exists() for p in paths) and time.time() < deadline:
        time.sleep(0.2)


def test_two_hosts_equal_one_and_a_killed_host_loses_nothing(tmp_path):
    import dataclasses

    from helpers import FAKE, fake_evaluate
    from wallbot_mjx.study import sweep

    config = dataclasses.replace(FAKE, chunk_size=8)
    sweep.run_sweep(config, tmp_path / "one", evaluate=fake_evaluate)
    reference = final_files(tmp_path / "one")

    # Two hosts: each takes every other chunk; together they write the same files.
    workers = start_workers(tmp_path, tmp_path / "two", [0.0, 0.0])
    outputs = [w.communicate(timeout=300) for w in workers]
    assert all(w.returncode == 0 for w in workers), [o[1][-2000:] for o in outputs]
    assert "complete" in "".join(o[0] for o in outputs)
    assert final_files(tmp_path / "two") == reference

    # Host 1 (chunks 1, 3) is killed after its first chunk; host 0 finishes its own. A later
    # run on one host computes only chunk 3, and the files equal the reference.
    out = tmp_path / "killed"
    chunk = lambda k: out / "chunks" / f"chunk_{k:05d}.csv"
    workers = start_workers(tmp_path, out, [0.0, 4.0])
    wait_for([chunk(1)])
    workers[1].kill()
    wait_for([chunk(0), chunk(2), chunk(4)])
    workers[0].kill()  # its work is on disk; a runtime left without its peer may wait at shutdown
    assert [chunk(k).exists() for k in range(5)] == [True, True, True, False, True]
    assert not (out / "pareto.csv").exists()
    calls = []
    sweep.run_sweep(config, out, evaluate=lambda *a: fake_evaluate(*a, calls=calls))
    assert len(calls) == 1
    assert final_files(out) == reference
