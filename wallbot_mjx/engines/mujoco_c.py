"""The MuJoCo C engine (`mujoco.batch.Batch`, a thread per core) and its recording bridge to the shared fold.

On a CPU, MuJoCo C steps this robot about ten times faster than MJX. Every design x
inclination runs the export's physics (spec.mujoco_c_spec: native adhesion actuators,
MuJoCo's own solver budget; the start pose of `start`) with the gait precomputed
(open_loop.py, one batched call for a chunk of designs; all cups held for cfg.hold) and the
MJX rollout's closed-loop vacuum (`closed_loop`).

No design is compiled. The designs of one topology (spec.topology: a flat wall, a raised
obstacle, a crack) share one compiled template (`template`); each run is a simulation of one
Batch whose design-dependent fields are expanded per simulation (Batch.expand) and filled
from the field builder the MJX engine reads too (fields.assignments), with its climb
angle's opt.gravity, and Batch.set_const derives the rest as the compiler does. Every field
that differs between the compiled scenes of one topology is among them, obstacle boxes
included (tests/test_engine_c.py), so no topology needs Batch.set_models: a run is its
design's own compiled scene up to the builder's float32 rounding.

The closed loop has no per-step Python: every SEAL_STEPS steps one Batch.rollout of every
run (of each half of a chunk: two run side by side, `_chunk`) records its sensors alone into a
preallocated buffer, and the seals (fold.seals)
and vacuums (adhesion.vacuum_steps) of all runs are stepped in numpy from what they recorded;
only foothold feedback (gait.command's IK) calls JAX there. The metrics are the MJX ones: the
sensor rows (`Recording`) become fold.Observation rows (`observations`), folded by the same
fold.accumulate and fold.summarize, in one jitted program vmapped over the runs. An export's
replay (export/replay.py) goes through the same bridge one run at a time (`recorded_metrics`),
reading mjData by `observe`.

The let-go gravity ramp (gravity x s(t), s from 0 to 1 over gait.GRAVITY_RAMP_S) is applied
as forces: the model keeps full gravity and every body gets -(1 - s) m g at its centre of
mass through xfrc_applied, part of each step's controls (`controls`) while the ramp lasts.
A run that goes NaN, or whose MuJoCo warnings rise (Batch.rollout stops such a simulation),
is recorded as not finite from then on: the fold counts it fallen, the sweep flags its row.
"""

from __future__ import annotations

import functools
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Iterator, NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import batch as mj_batch

from wallbot_mjx import HOST_COMPILE
from wallbot_mjx.engines import fields, fold
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.engines.open_loop import OpenLoop, open_loop
from wallbot_mjx.robot import adhesion, gait, ik, spec, terrain
from wallbot_mjx.robot.design import Design, Params

CONTROL_SPEC = mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_XFRC_APPLIED  # during the let-go ramp
# The vacuum follows the seal every SEAL_STEPS steps (10 ms, the leak time constant of a lifted
# lip): the rollout keeps its controls open loop, so the runs stop that often to update them.
SEAL_STEPS = 5
CHUNK_BYTES = 1 << 30  # what one chunk of runs holds: sensor rows, gait tables, the fold's inputs
MIN_BUCKET, BUCKET_STEP = 4, 16  # the batch sizes (of designs, of runs) the jitted setup and fold are compiled for
BYTES_PER_STEP = 1_200  # of one run: its sensor row and vacuum (float32), its share of the tables and the fold
# MuJoCo's contact frame on the wall plane (world-fixed, unrotated), rows normal, tangent1,
# tangent2: the frame of observe's efc rows. load_factor reads only the normal and
# the tangential magnitude, so any wall-tangent basis gives the MJX metrics; this one also
# makes the recording equal the replay's (tests/test_engine_c.py).
WALL_FRAME = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])

_OBJ, _SENS = mujoco.mjtObj, mujoco.mjtSensor
_NETFORCE = 3  # contact sensor reduction: the net force of all matching contacts, world frame
_CONTACT_PRM = [1 << int(mujoco.mjtConDataField.mjCONDATA_FORCE), _NETFORCE, 1]  # data, reduce, num


def _sensor_groups() -> list[tuple[str, list[tuple]]]:
    """(field, sensors) in the order `instrument` adds them; a sensor is (type, objtype, objname)."""
    legs = range(ik.N_LEGS)

    def cups(kind, obj, part):
        return [(kind, obj, spec.name(leg, part)) for leg in legs]

    def servos(kind, obj):  # leg-major, as Index.servo_actuators
        return [(kind, obj, spec.name(leg, joint)) for leg in legs for joint in spec.JOINTS]

    return [
        ("torso_pos", [(_SENS.mjSENS_FRAMEPOS, _OBJ.mjOBJ_XBODY, "torso")]),
        ("torso_axis", [(_SENS.mjSENS_FRAMEZAXIS, _OBJ.mjOBJ_XBODY, "torso")]),
        ("torso_quat", [(_SENS.mjSENS_FRAMEQUAT, _OBJ.mjOBJ_XBODY, "torso")]),
        ("servo_force", servos(_SENS.mjSENS_ACTUATORFRC, _OBJ.mjOBJ_ACTUATOR)),
        ("servo_speed", servos(_SENS.mjSENS_JOINTVEL, _OBJ.mjOBJ_JOINT)),
        ("faces", cups(_SENS.mjSENS_FRAMEPOS, _OBJ.mjOBJ_SITE, "cup_face")),
        ("face_axes", cups(_SENS.mjSENS_FRAMEZAXIS, _OBJ.mjOBJ_SITE, "cup_face")),
        # Each cup's subtree (cup and seal geoms) against the wall: the contacts observe sums.
        ("cup_force", cups(_SENS.mjSENS_CONTACT, _OBJ.mjOBJ_XBODY, "cup")),
    ]


def instrument(spec: mujoco.MjSpec, groups: tuple[str, ...] | None = None) -> mujoco.MjSpec:
    """Returns a copy of a scene spec with the sensors `recording` reads, or those of the groups
    named (`_sensor_groups`' fields); the physics is the scene's."""
    spec = spec.copy()
    for field, sensors in _sensor_groups():
        if groups is not None and field not in groups:
            continue
        for k, (kind, obj, name) in enumerate(sensors):
            sensor = spec.add_sensor(name=f"rec_{field}_{k}", type=kind, objtype=obj, objname=name)
            if kind == _SENS.mjSENS_CONTACT:
                sensor.reftype, sensor.refname, sensor.intprm[:3] = _OBJ.mjOBJ_GEOM, "wall", _CONTACT_PRM
    return spec


def sensor_layout(m: mujoco.MjModel) -> dict[str, slice]:
    """Returns where each sensor group that `instrument` gave the model lies in sensordata."""
    out = {}
    for field, sensors in _sensor_groups():
        if mujoco.mj_name2id(m, _OBJ.mjOBJ_SENSOR, f"rec_{field}_0") < 0:
            continue
        first, last = m.sensor(f"rec_{field}_0"), m.sensor(f"rec_{field}_{len(sensors) - 1}")
        out[field] = slice(int(first.adr[0]), int(last.adr[0] + last.dim[0]))
    return out


def scene(design: Design, inclination_deg: float) -> mujoco.MjModel:
    """Compiles the export's physics (spec.mujoco_c_spec, the export's scene without its visuals), instrumented."""
    m = instrument(spec.mujoco_c_spec(design, inclination_deg)).compile()
    # A diverging run goes NaN and counts as fallen, as in MJX, instead of MuJoCo restarting it.
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
    return m


class Template(NamedTuple):
    """The compiled scene every design of one topology runs on, with its fields' builder."""

    model: mujoco.MjModel  # `scene` of the first design of the topology seen; its numbers are overwritten
    idx: spec.Index
    layout: dict[str, slice]  # sensor_layout
    numbers: fields.BatchAssignments  # the fields of designs, with their vacuum rates and walls (Numbers)


class Numbers(NamedTuple):
    """What closed_loop reads of each design besides its model: leaves (n,), or (R, 1) for R runs."""

    rates: adhesion.VacuumRates
    band: terrain.Band


def _numbers(p: Params) -> Numbers:
    return Numbers(adhesion.vacuum_rates(p, spec.TIMESTEP_S), terrain.band(p))


_TEMPLATES: dict = {}
# The two halves of a chunk (`_chunk`) ask for their template at once: one builds it and its
# field program, the other waits for it (unlocked, both compiled their own: 4 s more).
_TEMPLATES_LOCK = threading.Lock()


def template(design: Design) -> Template:
    """Returns the template of `design`'s topology, compiled once a process.

    Keyed also by spec.mujoco_c_spec itself, so that a study that swaps it for a variant
    (benchmarks/lip_compliance.py) runs its variant."""
    key = (spec.topology(design), spec.mujoco_c_spec)
    with _TEMPLATES_LOCK:
        if key not in _TEMPLATES:
            m = scene(design, 90.0)
            idx = spec.index(m)
            _TEMPLATES[key] = Template(m, idx, sensor_layout(m), fields.BatchAssignments(m, idx, _numbers))
        return _TEMPLATES[key]


def start(m: mujoco.MjModel, servo: np.ndarray) -> mujoco.MjData:
    """Returns the one start state of every MuJoCo C run (engine, replay, benchmark, export's `start` keyframe).

    qpos0 (the body at its stand-off, level; cups at rest) with the legs at the gait's first servo
    targets `servo` (16,), after mj_forward. The engine's Batch does the same for every run at once
    (`_start`)."""
    d = mujoco.MjData(m)
    d.qpos[spec.index(m).leg_qpos.reshape(-1)] = servo
    mujoco.mj_forward(m, d)
    return d


def play(m: mujoco.MjModel, d: mujoco.MjData, ctrl, gravity_scale, gravity) -> Iterator[int]:
    """Plays the gait: before step i, ctrl row i and gravity * gravity_scale[i]; yields i after it.

    Args:
        m: the model (its opt.gravity is set at each step).
        d: the data, stepped in place.
        ctrl: (n, nu) the controls, a row a step.
        gravity_scale: (n,) the share of gravity at each step.
        gravity: (3,) full gravity, m/s^2.
    """
    gravity = np.asarray(gravity, np.float64)
    for i in range(len(ctrl)):
        d.ctrl[:] = ctrl[i]
        m.opt.gravity[:] = gravity * gravity_scale[i]
        mujoco.mj_step(m, d)
        yield i


def controls(body_mass: np.ndarray, gravity: np.ndarray, ctrl: np.ndarray, gravity_scale: np.ndarray) -> np.ndarray:
    """Builds the CONTROL_SPEC rows (..., n, nu + 6 nbody) of runs.

    Each row: ctrl, then each body's xfrc_applied -(1 - s) m g (force at the centre of mass, no
    torque) for gravity_scale s.

    Args:
        body_mass: (..., nbody) the runs' body masses m.
        gravity: (..., 3) the runs' gravity g.
        ctrl: (..., n, nu) the actuators' controls.
        gravity_scale: (n,) the share s of gravity at each step.
    """
    weight = body_mass[..., :, None] * gravity[..., None, :]  # (..., nbody, 3)
    lift = -(1.0 - np.asarray(gravity_scale, np.float64))[:, None, None] * weight[..., None, :, :]
    xfrc = np.concatenate([lift, np.zeros_like(lift)], axis=-1)  # (..., n, nbody, 6)
    return np.concatenate([ctrl, xfrc.reshape(*xfrc.shape[:-2], -1)], axis=-1)


class Recording(NamedTuple):
    """What the runs leave behind, rows (..., n, ...): from sensors after each step (the engine's),
    or from mjData at the start and after each step (`observe`, the replay's)."""

    torso_pos: np.ndarray  # (n, 3)
    torso_up: np.ndarray  # (n,) z of the body's normal
    finite: np.ndarray  # (n,)
    servo_force: np.ndarray  # (n, 16)
    servo_speed: np.ndarray  # (n, 16)
    face_pos: np.ndarray  # (n, 4, 3)
    axis_cos: np.ndarray  # (n, 4) cup axis . wall normal
    cup_force: np.ndarray  # (n, 4, 3) contact-frame force summed over each cup's contacts
    torso_quat: np.ndarray  # (n, 4) the body's orientation (its free joint's quaternion)


# The sensor groups observe reads after the step's integration (MJX's d.qvel and d.qpos after
# mjx.step); the others it reads from the step's own forward pass, as its sensors are computed.
AFTER_INTEGRATION = ("servo_speed", "torso_quat")
# The groups of the position and velocity stages: what the final mj_forward to mjSTAGE_VEL computes
# (in a Batch the others hold another run's values then), and what `finite` reads of a state.
STATE_GROUPS = ("torso_pos", "torso_axis", "torso_quat", "servo_speed", "faces", "face_axes")


def recording(layout: dict[str, slice], sensordata: np.ndarray, xp=np) -> Recording:
    """Returns the Recording (rows (..., n + 1, ...): the start, then after each step) of sensor rows.

    The sensor rows of `instrument` (..., n + 2, nsensordata): at the start (mj_forward), in each
    step (the sensors of its starting state), and of the final state (mj_forward to mjSTAGE_VEL).
    So row i + 1 reads the positions and forces of step i from its sensors, and the velocities,
    orientation and finiteness after its integration from step i + 1's, as observe reads mjData
    after mj_step. xp: numpy, or jax.numpy inside the engine's jitted fold."""
    lead = sensordata.shape[:-2]
    state = xp.concatenate([sensordata[..., layout[field]] for field in STATE_GROUPS], axis=-1)
    finite = xp.isfinite(state).all(axis=-1)

    def after(rows):  # (..., n + 2, ...) -> the start, then the state after each step: (..., n + 1, ...)
        return xp.concatenate([rows[..., :1, :], rows[..., 2:, :]], axis=-2)

    def group(field, *shape):
        rows = sensordata[..., layout[field]]
        return (after(rows) if field in AFTER_INTEGRATION else rows[..., :-1, :]).reshape(*lead, -1, *shape)

    # The sensor reports the cup's force on the wall; the wall's on the cup, in its frame.
    return Recording(
        torso_pos=group("torso_pos", 3),
        torso_up=group("torso_axis", 3)[..., 2],
        finite=after(finite[..., None])[..., 0],
        servo_force=group("servo_force", 16),
        servo_speed=group("servo_speed", 16),
        face_pos=group("faces", ik.N_LEGS, 3),
        axis_cos=group("face_axes", ik.N_LEGS, 3)[..., 2],
        cup_force=-group("cup_force", ik.N_LEGS, 3) @ WALL_FRAME.T,
        torso_quat=group("torso_quat", 4),
    )


def observe(m: mujoco.MjModel, d: mujoco.MjData, idx: spec.Index) -> Recording:
    """Returns one Recording row, as mjx_rollout.step reads it from mjx.Data."""
    con = d.contact
    active = con.dist < con.includemargin
    rows = d.efc_force[con.efc_address[:, None] + np.arange(3)] if d.ncon else np.zeros((0, 3))
    cup_force = np.zeros((ik.N_LEGS, 3))
    for leg in range(ik.N_LEGS):
        mine = np.isin(con.geom, [idx.cup_geoms[leg], idx.seal_geoms[leg]]).any(axis=1) & active
        cup_force[leg] = rows[mine].sum(axis=0)
    return Recording(
        torso_pos=d.xpos[idx.torso_body].copy(),
        torso_up=d.xmat[idx.torso_body][8],
        finite=np.isfinite(d.qpos).all(),
        servo_force=d.actuator_force[idx.servo_actuators].copy(),
        servo_speed=d.qvel[idx.leg_dof.reshape(-1)].copy(),
        face_pos=d.site_xpos[idx.cup_sites].copy(),
        axis_cos=d.site_xmat[idx.cup_sites][:, 8].copy(),
        cup_force=cup_force,
        torso_quat=d.qpos[3:7].copy(),
    )


def observations(
    p: Params, table: OpenLoop, rec: Recording, vacuum: np.ndarray | None = None, xp=np
) -> tuple[np.ndarray, fold.Observation]:
    """Returns what recorded_metrics reads, in the rollout's float32, of runs with leading axes (...).

    Args:
        p: the runs' designs, leaves (...).
        table: the gait table, rows (..., n, ...).
        rec: the Recording, rows (..., n + 1, ...) (the start, then after each step).
        vacuum: (..., n + 1, 4) the cups' vacuum during each step and after the last; by default
            the table's (open loop, as gait.csv plays it; one run).
        xp: as `recording`'s.

    Returns:
        (the cup faces at the start (..., 4, 3), one Observation per step (leaves (..., n, ...))).
    """
    if vacuum is None:
        last = adhesion.update_vacuum(p, table.vacuum[-1], table.valve_open[-1], table.valve_open[-1], spec.TIMESTEP_S)
        vacuum = np.concatenate([table.vacuum, np.asarray(last)[None]])
    at = (slice(None),) * (rec.finite.ndim - 1)  # the runs' axes, then the time axis
    # The rollout applies the vacuum of the step's start and judges holding by the one after it.
    now = Recording(*(x[(*at, slice(1, None))] for x in rec))  # after each step
    force = xp.asarray(adhesion.cup_force_n(p))[..., None, None]
    steps = fold.Observation(
        t=xp.broadcast_to(table.time_s, now.finite.shape),
        torso_pos=now.torso_pos,
        torso_up=now.torso_up,
        torso_yaw=xp.asarray(fold.torso_yaw(now.torso_quat)),
        finite=now.finite,
        servo_force=now.servo_force,
        servo_speed=now.servo_speed,
        faces=now.face_pos,
        axis_cos=now.axis_cos,
        cup_force=now.cup_force,
        applied=vacuum[(*at, slice(None, -1))] * force,
        vacuum=vacuum[(*at, slice(1, None))],
        valve_open=table.valve_open,
        loaded=table.loaded,
        body_xy=table.body_xy,
        reachable=table.reachable,
    )
    as_rollout = lambda x: xp.asarray(x, np.float32 if xp.asarray(x).dtype.kind == "f" else None)  # noqa: E731
    return as_rollout(rec.face_pos[(*at, 0)]), jax.tree.map(as_rollout, steps)


@functools.partial(jax.jit, static_argnums=1, compiler_options=HOST_COMPILE)
def recorded_metrics(p: Params, cfg: RunConfig, faces, steps: fold.Observation) -> dict:
    """Computes fold.summarize of one run from observations(): the same fold.accumulate as the MJX rollout.

    Args:
        p: the design's parameters.
        cfg: the run's settings.
        faces: (4, 3) the cup faces at the start.
        steps: one Observation per step (leaves (n, ...)).
    """
    return fold.fold_steps(p, cfg._replace(trace_every=0), faces, steps)[0]


@functools.cache
def _metrics_batch(cfg: RunConfig, layout: tuple[tuple[str, int, int], ...]):
    """jit of (params (R,), closed_loop's sensordata (R, n + 2, nsensordata) and vacuum (R, n + 1, 4),
    gait tables (R, n, ...)) -> (metrics (R,), fold.Trace (R, rows, ...) or None), for the sensor layout
    (field, start, stop) of the runs' template: `recording`,
    `observations` and the fold in one program, so that no numpy pass copies the rows between
    them. XLA's full optimisation, unlike the one-run programs' HOST_COMPILE: a chunk's fold runs
    for seconds (measured on the 2-core CPU, 96 runs x 1 500 steps: 0.40 s against 1.6 s, for a
    compile of 19 s against 12 s)."""

    def one(p, sensordata, vacuum, tables):
        rec = recording({field: slice(start, stop) for field, start, stop in layout}, sensordata, jnp)
        return fold.fold_steps(p, cfg, *observations(p, tables, rec, vacuum, jnp))

    return jax.jit(jax.vmap(one))


def _bucket(n: int) -> int:
    """n rounded up to a power of two from MIN_BUCKET to BUCKET_STEP, to a multiple of BUCKET_STEP
    above: the batch sizes that get compiles of their own (tables, fields, fold), a few for batches
    of any size and none wasted on a sweep's (16 designs x 3 angles)."""
    return max(MIN_BUCKET, 1 << max(n - 1, 0).bit_length()) if n <= BUCKET_STEP else -(-n // BUCKET_STEP) * BUCKET_STEP


def _pad(tree, size: int):
    """Leaves (B, ...) -> (size, ...), repeating the last row."""

    def pad(x):
        return x if len(x) == size else np.concatenate([x, np.repeat(x[-1:], size - len(x), axis=0)])

    return jax.tree.map(pad, tree)


def simulate_batch(
    designs: list[Design], inclinations_deg, cfg: RunConfig = RunConfig(), *, threads: int | None = None, devices=None
):
    """Runs every design at every inclination on `threads`: the engine.

    Bit-identical from run to run and at any thread count.

    Args:
        designs: the designs, n_designs of them.
        inclinations_deg: the climb angles, n_inclinations of them.
        cfg: duration, hold, warm-up (fold.RunConfig).
        threads: CPU threads (default: every core this process may run on, so that sweeps run side
            by side under taskset each get their own).
        devices: the MJX engines', not read.

    Returns:
        (metrics dict of numpy arrays (n_designs, n_inclinations), fold.Trace with leaves
        (n_designs, n_inclinations, rows, ...), or None without cfg.trace_every).
    """
    designs = list(designs)
    angles = np.asarray(inclinations_deg, np.float32).reshape(-1)  # as simulate_batch passes them
    groups = chunks(designs, len(angles), cfg)
    threads = threads or len(os.sched_getaffinity(0))
    metrics, traces = zip(*(_chunk(group, angles, cfg, threads) for group in groups))
    position = {d: i for i, d in enumerate(d for group in groups for d in group)}
    rows = np.array([position[d] for d in designs], int)
    trace = jax.tree.map(lambda *each: np.concatenate(each)[rows], *traces) if cfg.trace_every else None
    return {k: np.concatenate([part[k] for part in metrics])[rows] for k in metrics[0]}, trace


def chunks(designs: list[Design], n_angles: int, cfg: RunConfig) -> list[list[Design]]:
    """Cuts the distinct designs (the sweep pads a batch with copies) into the chunks the engine runs.

    The chunks run one after the other: one topology each (one template, one Batch), within CHUNK_BYTES."""
    by_topology = {}
    for d in dict.fromkeys(designs):
        by_topology.setdefault(spec.topology(d), []).append(d)
    size = max(1, CHUNK_BYTES // (n_angles * cfg.n_steps * BYTES_PER_STEP))
    return [group[i : i + size] for group in by_topology.values() for i in range(0, len(group), size)]


class Runs(NamedTuple):
    """A chunk's runs, design i // k at angle i % k: one Batch, at their start until `run_metrics` steps them."""

    batch: mj_batch.Batch
    layout: dict[str, slice]  # the template's sensor_layout
    design: np.ndarray  # (R,) each run's design in the chunk
    params: Params  # numpy leaves (R,)
    numbers: Numbers  # leaves (R, 1)
    tables: OpenLoop  # each run's gait, rows (R, n, ...)


def _chunk(designs: list[Design], angles: np.ndarray, cfg: RunConfig, threads: int):
    """(metrics (n_designs, n_angles), fold.Trace (n_designs, n_angles, rows, ...) or None) of designs
    of one topology at angles (k,).

    The chunk runs as two halves side by side, each its own Batch on half the threads: while one
    half's Python and numpy run between its rollouts, the other's physics fills the cores, which a
    single Batch leaves idle then (measured on the loaded 2-core CPU, 96 runs x 200 steps: the
    closed loop 1.16x as fast, on the same two threads, its results the same bit for bit). The
    halves are cut by design count alone, so the results do not depend on `threads`."""
    parts = halves(designs, threads)
    with ThreadPoolExecutor(min(len(parts), threads)) as pool:
        parts = list(pool.map(lambda part: run_metrics(setup(part.designs, angles, cfg, part.threads), cfg), parts))

    def mine(*each):  # the halves' (designs x angles, ...) -> (designs, angles, ...)
        return np.concatenate(each).reshape(len(designs), len(angles), *each[0].shape[1:])

    metrics, traces = zip(*parts)
    trace = None if traces[0] is None else jax.tree.map(mine, *traces)
    return {key: mine(*(m[key] for m in metrics)) for key in metrics[0]}, trace


class Half(NamedTuple):
    """One of the two parts of a chunk that `_chunk` runs side by side."""

    designs: list[Design]
    threads: int


def halves(designs: list[Design], threads: int) -> list[Half]:
    """Cuts a chunk into halves (one if it has one design) by design count, with their shares of `threads`."""
    cut = (len(designs) + 1) // 2
    parts = [part for part in (designs[:cut], designs[cut:]) if part]
    return [Half(part, share) for part, share in zip(parts, (max(1, (threads + 1) // 2), max(1, threads // 2)))]


def run_metrics(runs: Runs, cfg: RunConfig):
    """Steps the runs through their closed loop from their start.

    Returns (metrics (R,) from the fold, fold.Trace (R, rows, ...) or None without cfg.trace_every)."""
    sensordata, vacuum = closed_loop(runs, cfg)
    program = _metrics_batch(cfg, tuple((field, at.start, at.stop) for field, at in runs.layout.items()))
    out = program(*_pad((runs.params, sensordata, vacuum, runs.tables), _bucket(len(runs.design))))

    def mine(v):  # the padded runs dropped
        return np.asarray(v)[: len(runs.design)]

    return {key: mine(v) for key, v in out[0].items()}, (None if out[1] is None else jax.tree.map(mine, out[1]))


def setup(designs: list[Design], angles: np.ndarray, cfg: RunConfig, threads: int) -> Runs:
    """Sets up the runs of designs (one topology) at angles (k,) at their start (`start`'s state, after mj_forward).

    The template's Batch with every run's design fields and gravity expanded and set_const run, and
    the designs' numbers and gait tables, each from one batched call.

    Args:
        designs: the designs, of one topology.
        angles: (k,) the climb angles, deg.
        cfg: the runs' settings.
        threads: CPU threads of the Batch.
    """
    t = template(designs[0])
    params = Params.from_designs(designs + designs[-1:] * (_bucket(len(designs)) - len(designs)))
    obstacle, turning = spec.topology(designs[0]) != "flat", any(d.turn_deg_s != 0 for d in designs)
    tables = open_loop(params, cfg.n_steps, cfg.hold, obstacle=obstacle, turning=turning)
    assigned, numbers = t.numbers(params)
    design = np.repeat(np.arange(len(designs)), len(angles))
    b = mj_batch.Batch(t.model, len(design), threads)
    for a in assigned:
        b.expand(a.field)[(slice(None), *a.rows)] = a.values[design]
    gravity = np.array([np.asarray(spec.gravity(float(angle)), np.float64) for angle in angles])
    b.expand("opt.gravity")[:] = np.tile(gravity, (len(designs), 1))
    b.set_const()
    b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
    b.qpos[:, t.idx.leg_qpos.reshape(-1)] = tables.servo[design, 0]
    b.bind("sensordata")  # bound before the call that fills it (closed_loop's first row)
    b.forward()
    on_runs = lambda tree: jax.tree.map(lambda x: np.asarray(x)[design], tree)  # noqa: E731
    columns = jax.tree.map(lambda x: x[:, None], on_runs(numbers))  # (R, 1): against each run's (R, 4) cups
    return Runs(b, t.layout, design, on_runs(params), columns, on_runs(tables))


def closed_loop(runs: Runs, cfg: RunConfig):
    """Steps the runs (R,) from their start, n = cfg.n_steps steps, with the MJX rollout's closed-loop vacuum.

    Every SEAL_STEPS steps the rollout stops, each cup's seal is judged from its face
    (fold.seals on the recorded geometry) and its vacuum stepped through the next SEAL_STEPS
    steps from it (adhesion.vacuum_steps), as the suction actuators' controls; the servos follow the
    gait table, or with foothold feedback the body's measured place (gait.command).

    Returns (sensordata (R, n + 2, nsensordata) float32: at the start, in each step, of the final
    state (`recording` reads them; NaN once a run stops); vacuum (R, n + 1, 4) float32: during each
    step and after the last)."""
    b, n, tables = runs.batch, cfg.n_steps, runs.tables
    n_runs, suction = len(runs.design), slice(b.model.nu - ik.N_LEGS, b.model.nu)  # the adhesion actuators come last
    faces_at, axes_at, torso_at = runs.layout["faces"], runs.layout["face_axes"], runs.layout["torso_pos"]
    rates, band = runs.numbers
    flat = bool(band.plain.all())  # no obstacle: the wall is its plane, every patch flat (fold.seals)
    feedback = not cfg.hold and bool(np.any(runs.params.foothold_feedback > 0))
    servo_steps = _servo_steps(not flat, bool(np.any(runs.params.turn_deg_s != 0)))
    ramp = int(np.flatnonzero(tables.gravity_scale[0] < 1.0).max(initial=-1)) + 1  # steps of the let-go ramp
    weight = (b.expand("body_mass").copy(), b.expand("opt.gravity").copy())

    sensordata = np.empty((n_runs, n + 2, b.model.nsensordata), np.float32)
    sensordata[:, 0] = b.sensordata
    vacuum = np.empty((n_runs, n + 1, ik.N_LEGS), np.float32)
    vacuum[:, 0] = 1.0  # powered up attached, as the MJX rollout starts
    running = np.ones(n_runs, bool)
    for c in range(0, n, SEAL_STEPS):
        rows = slice(c, min(c + SEAL_STEPS, n))
        k, last = rows.stop - rows.start, sensordata[:, c]  # the sensors of the last step's start state
        faces, axis_cos = last[:, faces_at].reshape(-1, ik.N_LEGS, 3), last[:, axes_at][:, 2::3]
        is_sealed = adhesion.sealed(faces[..., 2], axis_cos) if flat else fold.seals(band, faces, axis_cos)
        vacuum[:, c + 1 : rows.stop + 1] = adhesion.vacuum_steps(
            rates, vacuum[:, c], tables.valve_open[:, rows], is_sealed
        )
        ctrl = np.empty((n_runs, k, b.model.nu))
        ctrl[..., : suction.start] = (
            servo_steps(runs.params, np.arange(c, rows.stop) * spec.TIMESTEP_S, last[:, torso_at][:, :2])
            if feedback
            else tables.servo[:, rows]
        )
        ctrl[..., suction] = vacuum[:, rows]
        if c < ramp:
            control, control_spec = controls(*weight, ctrl, tables.gravity_scale[0, rows]), CONTROL_SPEC
        else:
            control, control_spec = ctrl, mujoco.mjtState.mjSTATE_CTRL
            if c - SEAL_STEPS < ramp:
                b.xfrc_applied[:] = 0.0  # the ramp is over: full gravity from the model alone
        _roll(b, running, control, control_spec, sensordata[:, rows.start + 1 : rows.stop + 1])
    b.forward(stage=mujoco.mjtStage.mjSTAGE_VEL)  # the final state's velocity sensors
    sensordata[:, n + 1] = np.where(running[:, None], b.sensordata, np.nan)
    return sensordata, vacuum


def _roll(b: mj_batch.Batch, running: np.ndarray, control: np.ndarray, control_spec, sensordata: np.ndarray) -> None:
    """One Batch.rollout of the runs still running (a mask (R,), updated) under control (R, k, ncontrol),
    their sensor rows into sensordata (R, k, nsensordata). A run whose warnings rise (Batch.rollout
    stops it: a bad qacc, qpos, qvel or ctrl) or that MuJoCo raises in stops running; its rows
    are NaN from this call on."""
    everyone = running.all()
    ids = None if everyone else np.flatnonzero(running)
    warnings = b.warning[:, :, 0]  # live counters, which only rise
    before = warnings.sum(axis=1)
    out = np.empty((len(running) if everyone else len(ids), control.shape[1], b.model.nsensordata))
    failed = []
    try:
        b.rollout(
            control.shape[1],
            control if everyone else control[ids],
            int(control_spec),
            record=("sensordata",),
            ids=ids,
            out={"sensordata": out},
        )
    except mj_batch.SimulationError as err:
        failed = err.ids
    rose = warnings.sum(axis=1) > before
    if everyone and not len(failed) and not rose.any():
        sensordata[:] = out
        return
    sensordata[running] = out
    running &= ~rose
    running[failed] = False
    sensordata[~running] = np.nan


@functools.cache
def _servo_steps(obstacle: bool, turning: bool):
    """jit of runs (R,): the servo targets (R, k, 16) at `times` (k,) of the gait with foothold feedback
    from the body's measured place torso_xy (R, 2), as the MJX rollout computes them."""

    def one(p, times, xy):
        def at(t):
            cmd = gait.command(p, t, xy - gait.planned_body_xy(p, t), obstacle=obstacle, turning=turning)
            return ik.solve_legs(p, cmd.feet).theta.reshape(-1)

        return jax.vmap(at)(times)

    return jax.jit(jax.vmap(one, in_axes=(0, None, 0)))  # called every SEAL_STEPS: optimised, as the tables
