"""The Warp engine: MJX's Warp backend (`impl="warp"`, MuJoCo Warp) under the MJX engine's closed loop.

The physics is the export's, as the MuJoCo C engine runs it (spec.mujoco_c_spec: native
adhesion actuators after the 16 servos with ctrl = vacuum fraction, MuJoCo's solver budget,
Newton stopped at SOLVER_TOLERANCE), with mujoco_c's cup contact sensors. Everything between two
physics steps is the MJX engine's, in JAX: gait and IK, the closed-loop vacuum with the seal
judged from the cup geometry, the let-go gravity ramp (on each world's opt.gravity), and the
shared fold (fold.Observation -> fold.accumulate -> fold.summarize).

Every design x inclination is one Warp world. `mjx.step` batches through a custom vmap
that flattens nested vmaps into n x k worlds but leaves the model's rows as they are
(world w reads row w % n), so designs outer and inclinations inner would run the wrong
model: the single-robot rollout is vmapped ONCE, over flat worlds, each building its own
model rows (mjx_model.model_fields on the MJX template, copied into the Warp model's
per-world fields). Contacts are one pool shared by all worlds (naconmax), so each cup's
wall force comes from its contact sensor, never from the contact arrays.
"""

from __future__ import annotations

import functools
import time
from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import warp as wp  # the optional dependency: an ImportError here tells engines.get this engine cannot run
from mujoco import mjx

from wallbot_mjx.engines import fold, mjx_model, mjx_private, mjx_rollout, mujoco_c, refuse_obstacles
from wallbot_mjx.engines import mjx as mjx_engine
from wallbot_mjx.engines.fold import Observation, RunConfig
from wallbot_mjx.robot import adhesion, gait, ik, spec
from wallbot_mjx.robot.design import Design, Params

# Fields of mjx_model.model_fields that the Warp model holds per world, of the same shape in
# both models (they share every body, joint, dof, geom, site and pair). The others it sets,
# dof_M0 and stat, are not in MuJoCo Warp.
WORLD_FIELDS = (
    "body_pos",
    "body_quat",
    "body_ipos",
    "body_iquat",
    "body_mass",
    "body_inertia",
    "body_subtreemass",
    "body_invweight0",
    "geom_size",
    "geom_pos",
    "geom_rbound",
    "geom_friction",
    "site_pos",
    "pair_friction",
    "jnt_range",
    "qpos0",
    "qpos_spring",
    "dof_damping",
    "dof_armature",
    "dof_invweight0",
)
# Per-actuator fields: the servo rows come from model_fields; the suction rows keep the
# template's but for their gain (MuJoCo Warp reads acc0 for muscles alone).
SERVO_FIELDS = ("actuator_gainprm", "actuator_biasprm", "actuator_forcerange", "actuator_ctrlrange", "actuator_acc0")
# The most contacts one wall pair makes in MuJoCo Warp's plane colliders (collision_primitive.py).
PLANE_CONTACTS = {mujoco.mjtGeom.mjGEOM_BOX: 8, mujoco.mjtGeom.mjGEOM_CYLINDER: 4, mujoco.mjtGeom.mjGEOM_SPHERE: 1}
ENUM_OPTIONS = {
    "cone": (mujoco.mjtCone, "mjCONE_"),
    "solver": (mujoco.mjtSolver, "mjSOL_"),
    "jacobian": (mujoco.mjtJacobian, "mjJAC_"),
}

# The Newton solver's stopping tolerance on Warp, in place of the export's 1e-8, which is below
# float32's resolution (eps 1.2e-7). A batch's solver iterates until its last world stops, so the
# tolerance paces every world. Measured on one H100 (docs/gpu.md, benchmarks/warp_solver_options.py):
# 7 % more steps/s on a sweep's climbs, with 14 / 18 / 8 verdict flips (fell / peeled / feasible)
# of 8 190 runs against 1e-8, where the dense Jacobian, the same physics, flips 17 / 12 / 10.
SOLVER_TOLERANCE = 1e-6

wp.config.quiet = True  # Warp's start-up banner and per-module load lines would mix into the CLI's output

_delete_stream = wp.Stream.__del__


def _delete_owned_stream(stream: wp.Stream) -> None:
    """wp.Stream.__del__ for a stream the wrapper owns; a wrapper of JAX's leaves Warp's table of streams alone."""
    if stream.owner:
        _delete_stream(stream)


def keep_foreign_streams_registered(keep: bool = True) -> None:
    """Warp 1.18 wraps JAX's CUDA stream in a new wp.Stream at each graph capture and registers it by
    its pointer in one native table. Deleting any wrapper removes the pointer's entry, though a newer
    wrapper registered it again: a capture begun after an old wrapper's deletion (by the garbage
    collector, presumably, whose timing depends on what the process did before) fails ("Warp error:
    unknown stream"). On an H100 that happened at a process's second compiled shape where its
    kernels came from an earlier process's cache; with this on, every shape ran
    (benchmarks/warp_kernel_cache.py, docs/gpu.md). It is on at import, so the engine keeps
    Warp's kernel cache between processes (Warp's default folder, or WARP_CACHE_PATH). The cost:
    one CUDA event a capture, which each registration creates and the deletion no longer frees."""
    wp.Stream.__del__ = _delete_owned_stream if keep else _delete_stream


keep_foreign_streams_registered()


class Options(NamedTuple):
    """Overrides of the export's physics (None keeps it): mjOption's solver knobs as `wallbot
    bench` names them, the Jacobian ('dense' or 'sparse'; MuJoCo's auto picks sparse at nv > 32),
    and Warp's graph capture ('none', 'jax', 'warp', ...; put_model picks 'warp' on a GPU, 'jax'
    on the CPU). The tolerance is the engine's own, SOLVER_TOLERANCE, unless given."""

    iterations: int | None = None
    ls_iterations: int | None = None
    cone: str | None = None
    solver: str | None = None
    tolerance: float | None = SOLVER_TOLERANCE
    jacobian: str | None = None
    graph_mode: str | None = None


class Template(NamedTuple):
    """The baseline's models, whose static fields every design shares."""

    host: mujoco.MjModel  # the export's physics with mujoco_c's cup contact sensors
    warp: mjx.Model  # impl="warp"
    base: mjx.Model  # the MJX engine's template, which model_fields fills in
    base_idx: spec.Index  # of `base`
    idx: spec.Index  # of `host`
    suction: np.ndarray  # (4,) the adhesion actuators of `host`
    cup_force: slice  # the cup contact sensors in sensordata: (4 x 3) net force of each cup on the wall


class SolverStats(NamedTuple):
    """One world's, over the run."""

    iterations: jnp.ndarray  # Newton iterations, summed over the steps
    max_iterations: jnp.ndarray  # the most in one step
    limited_steps: jnp.ndarray  # steps whose Newton or line search ran out of iterations
    overflow: jnp.ndarray  # OR of MuJoCo Warp's buffer overflow bits (contacts, rows, sensor matches)


class State(NamedTuple):
    data: mjx.Data
    vacuum: jnp.ndarray  # (4,)
    acc: fold.Accumulator
    solver: SolverStats


@functools.cache
def template(options: Options = Options()) -> Template:
    """The baseline as the Warp engine's template, with `options`."""
    # The cup contact sensors alone: Warp computes every sensor of the model at every step, and the
    # step reads no other (the same floats as with all of mujoco_c's, on Warp's CPU device).
    physics = mujoco_c.instrument(spec.mujoco_c_spec(Design.baseline(), 90.0), groups=("cup_force",))
    for name, value in options._replace(graph_mode=None)._asdict().items():
        if value is not None:
            enum, prefix = ENUM_OPTIONS.get(name, (None, ""))
            setattr(physics.option, name, value if enum is None else getattr(enum, prefix + value.upper()))
    host = physics.compile()
    graph_mode = None if options.graph_mode is None else wp.JaxCallableGraphMode[options.graph_mode.upper()]
    base, base_idx = mjx_engine.template()
    suction = np.array(
        [mujoco.mj_name2id(host, mujoco.mjtObj.mjOBJ_ACTUATOR, spec.name(leg, "suction")) for leg in range(ik.N_LEGS)]
    )
    return Template(
        host,
        mjx.put_model(host, impl="warp", graph_mode=graph_mode),
        base,
        base_idx,
        spec.index(host),
        suction,
        mujoco_c.sensor_layout(host)["cup_force"],
    )


def world_sizes(m: mujoco.MjModel) -> tuple[int, int]:
    """(contacts, constraint rows) one world can need at most: its wall pairs' contacts, and
    their rows (condim each, elliptic cones) plus one per limited joint."""
    contacts = np.array([PLANE_CONTACTS[mujoco.mjtGeom(m.geom_type[g])] for g in m.pair_geom2])
    return int(contacts.sum()), int((contacts * m.pair_dim).sum() + m.jnt_limited.sum())


def make_data(t: Template, n_worlds: int) -> mjx.Data:
    """One world's Data (the vmap broadcasts it), its contact pool sized for n_worlds."""
    contacts, rows = world_sizes(t.host)
    return mjx.make_data(t.host, impl="warp", naconmax=contacts * n_worlds, njmax=rows)


def world_model(t: Template, p: Params, inclination_deg) -> mjx.Model:
    """One world's Warp model: the design's fields from mjx_model.model_fields, its climb angle's gravity."""
    built = mjx_model.model_fields(t.base, t.base_idx, p)
    fields = {name: getattr(built, name) for name in WORLD_FIELDS}
    fields["geom_aabb"] = built.geom_aabb.reshape(-1, 2, 3)  # (centre, half-sizes): Warp's layout
    for name in SERVO_FIELDS:
        servos = getattr(built, name)[t.base_idx.servo_actuators]
        fields[name] = getattr(t.warp, name).at[t.idx.servo_actuators].set(servos)
    fields["actuator_gainprm"] = fields["actuator_gainprm"].at[t.suction, 0].set(adhesion.cup_force_n(p))
    return mjx_rollout.inclined(t.warp.replace(**fields), inclination_deg)


def initial_state(t: Template, mx: mjx.Model, data: mjx.Data, p: Params, cfg: RunConfig) -> State:
    """The export's start (qpos0, legs at the first IK targets; mujoco_c.start), cups at full vacuum."""
    angles = ik.solve_legs(p, mjx_rollout.gait_command(p, 0.0, cfg).feet)
    qpos = mx.qpos0.at[t.idx.leg_qpos.reshape(-1)].set(angles.theta.reshape(-1))
    vacuum = jnp.ones(ik.N_LEGS)
    data = mjx.forward(mx, data.replace(qpos=qpos, ctrl=jnp.concatenate([angles.theta.reshape(-1), vacuum])))
    acc = fold.initial_accumulator(data.site_xpos[t.idx.cup_sites], angles.reachable)
    zero = jnp.zeros((), jnp.int32)
    return State(data, vacuum, acc, SolverStats(zero, zero, zero, zero))


def cup_force(t: Template, d: mjx.Data) -> jnp.ndarray:
    """(4, 3) the wall's force on each cup in the wall's contact frame (normal, tangent1,
    tangent2), from its sensor's net force on the wall, as mujoco_c.recording reads it."""
    net = d.sensordata[t.cup_force].reshape(ik.N_LEGS, 3)
    return -net @ jnp.asarray(mujoco_c.WALL_FRAME.T, net.dtype)


def step(t: Template, mx: mjx.Model, p: Params, cfg: RunConfig, state: State, i) -> tuple[State, fold.Trace]:
    """One physics step at step index i, observed and folded as the MJX engine's step does: the new
    state and its trace row (mjx_rollout.step's)."""
    time_s = i * spec.TIMESTEP_S
    d, vacuum, acc, solver = state
    cmd = mjx_rollout.gait_command(p, time_s, cfg, d.xpos[t.idx.torso_body][:2])
    angles = ik.solve_legs(p, cmd.feet)
    mx = mx.replace(opt=mx.opt.replace(gravity=mx.opt.gravity * gait.let_go(time_s)))
    # The adhesion actuators pull with the vacuum of the step's start, as the MJX engine's wrench.
    ctrl = jnp.concatenate([angles.theta.reshape(-1), vacuum])
    d = mjx.step(mx, mjx_private.clear_overflow(d).replace(ctrl=ctrl))

    idx = t.idx
    faces = d.site_xpos[idx.cup_sites]
    axis_cos = d.site_xmat[idx.cup_sites][:, 2, 2]
    obs = Observation(
        t=time_s,
        torso_pos=d.xpos[idx.torso_body],
        torso_up=d.xmat[idx.torso_body][2, 2],
        torso_yaw=fold.torso_yaw(d.qpos[3:7]),
        finite=jnp.all(jnp.isfinite(d.qpos)),
        servo_force=d.actuator_force[idx.servo_actuators],
        servo_speed=d.qvel[idx.leg_dof.reshape(-1)],
        faces=faces,
        axis_cos=axis_cos,
        cup_force=cup_force(t, d),
        applied=vacuum * adhesion.cup_force_n(p),
        vacuum=adhesion.update_vacuum(
            p, vacuum, cmd.valve_open, fold.sealed_on_wall(p, faces, axis_cos), spec.TIMESTEP_S
        ),
        valve_open=cmd.valve_open,
        loaded=cmd.loaded,
        body_xy=cmd.body_xy,
        reachable=angles.reachable,
    )
    acc, attached, watts = fold.accumulate(p, cfg, acc, obs)
    niter = mjx_private.solver_iterations(d)
    limited, overflow = mjx_private.overflow(d)
    solver = SolverStats(
        solver.iterations + niter,
        jnp.maximum(solver.max_iterations, niter),
        solver.limited_steps + limited,
        solver.overflow | overflow,
    )
    return State(d, obs.vacuum, acc, solver), fold.trace_row(obs, attached, watts)


def rollout_world(t: Template, data: mjx.Data, p: Params, inclination_deg, cfg: RunConfig):
    """One robot at one inclination: (metrics dict of scalars, SolverStats, fold.Trace or None without
    cfg.trace_every)."""
    mx = world_model(t, p, inclination_deg)
    state, trace = mjx_rollout.scan_steps(
        lambda s, i: step(t, mx, p, cfg, s, i), initial_state(t, mx, data, p, cfg), cfg
    )
    return fold.summarize(p, state.acc, *fold.window(p, cfg)), state.solver, trace


@functools.cache
def batched_rollout(cfg: RunConfig, options: Options = Options()):
    """jit of (data, params with leaves (w,), inclinations (w,)) -> (metrics (w,), SolverStats (w,),
    fold.Trace (w, rows, ...) or None): the one vmap, over flat worlds; `data` is make_data's one
    world, with a pool for w."""
    one = functools.partial(rollout_world, template(options), cfg=cfg)
    return jax.jit(jax.vmap(one, in_axes=(None, 0, 0)))


def run_worlds(designs: list[Design], inclinations_deg, cfg: RunConfig, options: Options = Options()):
    """Every design at every inclination as world w = design * k + inclination (k inclinations):
    (metrics dict of numpy (n * k,), SolverStats of numpy (n * k,), fold.Trace of numpy (n * k, rows,
    ...) or None)."""
    angles = np.asarray(inclinations_deg, np.float32).reshape(-1)
    params = Params.from_designs([d for d in designs for _ in angles])
    data = make_data(template(options), len(designs) * len(angles))
    out, stats, trace = batched_rollout(cfg, options)(data, params, jnp.asarray(np.tile(angles, len(designs))))
    out, stats, trace = jax.tree.map(np.asarray, (out, stats, trace))
    if stats.overflow.any():
        raise RuntimeError(
            f"MuJoCo Warp overflow bits {np.unique(stats.overflow[stats.overflow != 0])}: "
            "raise naconmax or njmax (world_sizes), or opt.contact_sensor_maxmatch"
        )
    return out, stats, trace


def simulate_batch(
    designs: list[Design], inclinations_deg, cfg: RunConfig = RunConfig(), *, threads: int | None = None, devices=None
):
    """The engine interface on MuJoCo Warp: (metrics dict of numpy arrays (n_designs,
    n_inclinations), fold.Trace with leaves (n_designs, n_inclinations, rows, ...), or None without
    cfg.trace_every); threads and devices are the other engines' options and not read
    (engines.Engine)."""
    designs = list(designs)
    refuse_obstacles(designs, "warp")
    k = np.asarray(inclinations_deg).size
    out, _, trace = run_worlds(designs, inclinations_deg, cfg)
    mine = lambda v: v.reshape(len(designs), k, *v.shape[1:])  # noqa: E731
    return {key: mine(v) for key, v in out.items()}, (None if trace is None else jax.tree.map(mine, trace))


def bench_run(designs: list[Design], inclination_deg: float, n_steps: int, options: dict | None = None) -> dict:
    """Times benchmark.mjx_run's run (its designs around the baseline at its inclination, `n_steps`
    steps measured from the first) on Warp with Options `options`."""
    options = Options(**(options or {}))
    t = template(options)
    cfg = RunConfig(duration_s=n_steps * spec.TIMESTEP_S, warmup_cycles=0)
    batch = len(designs)
    params = Params.from_designs(designs)
    angles = jnp.full((batch,), inclination_deg, jnp.float32)
    data = make_data(t, batch)
    start = time.perf_counter()
    compiled = batched_rollout(cfg, options).lower(data, params, angles).compile()
    compile_s = time.perf_counter() - start
    start = time.perf_counter()
    jax.block_until_ready(compiled(data, params, angles))  # Warp's kernel compiles (and graph capture)
    first_run_s = time.perf_counter() - start
    start = time.perf_counter()
    out, stats, _ = jax.block_until_ready(compiled(data, params, angles))
    run_s = time.perf_counter() - start
    memory = compiled.memory_analysis()
    per_world = (
        None
        if memory is None
        else (memory.temp_size_in_bytes + memory.argument_size_in_bytes + memory.output_size_in_bytes) / batch
    )
    contacts, rows = world_sizes(t.host)
    return {
        "engine": "warp",
        "device": str(jax.devices()[0].device_kind),
        "batch": batch,
        "steps": n_steps,
        "compile_s": compile_s,
        "first_run_s": first_run_s,
        "run_s": run_s,
        "steps_per_s": batch * n_steps / run_s,
        "evals_per_s": batch / run_s,
        "bytes_per_world": per_world,
        "solver_iterations_mean": float(np.mean(stats.iterations) / n_steps),
        "solver_iterations_max": int(np.max(stats.max_iterations)),
        "limited_step_fraction": float(np.mean(stats.limited_steps) / n_steps),
        "overflow": int(np.bitwise_or.reduce(np.asarray(stats.overflow))),
        "naconmax": contacts * batch,
        "njmax": rows,
        "finite_fraction": float(np.mean(out["finite"])),
        "options": {k: v for k, v in options._asdict().items() if v is not None},
    }
