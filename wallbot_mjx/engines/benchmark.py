"""Engine throughput, measured (`wallbot bench`): each engine against MuJoCo C itself (`mujoco.rollout`,
a thread per core), in one process.

Every engine runs the real robot: MJX the full rollout (gait, IK, suction, metrics) through
`simulate`'s compiled function; the open-loop baseline the exported model with native adhesion
actuators and the same gait precomputed as open-loop controls (open_loop.py), the same number
of steps; the MuJoCo C engine (mujoco_c.py) end to end, its setup, closed loop and fold, beside
one open-loop mujoco.rollout of its own scenes (`mujoco_c_engine_run`). Figures are printed and
written as JSON; nothing here asserts a time.
"""

from __future__ import annotations

import os
import platform
import time
from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from wallbot_mjx.engines import mjx, mujoco_c
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.engines.open_loop import open_loop
from wallbot_mjx.robot import spec
from wallbot_mjx.robot.design import Design, Params

BENCH_INCLINATION_DEG = 90.0
SOLVER_OPTIONS = ("iterations", "ls_iterations", "cone", "solver", "tolerance")  # knobs of mjx.Model.opt


def designs_around_baseline(n: int, seed: int = 0) -> list[Design]:
    """Draws n designs with link lengths, cup and stand-off within +-15 % of the baseline's."""
    rng = np.random.default_rng(seed)
    base = Design.baseline()
    varied = ("a1_m", "a2_m", "a3_m", "a4_m", "cup_diameter_m", "standoff_m", "stride_m")
    out = []
    for _ in range(n):
        out.append(base.replace(**{f: getattr(base, f) * rng.uniform(0.85, 1.15) for f in varied}))
    return out


def _block(tree):
    return jax.tree.map(lambda x: x.block_until_ready() if hasattr(x, "block_until_ready") else x, tree)


def tuned_template(options: dict):
    """Returns the baseline template with MJX solver options replaced.

    The options: iterations, ls_iterations, cone, solver, tolerance."""
    template, _ = mjx.template()
    opts = dict(options)
    if "cone" in opts:
        opts["cone"] = getattr(mujoco.mjtCone, f"mjCONE_{opts['cone'].upper()}")
    if "solver" in opts:
        opts["solver"] = getattr(mujoco.mjtSolver, f"mjSOL_{opts['solver'].upper()}")
    if "tolerance" in opts:  # a traced field: changing it needs no recompile
        opts["tolerance"] = jnp.asarray(opts["tolerance"], template.opt.tolerance.dtype)
    return template.replace(opt=template.opt.replace(**opts)) if opts else template


class Inputs(NamedTuple):
    cfg: RunConfig
    template: object  # mjx.Model
    params: Params  # leaves (batch,)
    angles: jnp.ndarray  # (1,) the bench inclination


def inputs(batch: int, n_steps: int, options: dict, unroll: int = 1, seed: int = 0) -> Inputs:
    """Builds a benchmark's run: `batch` designs around the baseline at 90 deg for `n_steps` steps.

    Measured from the first step (no warm-up cycle), on the template with `options`.

    Args:
        batch: the number of designs.
        n_steps: physics steps per rollout.
        options: MJX solver options to replace in the template (tuned_template).
        unroll: lax.scan unroll of the physics loop.
        seed: the seed of designs_around_baseline.
    """
    return Inputs(
        RunConfig(duration_s=n_steps * spec.TIMESTEP_S, warmup_cycles=0, unroll=unroll),
        tuned_template(options),
        Params.from_designs(designs_around_baseline(batch, seed)),
        jnp.full((1,), BENCH_INCLINATION_DEG, jnp.float32),
    )


def mjx_run(batch: int, n_steps: int, options: dict | None = None, unroll: int = 1, seed: int = 0) -> dict:
    """Times one batched rollout of `batch` designs x 1 inclination for `n_steps` steps.

    Args:
        batch: the number of designs.
        n_steps: physics steps per rollout.
        options: MJX solver options to replace in the template (None: none).
        unroll: lax.scan unroll of the physics loop.
        seed: the seed of designs_around_baseline.
    """
    cfg, template, params, angles = inputs(batch, n_steps, options or {}, unroll, seed)
    fn = mjx.batched_rollout(cfg)
    start = time.perf_counter()
    compiled = fn.lower(template, params, angles).compile()
    compile_s = time.perf_counter() - start
    _block(compiled(template, params, angles))  # warm: allocations, autotuning
    start = time.perf_counter()
    out, _ = _block(compiled(template, params, angles))
    run_s = time.perf_counter() - start
    memory = compiled.memory_analysis()
    per_variant = None
    if memory is not None:
        per_variant = (memory.temp_size_in_bytes + memory.argument_size_in_bytes + memory.output_size_in_bytes) / batch
    return {
        "engine": "mjx",
        "device": str(jax.devices()[0].device_kind),
        "batch": batch,
        "steps": n_steps,
        "compile_s": compile_s,
        "run_s": run_s,
        # run_s covers building the models on device, the rollout and the metrics
        "steps_per_s": batch * n_steps / run_s,
        "evals_per_s": batch / run_s,
        "bytes_per_variant": per_variant,
        "finite_fraction": float(np.mean(np.asarray(out["finite"]))),
        "options": options or {},
        "unroll": unroll,
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
    }


def guard_metrics(template, n: int = 32, duration_s: float = 12.0) -> dict:
    """Computes the metrics (numpy, (n, 1)) of the accuracy guard's n fixed designs at 90 deg on `template`."""
    params = Params.from_designs(designs_around_baseline(n, seed=1))
    angles = jnp.full((1,), BENCH_INCLINATION_DEG, jnp.float32)
    out, _ = mjx.batched_rollout(RunConfig(duration_s=duration_s))(template, params, angles)
    return {k: np.asarray(v) for k, v in out.items()}


def compare_metrics(ref: dict, new: dict) -> dict:
    """Counts the designs that change their fell/peeled verdict from `ref` to `new`.

    Also, over the designs that stay on the wall under both, the largest relative change of climb
    speed and of mean power (a fallen robot's "speed" is its slide, meaningless to compare)."""
    failed = lambda out: out["fell"] | out["peeled"]  # noqa: E731
    stayed = ~failed(ref) & ~failed(new)
    change = {}
    for key in ("climb_speed_m_s", "mean_power_w"):
        a, b = ref[key][stayed], new[key][stayed]
        # speeds near zero (a design that barely climbs) are compared against 1 mm/s, not themselves
        change[key] = float(np.max(np.abs(b - a) / np.maximum(np.abs(a), 1e-3))) if a.size else None
    return {
        "failed_reference": int(failed(ref).sum()),
        "failed_tuned": int(failed(new).sum()),
        "verdict_flips": int(np.sum(failed(ref) != failed(new))),
        "max_rel_change_speed": change["climb_speed_m_s"],
        "max_rel_change_power": change["mean_power_w"],
    }


def accuracy_guard(options: dict, n: int = 32, duration_s: float = 12.0) -> dict:
    """Measures how far tuned solver options move the metrics of n fixed designs at 90 deg.

    Against the reference settings (compare_metrics)."""
    ref = guard_metrics(mjx.template()[0], n, duration_s)
    new = guard_metrics(tuned_template(options), n, duration_s)
    return {
        "engine": "accuracy_guard",
        "options": options,
        "designs": n,
        "duration_s": duration_s,
        **compare_metrics(ref, new),
    }


def _device(threads: int) -> str:
    return f"{platform.processor() or platform.machine()} x{threads} threads"


def open_loop_rollout(models: list[mujoco.MjModel], starts: np.ndarray, control: np.ndarray, threads: int) -> float:
    """Times one mujoco.rollout call of runs (R,) on their models (a warm pool: one call before it).

    Args:
        models: the runs' models, R of them.
        starts: (R, nstate) mjSTATE_FULLPHYSICS start states.
        control: (R, n, ncontrol) mujoco_c.CONTROL_SPEC rows.
        threads: rollout threads.

    Returns:
        The call's seconds.
    """
    datas = [mujoco.MjData(models[0]) for _ in range(threads)]
    with mj_rollout.Rollout(nthread=threads) as runner:
        runner.rollout(models[:1], datas, starts[:1], control[:1, :1], control_spec=mujoco_c.CONTROL_SPEC, nstep=1)
        start = time.perf_counter()
        runner.rollout(models, datas, starts, control, control_spec=mujoco_c.CONTROL_SPEC, nstep=control.shape[1])
        return time.perf_counter() - start


def mujoco_c_run(batch: int, n_steps: int, threads: int | None = None) -> dict:
    """Times mujoco.rollout of the baseline's MuJoCo C scene (the engine's), `batch` rollouts of
    `n_steps` steps from its start state under the open-loop gait."""
    threads = threads or len(os.sched_getaffinity(0))
    table = open_loop(Params.from_designs(Design.baseline()), n_steps)
    m = mujoco_c.scene(Design.baseline(), BENCH_INCLINATION_DEG)
    one = mujoco_c.controls(m.body_mass, m.opt.gravity, table.ctrl, table.gravity_scale)
    control = np.ascontiguousarray(np.broadcast_to(one, (batch, *one.shape)))
    run_s = open_loop_rollout(
        [m] * batch, np.tile(_full_state(m, mujoco_c.start(m, table.servo[0])), (batch, 1)), control, threads
    )
    return {
        "engine": "mujoco_c",
        "device": _device(threads),
        "batch": batch,
        "steps": n_steps,
        "run_s": run_s,
        "steps_per_s": batch * n_steps / run_s,
    }


def _full_state(m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
    state = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    return state


OPEN_LOOP_BYTES = 1 << 28  # of one open-loop call's controls and outputs: larger baselines take several calls


def mujoco_c_engine_run(
    n_designs: int,
    n_steps: int,
    threads: int | None = None,
    setup_only: bool = False,
    seed: int = 0,
    repeats: int = 1,
) -> dict:
    """Times the MuJoCo C engine end to end beside open-loop mujoco.rollout of the same scenes.

    The engine: simulate_batch (setup, closed loop, fold; warm, its compiles done by a first call)
    on n_designs designs around the baseline at 90 deg for n_steps steps, measured from the first
    step. Beside it, in this process, open-loop mujoco.rollout calls of the same scenes (the
    engine's models and start states, the gait tables' controls; one call up to OPEN_LOOP_BYTES);
    and the engine's setup alone (mujoco_c.setup of every chunk) in ms a design, as the engine runs
    it (mujoco_c.halves). With repeats > 1 the two are timed in turn that many times and each
    figure is the median: a shared VM's speed drifts by ±10 % from one second to the next, and
    a single pair can catch the engine in a slow second and the open loop in a fast one.

    Args:
        n_designs: designs around the baseline.
        n_steps: physics steps per run.
        threads: MuJoCo C threads (None: every core).
        setup_only: time the setup alone.
        seed: the seed of designs_around_baseline.
        repeats: how many times each is timed, in turn (the medians are reported).
    """
    threads = threads or len(os.sched_getaffinity(0))
    designs = designs_around_baseline(n_designs, seed)
    cfg = RunConfig(duration_s=n_steps * spec.TIMESTEP_S, warmup_cycles=0)
    angles = np.array([BENCH_INCLINATION_DEG], np.float32)
    groups = mujoco_c.chunks(designs, 1, cfg)
    for group in {len(g): g for g in groups}.values():  # compile every chunk shape once
        if setup_only:
            for half in mujoco_c.halves(group, threads):
                mujoco_c.setup(half.designs, angles, cfg, half.threads)
        else:
            mujoco_c.simulate_batch(group, angles, cfg, threads=threads)
    setups, open_loops, engines = [], [], []
    for _ in range(repeats):
        setup_s, open_loop_s = 0.0, 0.0
        for half in (half for group in groups for half in mujoco_c.halves(group, threads)):
            start = time.perf_counter()
            runs = mujoco_c.setup(half.designs, angles, cfg, half.threads)
            setup_s += time.perf_counter() - start
            if not setup_only:
                open_loop_s += _open_loop_of(runs, threads)
        setups.append(setup_s)
        if setup_only:
            continue
        open_loops.append(open_loop_s)
        start = time.perf_counter()
        out, _ = mujoco_c.simulate_batch(designs, angles, cfg, threads=threads)
        engines.append(time.perf_counter() - start)
    row = {
        "engine": "mujoco_c_engine",
        "device": _device(threads),
        "designs": n_designs,
        "steps": n_steps,
        "chunks": len(groups),
        "repeats": repeats,
        "setup_ms_per_design": 1e3 * float(np.median(setups)) / n_designs,
    }
    if setup_only:
        return row
    engine_s, open_loop_s, steps = float(np.median(engines)), float(np.median(open_loops)), n_designs * n_steps
    return {
        **row,
        "engine_s": engine_s,
        "steps_per_s": steps / engine_s,
        "open_loop_s": open_loop_s,
        "open_loop_steps_per_s": steps / open_loop_s,
        "ratio_vs_open_loop": open_loop_s / engine_s,
        # each pair's own ratio: their spread is the VM's
        "ratios": [round(o / e, 4) for o, e in zip(open_loops, engines)],
        "finite_fraction": float(np.mean(out["finite"])),
    }


def _open_loop_of(runs: mujoco_c.Runs, threads: int) -> float:
    """Seconds of open-loop mujoco.rollout calls of the runs' own scenes from their start, under the gait
    tables' controls (the open-loop vacuum), of at most OPEN_LOOP_BYTES each."""
    b = runs.batch
    models = [b.get_model(i) for i in range(len(runs.design))]
    starts = np.stack([_full_state(m, b.get_data(i)) for i, m in enumerate(models)])
    n = runs.tables.servo.shape[1]
    per_run = (
        n
        * 8
        * (
            mujoco.mj_stateSize(models[0], mujoco_c.CONTROL_SPEC)
            + b.model.nsensordata
            + mujoco.mj_stateSize(models[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
        )
    )
    size, seconds = max(1, OPEN_LOOP_BYTES // per_run), 0.0
    for i in range(0, len(models), size):
        rows = slice(i, i + size)
        control = mujoco_c.controls(
            b.expand("body_mass")[rows],
            b.expand("opt.gravity")[rows],
            runs.tables.ctrl[rows],
            runs.tables.gravity_scale[0],
        )
        seconds += open_loop_rollout(models[rows], starts[rows], control, threads)
    return seconds


def add_solver_arguments(parser) -> None:
    """Adds the --iterations ... --tolerance overrides of SOLVER_OPTIONS; `solver_options` reads them."""
    parser.add_argument("--iterations", type=int, default=None, help="override the solver iterations")
    parser.add_argument("--ls-iterations", type=int, default=None, help="override the line-search iterations")
    parser.add_argument("--cone", choices=("elliptic", "pyramidal"), default=None, help="override the friction cone")
    parser.add_argument("--solver", choices=("newton", "cg"), default=None, help="override the constraint solver")
    parser.add_argument("--tolerance", type=float, default=None, help="override the solver's stopping tolerance")


def solver_options(args) -> dict:
    """Returns the solver options given on the command line (add_solver_arguments), name -> value."""
    return {k: getattr(args, k) for k in SOLVER_OPTIONS if getattr(args, k) is not None}
