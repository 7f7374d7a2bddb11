"""The MuJoCo C engine (`mujoco.rollout`, a thread per core) and its recording bridge to the shared fold.

On a CPU, MuJoCo C steps this robot about ten times faster than MJX. Every design x
inclination runs the export's physics (spec.mujoco_c_spec: native adhesion actuators,
MuJoCo's own solver budget; the start pose of `start`) with the gait precomputed
(open_loop.py; all cups held for cfg.hold), one rollout thread per core, and the MJX
rollout's closed-loop vacuum: the seal judged from each cup's face and the vacuum stepped
from it every SEAL_STEPS steps (`closed_loop`).
The metrics are the MJX ones: what each step leaves is recorded (`Recording`, from sensors
or from mjData by `observe`), turned into fold.Observation rows (`observations`) and folded
by the same fold.accumulate and fold.summarize (`recorded_metrics`). An export's replay
(export/replay.py) goes through the same bridge.

`mujoco.rollout` keeps the model fixed, so the let-go gravity ramp (gravity x s(t), s from
0 to 1 over GRAVITY_RAMP_S) is applied as forces: the model keeps full gravity and every
body gets -(1 - s) m g at its centre of mass through xfrc_applied, part of each step's
controls. What `observe` reads from mjData comes from sensors on a copy of the model
(they do not act on the physics) and from the recorded state.
"""

from __future__ import annotations

import copy
import functools
import os
from typing import Iterator, NamedTuple

import jax
import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from wallbot_mjx.engines import fold
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.engines.open_loop import OpenLoop, open_loop
from wallbot_mjx.robot import adhesion, gait, ik, spec
from wallbot_mjx.robot.design import Design, Params

CONTROL_SPEC = mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_XFRC_APPLIED
STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS  # what mujoco.rollout records after each step
# The vacuum follows the seal every SEAL_STEPS steps (10 ms, the leak time constant of a lifted
# lip): mujoco.rollout keeps its controls open loop, so the runs stop that often to update them.
SEAL_STEPS = 5
CHUNK_BYTES = 1 << 30  # rollout buffers (controls, states, sensors) of one batch of runs
# MuJoCo's contact frame on the wall plane (world-fixed, unrotated), rows normal, tangent1,
# tangent2: the frame of observe's efc rows. load_factor reads only the normal and
# the tangential magnitude, so any wall-tangent basis gives the MJX metrics; this one also
# makes the recording equal the replay's (tests/test_engine_c.py).
WALL_FRAME = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])

_OBJ, _SENS = mujoco.mjtObj, mujoco.mjtSensor
_NETFORCE = 3  # contact sensor reduction: the net force of all matching contacts, world frame
_CONTACT_PRM = [1 << int(mujoco.mjtConDataField.mjCONDATA_FORCE), _NETFORCE, 1]  # data, reduce, num
BYTES_PER_STEP = 2_800  # of one run: controls, state and sensors in float64, observations in float32


def _sensor_groups() -> list[tuple[str, list[tuple]]]:
    """(field, sensors) in the order `instrument` adds them; a sensor is (type, objtype, objname)."""
    legs = range(ik.N_LEGS)
    cups = lambda kind, obj, part: [(kind, obj, spec.name(leg, part)) for leg in legs]  # noqa: E731
    return [
        ("torso_pos", [(_SENS.mjSENS_FRAMEPOS, _OBJ.mjOBJ_XBODY, "torso")]),
        ("torso_axis", [(_SENS.mjSENS_FRAMEZAXIS, _OBJ.mjOBJ_XBODY, "torso")]),
        ("servo_force", [(_SENS.mjSENS_ACTUATORFRC, _OBJ.mjOBJ_ACTUATOR, spec.name(leg, joint))
                         for leg in legs for joint in spec.JOINTS]),  # leg-major, as Index.servo_actuators
        ("faces", cups(_SENS.mjSENS_FRAMEPOS, _OBJ.mjOBJ_SITE, "cup_face")),
        ("face_axes", cups(_SENS.mjSENS_FRAMEZAXIS, _OBJ.mjOBJ_SITE, "cup_face")),
        # Each cup's subtree (cup and seal geoms) against the wall: the contacts observe sums.
        ("cup_force", cups(_SENS.mjSENS_CONTACT, _OBJ.mjOBJ_XBODY, "cup")),
    ]


def instrument(spec: mujoco.MjSpec) -> mujoco.MjSpec:
    """A copy of a scene spec with the sensors `recording` reads (the physics is the scene's)."""
    spec = spec.copy()
    for field, sensors in _sensor_groups():
        for k, (kind, obj, name) in enumerate(sensors):
            sensor = spec.add_sensor(name=f"rec_{field}_{k}", type=kind, objtype=obj, objname=name)
            if kind == _SENS.mjSENS_CONTACT:
                sensor.reftype, sensor.refname, sensor.intprm[:3] = _OBJ.mjOBJ_GEOM, "wall", _CONTACT_PRM
    return spec


def sensor_layout(m: mujoco.MjModel) -> dict[str, slice]:
    """Where each sensor group of `instrument` lies in sensordata."""
    out = {}
    for field, sensors in _sensor_groups():
        first, last = m.sensor(f"rec_{field}_0"), m.sensor(f"rec_{field}_{len(sensors) - 1}")
        out[field] = slice(int(first.adr[0]), int(last.adr[0] + last.dim[0]))
    return out


def scene(design: Design, inclination_deg: float) -> mujoco.MjModel:
    """The export's physics (spec.mujoco_c_spec, the export's scene without its visuals), instrumented."""
    m = instrument(spec.mujoco_c_spec(design, inclination_deg)).compile()
    # A diverging run goes NaN and counts as fallen, as in MJX, instead of MuJoCo restarting it.
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
    return m


def at_inclination(m: mujoco.MjModel, inclination_deg: float) -> mujoco.MjModel:
    """A copy of a scene with the gravity of another climb angle (spec.gravity's float32)."""
    m = copy.copy(m)
    m.opt.gravity[:] = np.asarray(spec.gravity(inclination_deg), np.float64)
    return m


def start(m: mujoco.MjModel, servo: np.ndarray) -> mujoco.MjData:
    """The one start state of every MuJoCo C run (engine, replay, benchmark, and the export's
    `start` keyframe): qpos0 (the body at its stand-off, level; cups at rest) with the legs at
    the gait's first servo targets `servo` (16,), after mj_forward."""
    d = mujoco.MjData(m)
    d.qpos[spec.index(m).leg_qpos.reshape(-1)] = servo
    mujoco.mj_forward(m, d)
    return d


def start_state(m: mujoco.MjModel, servo: np.ndarray) -> tuple[np.ndarray, tuple]:
    """`start` as mujoco.rollout's STATE_SPEC vector, and its Recording row (observe)."""
    d = start(m, servo)
    state = np.empty(mujoco.mj_stateSize(m, STATE_SPEC))
    mujoco.mj_getState(m, d, state, STATE_SPEC)
    return state, observe(m, d, spec.index(m))


def play(m: mujoco.MjModel, d: mujoco.MjData, ctrl, gravity_scale, gravity) -> Iterator[int]:
    """Plays the gait: before step i, ctrl row i and gravity * gravity_scale[i]; yields i after it."""
    gravity = np.asarray(gravity, np.float64)
    for i in range(len(ctrl)):
        d.ctrl[:] = ctrl[i]
        m.opt.gravity[:] = gravity * gravity_scale[i]
        mujoco.mj_step(m, d)
        yield i


def controls(m: mujoco.MjModel, ctrl: np.ndarray, gravity_scale: np.ndarray) -> np.ndarray:
    """(n, nu + 6 nbody) CONTROL_SPEC rows: ctrl (n, nu), then each body's xfrc_applied
    -(1 - s) m g (force at the centre of mass, no torque) for gravity_scale s (n,)."""
    weight = m.body_mass[:, None] * m.opt.gravity  # (nbody, 3)
    xfrc = np.zeros((len(ctrl), m.nbody, 6))
    xfrc[:, :, :3] = -(1.0 - np.asarray(gravity_scale, np.float64))[:, None, None] * weight
    return np.concatenate([ctrl, xfrc.reshape(len(ctrl), -1)], axis=1)


def recording(m: mujoco.MjModel, first: tuple, state: np.ndarray, sensordata: np.ndarray) -> Recording:
    """The Recording of one rollout: `first` (observe at the start), then
    the STATE_SPEC rows (n, nstate) and sensor rows (n, nsensordata) after each step.

    The sensors are evaluated inside each step, as observe reads mjData after it;
    finite and servo_speed read the state after the step's integration, as it does."""
    n, s, at = len(state), sensor_layout(m), mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_TIME)
    qpos, qvel = state[:, at:at + m.nq], state[:, at + m.nq:at + m.nq + m.nv]
    net = sensordata[:, s["cup_force"]].reshape(n, ik.N_LEGS, 3)
    rows = Recording(
        torso_pos=sensordata[:, s["torso_pos"]], torso_up=sensordata[:, s["torso_axis"]][:, 2],
        finite=np.isfinite(qpos).all(axis=1), servo_force=sensordata[:, s["servo_force"]],
        servo_speed=qvel[:, spec.index(m).leg_dof.reshape(-1)],
        face_pos=sensordata[:, s["faces"]].reshape(n, ik.N_LEGS, 3),
        axis_cos=sensordata[:, s["face_axes"]].reshape(n, ik.N_LEGS, 3)[..., 2],
        # The sensor reports the cup's force on the wall; the wall's on the cup, in its frame.
        cup_force=-net @ WALL_FRAME.T, torso_quat=qpos[:, 3:7])
    return Recording(*(np.concatenate([np.asarray(a)[None], b]) for a, b in zip(first, rows)))


def roll(runner: mj_rollout.Rollout, models: list[mujoco.MjModel], states: np.ndarray, control: np.ndarray,
         datas: list[mujoco.MjData]) -> tuple[np.ndarray, np.ndarray]:
    """mujoco.rollout of runs (B,) from STATE_SPEC states (B, nstate) under CONTROL_SPEC rows
    (B, n, ncontrol): (states (B, n, nstate), sensordata (B, n, nsensordata)) after each step."""
    return runner.rollout(models, datas, states, control, control_spec=CONTROL_SPEC, nstep=control.shape[1])


@functools.cache
def _metrics_batch(cfg: RunConfig):
    """jit of (params (B,), start faces (B, 4, 3), observations (B, n, ...)) -> (metrics (B,), trace
    (B, rows, ...) or None)."""
    return jax.jit(jax.vmap(lambda p, faces, steps: fold.fold_steps(p, cfg, faces, steps)),
                   compiler_options=fold.HOST_COMPILE)


def _pad(tree, size: int):
    """Leaves (B, ...) -> (size, ...), repeating the last row: one metrics compile per chunk shape."""
    return jax.tree.map(lambda x: np.concatenate([x, np.repeat(x[-1:], size - len(x), axis=0)]), tree)


def simulate_batch(designs: list[Design], inclinations_deg, cfg: RunConfig = RunConfig(),
                   threads: int | None = None):
    """The engine: every design at every inclination on `threads` (default: every core this process
    may run on, so that sweeps run side by side under taskset each get their own): (metrics dict of
    numpy arrays (n_designs, n_inclinations), fold.Trace with leaves (n_designs, n_inclinations,
    rows, ...), or None without cfg.trace_every)."""
    designs = list(designs)
    angles = np.asarray(inclinations_deg, np.float32).reshape(-1)  # as simulate_batch passes them
    # A chunk's runs share their MjData, so their models one layout: an obstacle adds geometry.
    by_obstacle = {}
    for d in dict.fromkeys(designs):  # the sweep pads a batch with copies
        by_obstacle.setdefault(d.obstacle, []).append(d)
    unique = [d for group in by_obstacle.values() for d in group]
    chunk = max(1, min(len(unique), CHUNK_BYTES // (len(angles) * cfg.n_steps * BYTES_PER_STEP)))
    with mj_rollout.Rollout(nthread=threads or len(os.sched_getaffinity(0))) as runner:
        parts = [_chunk(runner, group[i:i + chunk], angles, cfg, chunk)
                 for group in by_obstacle.values() for i in range(0, len(group), chunk)]
    position = {d: i for i, d in enumerate(unique)}
    rows = np.array([position[d] for d in designs], int)
    metrics, traces = zip(*parts)
    trace = jax.tree.map(lambda *each: np.concatenate(each)[rows], *traces) if cfg.trace_every else None
    return {k: np.concatenate([part[k] for part in metrics])[rows] for k in metrics[0]}, trace


def _chunk(runner: mj_rollout.Rollout, designs: list[Design], angles: np.ndarray, cfg: RunConfig, size: int):
    """(metrics (n_designs, n_angles), trace (n_designs, n_angles, rows, ...) or None) of designs at
    angles (k,), their metrics in a batch padded to `size` designs."""
    k = len(angles)
    params = [Params.from_designs(d) for d in designs]
    tables = [open_loop(p, cfg.n_steps, cfg.hold) for p in params]
    bases = [scene(d, float(angles[0])) for d in designs]
    starts = [start_state(m, table.servo[0]) for m, table in zip(bases, tables)]
    models = [at_inclination(m, angle) for m in bases for angle in angles]  # run i is design i // k
    runs = [i // k for i in range(len(models))]
    control = np.stack([controls(m, tables[j].ctrl, tables[j].gravity_scale) for m, j in zip(models, runs)])
    run_params = Params.from_designs([designs[j] for j in runs])
    first = [starts[j][1] for j in runs]
    feedback = not cfg.hold and any(float(p.foothold_feedback) > 0 for p in params)
    states, sensordata, vacuum = closed_loop(runner, models, np.stack([starts[j][0] for j in runs]), control,
                                             run_params, np.stack([tables[j].valve_open for j in runs]),
                                             np.stack([f[5] for f in first]), np.stack([f[6] for f in first]),
                                             feedback)
    observed = [observations(params[j], tables[j], recording(m, first[i], states[i], sensordata[i]), vacuum[i])
                for i, (m, j) in enumerate(zip(models, runs))]
    stacked = jax.tree.map(lambda *each: np.stack(each), *observed)
    out, trace = _metrics_batch(cfg)(*_pad((run_params, *stacked), size * k))

    def mine(v):  # the padded runs dropped, (designs x angles, ...) -> (designs, angles, ...)
        return np.asarray(v)[: len(models)].reshape(len(designs), k, *np.shape(v)[1:])

    return {key: mine(v) for key, v in out.items()}, (None if trace is None else jax.tree.map(mine, trace))


def closed_loop(runner: mj_rollout.Rollout, models: list[mujoco.MjModel], start: np.ndarray, control: np.ndarray,
                params: Params, valve_open: np.ndarray, faces: np.ndarray, axis_cos: np.ndarray,
                feedback: bool = False):
    """mujoco.rollout of runs (R,) with the MJX rollout's closed-loop vacuum: every SEAL_STEPS
    steps the rollout stops, each cup's seal is judged from its face (adhesion.sealed on the
    recorded geometry) and its vacuum stepped through the next SEAL_STEPS steps from it
    (adhesion.update_vacuum), written into the suction columns of `control` (R, n, ncontrol),
    a CONTROL_SPEC table whose servo and gravity columns are the gait's. With `feedback` the
    servo columns are made the same way from the body's measured place (gait.command's
    foothold feedback). valve_open (R, n, 4); faces (R, 4, 3), axis_cos (R, 4) at the start.
    Returns (states (R, n, nstate), sensordata (R, n, nsensordata), vacuum (R, n + 1, 4): during
    each step and after the last)."""
    n = control.shape[1]
    suction = slice(models[0].nu - ik.N_LEGS, models[0].nu)  # the adhesion actuators come last
    layout = sensor_layout(models[0])
    datas = [mujoco.MjData(models[0]) for _ in range(runner.nthread)]
    states = np.empty((len(models), n, mujoco.mj_stateSize(models[0], STATE_SPEC)))
    sensordata = np.empty((len(models), n, models[0].nsensordata))
    vacuum = np.empty((len(models), n + 1, ik.N_LEGS))
    vacuum[:, 0] = 1.0  # powered up attached, as the MJX rollout starts
    torso_xy = np.zeros((len(models), 2))  # the body starts where the gait has it
    state = start
    for c in range(0, n, SEAL_STEPS):
        rows = slice(c, min(c + SEAL_STEPS, n))
        is_sealed = np.asarray(_sealed(params, faces, axis_cos))
        during, after = _vacuum_steps(params, vacuum[:, c], valve_open[:, rows], is_sealed)
        vacuum[:, rows], vacuum[:, rows.stop] = during, after
        control[:, rows, suction] = during
        if feedback:
            control[:, rows, :suction.start] = _servo_steps(params, np.arange(rows.start, rows.stop) * spec.TIMESTEP_S,
                                                            torso_xy)
        states[:, rows], sensordata[:, rows] = roll(runner, models, state, control[:, rows], datas)
        state = states[:, rows.stop - 1]
        last = sensordata[:, rows.stop - 1]
        faces = last[:, layout["faces"]].reshape(len(models), ik.N_LEGS, 3)
        axis_cos = last[:, layout["face_axes"]].reshape(len(models), ik.N_LEGS, 3)[..., 2]
        torso_xy = last[:, layout["torso_pos"]][:, :2]
    return states, sensordata, vacuum


@functools.partial(jax.jit, compiler_options=fold.HOST_COMPILE)
def _servo_steps(params: Params, times, torso_xy):
    """Runs (R,): the servo targets (R, k, 16) at `times` (k,) of the gait with foothold feedback
    from the body's measured place torso_xy (R, 2), as the MJX rollout computes them."""
    def one(p, xy):
        def at(t):
            cmd = gait.command(p, t, xy - gait.planned_body_xy(p, t))
            return ik.solve_legs(p, cmd.feet).theta.reshape(-1)
        return jax.vmap(at)(times)

    return jax.vmap(one)(params, torso_xy)


@functools.partial(jax.jit, compiler_options=fold.HOST_COMPILE)
def _sealed(params: Params, faces, axis_cos):
    """Runs (R,): whether each cup seals, (R, 4), from its face (R, 4, 3) on the design's wall (fold.sealed_on_wall)."""
    return jax.vmap(fold.sealed_on_wall)(params, faces, axis_cos)


@functools.partial(jax.jit, compiler_options=fold.HOST_COMPILE)
def _vacuum_steps(params: Params, vacuum, valve_open, is_sealed):
    """Runs (R,): vacuum (R, 4) stepped through valve_open (R, k, 4) with the seal is_sealed (R, 4)
    held: (vacuum during each step (R, k, 4), after them (R, 4))."""
    def one(p, v, valves, seal):
        after, during = jax.lax.scan(lambda v, valve: (adhesion.update_vacuum(p, v, valve, seal, spec.TIMESTEP_S), v),
                                     v, valves)
        return during, after

    return jax.vmap(one)(params, vacuum, valve_open, is_sealed)


class Recording(NamedTuple):
    """The state at the start (row 0) and after each physics step (row i + 1), rows (n + 1, ...)."""

    torso_pos: np.ndarray  # (n, 3)
    torso_up: np.ndarray  # (n,) z of the body's normal
    finite: np.ndarray  # (n,)
    servo_force: np.ndarray  # (n, 16)
    servo_speed: np.ndarray  # (n, 16)
    face_pos: np.ndarray  # (n, 4, 3)
    axis_cos: np.ndarray  # (n, 4) cup axis . wall normal
    cup_force: np.ndarray  # (n, 4, 3) contact-frame force summed over each cup's contacts
    torso_quat: np.ndarray  # (n, 4) the body's free-joint quaternion


def observe(m: mujoco.MjModel, d: mujoco.MjData, idx: spec.Index) -> tuple:
    """One Recording row, as mjx_rollout.step reads it from mjx.Data."""
    con = d.contact
    active = con.dist < con.includemargin
    rows = d.efc_force[con.efc_address[:, None] + np.arange(3)] if d.ncon else np.zeros((0, 3))
    cup_force = np.zeros((ik.N_LEGS, 3))
    for leg in range(ik.N_LEGS):
        mine = np.isin(con.geom, [idx.cup_geoms[leg], idx.seal_geoms[leg]]).any(axis=1) & active
        cup_force[leg] = rows[mine].sum(axis=0)
    return (d.xpos[idx.torso_body].copy(), d.xmat[idx.torso_body][8], np.isfinite(d.qpos).all(),
            d.actuator_force[idx.servo_actuators].copy(), d.qvel[idx.leg_dof.reshape(-1)].copy(),
            d.site_xpos[idx.cup_sites].copy(), d.site_xmat[idx.cup_sites][:, 8].copy(), cup_force, d.qpos[3:7].copy())


def observations(p: Params, table: OpenLoop, rec: Recording, vacuum: np.ndarray | None = None
                 ) -> tuple[np.ndarray, fold.Observation]:
    """What recorded_metrics reads: the cup faces at the start (4, 3) and one Observation per
    step (leaves with a leading (n,) axis), in the rollout's float32. vacuum (n + 1, 4): the
    cups' vacuum during each step and after the last; by default the table's (open loop, as
    gait.csv plays it)."""
    if vacuum is None:
        last = adhesion.update_vacuum(p, table.vacuum[-1], table.valve_open[-1], table.valve_open[-1], spec.TIMESTEP_S)
        vacuum = np.concatenate([table.vacuum, np.asarray(last)[None]])
    # The rollout applies the vacuum of the step's start and judges holding by the one after it.
    now = Recording(*(x[1:] for x in rec))  # after each step
    steps = fold.Observation(
        t=table.time_s, torso_pos=now.torso_pos, torso_up=now.torso_up, torso_yaw=fold.torso_yaw(now.torso_quat),
        finite=now.finite,
        servo_force=now.servo_force, servo_speed=now.servo_speed, faces=now.face_pos, axis_cos=now.axis_cos,
        cup_force=now.cup_force, applied=vacuum[:-1] * float(adhesion.cup_force_n(p)), vacuum=vacuum[1:],
        valve_open=table.valve_open, loaded=table.loaded, body_xy=table.body_xy,
        reachable=table.reachable)
    as_rollout = lambda x: np.asarray(x, np.float32 if x.dtype.kind == "f" else x.dtype)  # noqa: E731
    return as_rollout(rec.face_pos[0]), jax.tree.map(as_rollout, steps)


@functools.partial(jax.jit, static_argnums=1, compiler_options=fold.HOST_COMPILE)
def recorded_metrics(p: Params, cfg: RunConfig, faces, steps: fold.Observation) -> dict:
    """fold.summarize of one run from observations(): the same fold.accumulate as the MJX rollout."""
    return fold.fold_steps(p, cfg._replace(trace_every=0), faces, steps)[0]


