"""Sweeps and searches on a Ray cluster of simulated nodes on this machine (ray.cluster_utils):
the same files as a local run, and nothing lost when a worker, a node or the driver dies.

The reference is always the same sweep or search run locally, in this process, one chunk
after the other. The tests that need Ray carry the `cluster` marker and skip without the
extra; they are `slow` too (`pytest -m cluster` runs them all): the cluster takes 10-30 s to
start on this 2-core CPU and each node's worker 10 s to import the package, and the fault tests
wait for kills and retries (all eight: 5.5-7 min here, under the load of other jobs).
"""

import dataclasses
import functools
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from test_sweep import FAKE, fake_evaluate, final_files

from wallbot_mjx import cli, engines
from wallbot_mjx.study import cluster, config, search, sweep

TESTS = Path(__file__).parent
# Real climbs, short: 6 designs in chunks of 2 (3 tasks), 1 s at two angles (~2 k physics steps a design)
TINY = dataclasses.replace(config.load(TESTS.parent / "sweeps" / "quick.toml"), name="tiny", samples=6,
                           chunk_size=2, inclinations_deg=(0.0, 90.0), duration_s=1.0)
FAULTY = dataclasses.replace(FAKE, chunk_size=8)  # 40 designs: 5 chunks
DELAY_S = 3.0  # each chunk's time on a worker in the fault tests: long enough to be hit mid-task


@pytest.fixture(scope="module")
def ray_cluster():
    """A head that runs no chunks (0 CPUs: killing a worker node never takes the cluster down) and
    two nodes of one CPU each."""
    ray = pytest.importorskip("ray")
    from ray.cluster_utils import Cluster

    # the workers cannot import the tests' modules: their evaluators travel by value
    for name in ("test_sweep", __name__):
        ray.cloudpickle.register_pickle_by_value(sys.modules[name])
    # a lost node is declared dead after 2 missed 1 s health checks, not Ray's 5 x 3 s
    system = {"health_check_period_ms": 1000, "health_check_failure_threshold": 2}
    head = Cluster(initialize_head=True, head_node_args={"num_cpus": 0, "include_dashboard": False,
                                                         "_system_config": system})
    for _ in range(2):
        head.add_node(num_cpus=1)
    head.wait_for_nodes()
    yield head
    ray.shutdown()
    head.shutdown()


@pytest.fixture(scope="module")
def runner(ray_cluster):
    return cluster.Cluster(ray_cluster.address)


@pytest.fixture(scope="module")
def faulty_reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("faulty_local")
    sweep.run_sweep(FAULTY, out, evaluate=fake_evaluate)
    return out


def marked_evaluate(designs, inclinations_deg, cfg, folder: str):
    """fake_evaluate, after a mark in `folder` saying which node and worker process run it, and a
    DELAY_S pause in which a test can kill either."""
    import ray

    node = ray.get_runtime_context().get_node_id()
    (Path(folder) / f"{node}.{os.getpid()}.{time.monotonic_ns()}").touch()
    time.sleep(DELAY_S)
    return fake_evaluate(designs, inclinations_deg, cfg)


def wait_for_mark(folder: Path, seconds: float = 120, where=lambda node, pid: True) -> tuple[str, int]:
    """(node id, pid) of the first mark in folder that `where` accepts."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        for mark in sorted(folder.iterdir()):
            node, pid, _ = mark.name.split(".")
            if where(node, int(pid)):
                return node, int(pid)
        time.sleep(0.05)
    raise AssertionError(f"no task started in {seconds} s")


def in_thread(target, *args) -> threading.Thread:
    """target(*args) in a thread that keeps its exception (thread.error) for the test to raise."""
    def run():
        try:
            target(*args)
        except BaseException as err:  # noqa: BLE001 - re-raised by the test
            thread.error = err

    thread = threading.Thread(target=run, daemon=True)
    thread.error = None
    thread.start()
    return thread


def records(out: Path) -> dict:
    return json.loads((out / "manifest.json").read_text())["chunks"]


@pytest.mark.slow
@pytest.mark.cluster
def test_a_sweep_on_two_nodes_writes_the_local_run_s_files(runner, faulty_reference, tmp_path):
    sweep.run_sweep(FAULTY, tmp_path, fake_evaluate, runner)
    assert final_files(tmp_path) == final_files(faulty_reference)
    ran = records(tmp_path)
    assert len(ran) == 5 and all(r["attempts"] == [r["node"]] and r["node"].count("/") == 1 for r in ran.values())
    timings = json.loads((tmp_path / "manifest.json").read_text())["timings"]
    assert sum(timings["chunks_by_node"].values()) == 5 and timings["retries"] == 0


SEARCH = search.SearchOptions(method="es", budget=16, members=1, pairs=2)  # 6 initial + 2 generations of 5


def assert_search_as_local(folder: Path, evaluate, runner) -> None:
    """SEARCH on TINY locally and with `runner`: the same front, the same files."""
    local = search.run_search(TINY, folder / "local_search", SEARCH, evaluate=evaluate)
    spread = search.run_search(TINY, folder / "cluster_search", SEARCH, evaluate=evaluate, runner=runner)
    assert spread == local
    assert final_files(folder / "cluster_search") == final_files(folder / "local_search")


@pytest.mark.slow
@pytest.mark.cluster
def test_a_search_on_two_nodes_writes_the_local_run_s_files(runner, tmp_path):
    """Each generation's chunks (2 designs each) are tasks spread over the nodes."""
    assert_search_as_local(tmp_path, fake_evaluate, runner)


@pytest.mark.slow
@pytest.mark.cluster
def test_real_climbs_on_two_nodes_equal_the_local_run(runner, tmp_path):
    """MuJoCo C on each node's one CPU (a thread, where the local run has one per core) and JAX's
    fold on its CPU: the same bytes in every table, for a sweep and a search."""
    evaluate = engines.choose("mujoco_c")
    sweep.run_sweep(TINY, tmp_path / "local", evaluate)
    sweep.run_sweep(TINY, tmp_path / "cluster", evaluate, runner)
    assert final_files(tmp_path / "cluster") == final_files(tmp_path / "local")
    assert len(records(tmp_path / "cluster")) == 3
    assert_search_as_local(tmp_path, evaluate, runner)


@pytest.mark.slow
@pytest.mark.cluster
def test_the_commands_take_the_cluster_from_the_option_or_ray_address(ray_cluster, tmp_path, monkeypatch, capsys):
    """`wallbot sweep --cluster HEAD:PORT` and `RAY_ADDRESS=HEAD:PORT wallbot search`, as a user runs them."""
    path = tmp_path / "s.toml"
    path.write_text('name = "c"\nsamples = 6\nsampler = "sobol"\ninclinations_deg = [0, 90]\nduration_s = 1.0\n'
                    'chunk_size = 2\n[design]\ncup_diameter_m = [0.03, 0.05]\nstride_m = [0.02, 0.06]\n')
    monkeypatch.setattr(engines, "choose", lambda name: fake_evaluate)
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "sweep"), "--cluster", ray_cluster.address]) == 0
    assert "Ray cluster: 3 nodes, 2 CPUs, 0 GPUs" in capsys.readouterr().err
    assert sum(json.loads((tmp_path / "sweep" / "manifest.json").read_text())["timings"]["chunks_by_node"].values()) == 3
    monkeypatch.setenv("RAY_ADDRESS", ray_cluster.address)
    assert cli.main(["search", str(path), "--out", str(tmp_path / "search"), "--budget", "12", "--method", "sobol"]) == 0
    assert "Ray cluster: 3 nodes" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.cluster
def test_a_gpu_engine_on_a_cluster_without_gpus_is_refused(runner, tmp_path):
    gpu_evaluate = functools.partial(fake_evaluate)
    gpu_evaluate.__module__ = engines.ENGINES["mjx"]
    with pytest.raises(ValueError, match="runs on a GPU and the Ray cluster .* has none"):
        sweep.run_sweep(FAULTY, tmp_path, gpu_evaluate, runner)


@pytest.mark.slow
@pytest.mark.cluster
def test_a_node_removed_mid_sweep_loses_nothing(ray_cluster, runner, faulty_reference, tmp_path):
    """A third node joins, takes a chunk and is removed mid-task: Ray runs the chunk again on
    another node, and the folder ends as the local run's, the chunk's record naming both nodes."""
    doomed = ray_cluster.add_node(num_cpus=1)
    ray_cluster.wait_for_nodes()
    marks = tmp_path / "marks"
    marks.mkdir()
    out = tmp_path / "cluster"
    driver = in_thread(sweep.run_sweep, FAULTY, out, functools.partial(marked_evaluate, folder=str(marks)), runner)
    wait_for_mark(marks, where=lambda node, pid: node == doomed.node_id)
    ray_cluster.remove_node(doomed, allow_graceful=False)
    driver.join(timeout=300)
    assert not driver.is_alive() and driver.error is None, driver.error
    assert final_files(out) == final_files(faulty_reference)
    retried = [r for r in records(out).values() if len(r["attempts"]) > 1]
    assert len(retried) >= 1 and all(r["attempts"][0].endswith(doomed.node_id[:8]) for r in retried)
    assert all(r["node"] != r["attempts"][0] for r in retried)
    assert json.loads((out / "manifest.json").read_text())["timings"]["retries"] == sum(
        len(r["attempts"]) - 1 for r in records(out).values())


@pytest.mark.slow
@pytest.mark.cluster
def test_a_worker_killed_mid_task_loses_nothing(runner, faulty_reference, tmp_path):
    marks = tmp_path / "marks"
    marks.mkdir()
    out = tmp_path / "cluster"
    driver = in_thread(sweep.run_sweep, FAULTY, out, functools.partial(marked_evaluate, folder=str(marks)), runner)
    _, pid = wait_for_mark(marks)
    os.kill(pid, signal.SIGKILL)
    driver.join(timeout=300)
    assert not driver.is_alive() and driver.error is None, driver.error
    assert final_files(out) == final_files(faulty_reference)
    assert max(len(r["attempts"]) for r in records(out).values()) == 2


KILLED_DRIVER = """
import functools, sys
sys.path.insert(0, {tests!r})
import wallbot_mjx, ray
from test_cluster import FAULTY, marked_evaluate
from wallbot_mjx.study import cluster, sweep
for name in ("test_sweep", "test_cluster"):
    ray.cloudpickle.register_pickle_by_value(sys.modules[name])
sweep.run_sweep(FAULTY, {out!r}, functools.partial(marked_evaluate, folder={marks!r}), cluster.Cluster({address!r}))
"""


@pytest.mark.slow
@pytest.mark.cluster
def test_a_driver_killed_mid_sweep_resumes_from_its_folder(ray_cluster, runner, faulty_reference, tmp_path):
    marks, out = tmp_path / "marks", tmp_path / "cluster"
    marks.mkdir()
    script = KILLED_DRIVER.format(tests=str(TESTS), out=str(out), marks=str(marks), address=ray_cluster.address)
    child = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 180
    while not list(out.glob("chunks/*.csv")) and child.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    os.kill(child.pid, signal.SIGKILL)  # its other chunks are on the nodes, mid-way
    child.wait()
    finished = len(list(out.glob("chunks/*.csv")))
    assert 1 <= finished < 5 and not (out / "results.csv").exists()
    calls = []
    sweep.run_sweep(FAULTY, out, functools.partial(fake_evaluate, calls=calls), runner)
    assert final_files(out) == final_files(faulty_reference)
    assert json.loads((out / "manifest.json").read_text())["timings"]["designs_resumed"] == 8 * finished


def test_without_ray_the_option_is_a_one_line_error_naming_the_extra(tmp_path, monkeypatch, capsys):
    """Also where RAY_ADDRESS asks for a cluster (as `ray start` tells its users to set it)."""
    path = tmp_path / "s.toml"
    path.write_text('name = "c"\nsamples = 2\nsampler = "lhs"\ninclinations_deg = [90]\nduration_s = 1.0\n'
                    '[design]\nstride_m = [0.02, 0.06]\n')
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray: ImportError, as without the extra
    for argv, env in ((["--cluster", "auto"], None), ([], "127.0.0.1:6379")):
        if env:
            monkeypatch.setenv("RAY_ADDRESS", env)
        for command in ("sweep", "search"):
            assert cli.main([command, str(path), "--out", str(tmp_path / command), *argv]) == 2
            err = capsys.readouterr().err.strip()
            assert err == f"wallbot {command}: error: --cluster needs Ray, the optional extra 'cluster': {cluster.EXTRA}"
    assert not (tmp_path / "sweep").exists()
