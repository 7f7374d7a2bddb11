"""Sweeps and searches on a Ray cluster (`wallbot sweep|search ... --cluster ADDRESS|auto`).

Every chunk (sweep.ChunkJob) becomes a Ray task that runs the engine on one node: MuJoCo C
on the node's cores (the task asks for the CPUs of the cluster's smallest node, so that on a
cluster of equal nodes each node runs one chunk at a time on all its cores, and the engine
gets that many threads), MJX or Warp on one GPU. The finished tasks come back to this process
(the driver) as they finish, and it writes every file: a folder, its resume and its tables
are the ones a local run gives. The driver's own copy of the package is shipped to the
workers (Ray's `py_modules`), so every node runs the same code; each node needs the
package's dependencies (mujoco, jax, ...) and Ray at the pinned version.

Faults: a task whose worker process dies or whose node is removed is run again by Ray (its
task retries, RETRIES of them) wherever there is room; a small actor on the head node (the
ledger) keeps the node of every attempt for the chunk's record. A driver killed mid-sweep
leaves the chunks it wrote, and the same command resumes from the folder.

Ray is the optional extra `cluster`; it is imported here, and only when a cluster is asked for.
"""

from __future__ import annotations

import functools
import inspect
import socket
import sys
import time
from collections.abc import Iterator

import wallbot_mjx
from wallbot_mjx.engines import ENGINES
from wallbot_mjx.study.sweep import ChunkDone, ChunkJob, Runner, run_local

EXTRA = "pip install -e '.[cluster]'"
# Ray's task retries after a lost worker or node (its default); an engine's own error is not retried
RETRIES = 3
GPU_ENGINES = (ENGINES["mjx"], ENGINES["warp"])  # engine modules whose tasks ask for a GPU


def _ray():
    """The ray module; ValueError naming the extra where it is not installed."""
    try:
        import ray
    except ImportError:
        raise ValueError(f"--cluster needs Ray, the optional extra 'cluster': {EXTRA}") from None
    return ray


def runner(address: str | None) -> Runner:
    """The chunks' runner for `--cluster address`: a Cluster's, or this process's (no address)."""
    return Cluster(address) if address else run_local


class Cluster:
    """A sweep.Runner on a Ray cluster, joined at `address` on first use: 'auto' (the cluster that
    `ray start` runs on this machine) or HEAD:6379."""

    def __init__(self, address: str):
        self.address, self.ray = address, _ray()  # a missing extra fails here, before any work
        self.ledger, self.submitted, self.tasks = None, 0, {}

    def __call__(self, jobs: list[ChunkJob], evaluate) -> Iterator[ChunkDone]:
        """Runs the jobs as tasks with the engine `evaluate`; hands each back as it finishes."""
        ray = self.ray
        self._connect(gpu := getattr(evaluate, "__module__", None) in GPU_ENGINES)
        if gpu and not any(n["Resources"].get("GPU") for n in alive_nodes()):
            raise ValueError(f"the engine runs on a GPU and the Ray cluster at {self.address!r} has none "
                             "(see `ray status`); choose --engine mujoco_c")
        task = self._task(gpu)
        keys = range(self.submitted, self.submitted + len(jobs))  # the ledger's names: unique per driver
        self.submitted += len(jobs)
        refs = {task.remote(job, evaluate, self.ledger, key): (k, key) for k, (job, key) in enumerate(zip(jobs, keys))}
        pending, lost = list(refs), []
        try:
            while pending:
                (ref,), pending = ray.wait(pending, num_returns=1)
                k, key = refs[ref]
                try:
                    rows, node, seconds = ray.get(ref)
                except ray.exceptions.RayTaskError as err:  # the engine raised: it would on any node
                    if isinstance(err.cause, ValueError):
                        raise err.cause from None
                    raise
                except ray.exceptions.RayError as err:  # lost on every attempt
                    lost.append(f"chunk {k} ({type(err).__name__})")
                    continue
                yield ChunkDone(k, rows, node, tuple(ray.get(self.ledger.attempts.remote(key))), seconds)
        finally:
            for ref in pending:  # an error, or a driver stopped: the rest would be lost anyway
                ray.cancel(ref)
        if lost:
            raise ValueError(f"{', '.join(lost)}: lost on the cluster {RETRIES + 1} times; the finished chunks "
                             "are kept, run the command again to resume")

    def _connect(self, gpu: bool) -> None:
        """Joins the cluster (once; the engine's kind sets the workers' JAX platform) and starts the
        ledger; says on stderr what the cluster holds and where its dashboard is."""
        ray = self.ray
        if self.ledger is not None:
            return
        if not ray.is_initialized():
            # MuJoCo C's fold runs in JAX: on the CPU, as a workstation runs it, on a GPU node too
            env = {} if gpu else {"env_vars": {"JAX_PLATFORMS": "cpu"}}
            try:
                context = ray.init(address=self.address, logging_level="WARNING",
                                   runtime_env={"py_modules": [wallbot_mjx], "excludes": ["__pycache__"], **env})
            except (ConnectionError, RuntimeError) as err:
                raise ValueError(f"cannot join the Ray cluster at {self.address!r}: {err}") from None
            url = context.dashboard_url
        else:
            url = None
        nodes = alive_nodes()
        total = {r: sum(n["Resources"].get(r, 0) for n in nodes) for r in ("CPU", "GPU")}
        print(f"Ray cluster: {len(nodes)} nodes, {total['CPU']:g} CPUs, {total['GPU']:g} GPUs"
              + (f"; dashboard http://{url}" if url else ""), file=sys.stderr)
        head = next(n["NodeID"] for n in nodes if "node:__internal_head__" in n["Resources"])
        strategy = ray.util.scheduling_strategies.NodeAffinitySchedulingStrategy(head, soft=False)
        self.ledger = ray.remote(num_cpus=0)(Ledger).options(scheduling_strategy=strategy).remote()

    def _task(self, gpu: bool):
        """The remote chunk task: one GPU (its worker kept, so that each compiles once), or the CPUs
        of the smallest node with any."""
        ray = self.ray
        if gpu not in self.tasks:
            # max_calls=0: Ray would otherwise start a new worker (a new MJX compile) for every GPU task
            options = {"num_gpus": 1, "max_calls": 0} if gpu else {}
            self.tasks[gpu] = ray.remote(max_retries=RETRIES, **options)(run_chunk)
        if gpu:
            return self.tasks[gpu]
        cpus = min(n["Resources"]["CPU"] for n in alive_nodes() if n["Resources"].get("CPU"))
        return self.tasks[gpu].options(num_cpus=cpus)


def alive_nodes() -> list[dict]:
    """ray.nodes() of the nodes alive now."""
    import ray

    return [n for n in ray.nodes() if n["Alive"]]


class Ledger:
    """Every node that started each task (ledger key -> nodes, in order), kept on the head node: a
    lost worker or node does not take its record along."""

    def __init__(self):
        self.nodes: dict[int, list[str]] = {}

    def started(self, key: int, node: str) -> None:
        self.nodes.setdefault(key, []).append(node)

    def attempts(self, key: int) -> list[str]:
        """The nodes that started task `key`, forgotten once asked (its chunk is done)."""
        return self.nodes.pop(key, [])


def run_chunk(job: ChunkJob, evaluate, ledger, key: int) -> tuple[list[dict], str, float]:
    """On a worker: the job's rows, the node that ran them ('host/node id') and the seconds it took.
    An engine that takes `threads` (MuJoCo C) gets the CPUs Ray gave the task."""
    import ray

    context = ray.get_runtime_context()
    node = f"{socket.gethostname()}/{context.get_node_id()[:8]}"
    ray.get(ledger.started.remote(key, node))
    cpus = context.get_assigned_resources().get("CPU")
    if cpus and "threads" in inspect.signature(evaluate).parameters:
        evaluate = functools.partial(evaluate, threads=max(1, int(cpus)))
    tick = time.perf_counter()
    rows = job.rows(evaluate)
    return rows, node, time.perf_counter() - tick
