"""MuJoCo C engine for sweeps on a CPU: `simulate_batch`'s contract through `mujoco.rollout`.

On a CPU, MuJoCo C steps this robot about ten times faster than MJX. Every design x
inclination runs the export's physics (native adhesion actuators, MuJoCo's own solver
budget, the start pose) with the gait precomputed as open-loop controls
(export.open_loop; all cups held for cfg.hold), one rollout thread per core. The metrics
are the MJX ones: replay.recorded_metrics folds the recorded steps through
rollout.accumulate and metrics.summarize, as for an export's replay.

`mujoco.rollout` keeps the model fixed, so the let-go gravity ramp (gravity x s(t), s from
0 to 1 over GRAVITY_RAMP_S) is applied as forces: the model keeps full gravity and every
body gets -(1 - s) m g at its centre of mass through xfrc_applied, part of each step's
controls. What replay.observe reads from mjData comes from sensors on a copy of the model
(they do not act on the physics) and from the recorded state.
"""

from __future__ import annotations

import copy
import functools
import os
from typing import Callable

import jax
import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from wallbot_mjx import export, ik, model, replay, simulate
from wallbot_mjx.design import Design, Params
from wallbot_mjx.rollout import RunConfig

CONTROL_SPEC = mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_XFRC_APPLIED
STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS  # what mujoco.rollout records after each step
CHUNK_BYTES = 1 << 30  # rollout buffers (controls, states, sensors) of one batch of runs
# MuJoCo's contact frame on the wall plane (world-fixed, unrotated), rows normal, tangent1,
# tangent2: the frame of replay.observe's efc rows. load_factor reads only the normal and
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
    cups = lambda kind, obj, part: [(kind, obj, model.name(leg, part)) for leg in legs]  # noqa: E731
    return [
        ("torso_pos", [(_SENS.mjSENS_FRAMEPOS, _OBJ.mjOBJ_XBODY, "torso")]),
        ("torso_axis", [(_SENS.mjSENS_FRAMEZAXIS, _OBJ.mjOBJ_XBODY, "torso")]),
        ("servo_force", [(_SENS.mjSENS_ACTUATORFRC, _OBJ.mjOBJ_ACTUATOR, model.name(leg, joint))
                         for leg in legs for joint in model.JOINTS]),  # leg-major, as Index.servo_actuators
        ("faces", cups(_SENS.mjSENS_FRAMEPOS, _OBJ.mjOBJ_SITE, "cup_face")),
        ("face_axes", cups(_SENS.mjSENS_FRAMEZAXIS, _OBJ.mjOBJ_SITE, "cup_face")),
        # Each cup's subtree (cup and seal geoms) against the wall: the contacts replay.observe sums.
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


def _layout(m: mujoco.MjModel) -> dict[str, slice]:
    """Where each sensor group of `instrument` lies in sensordata."""
    out = {}
    for field, sensors in _sensor_groups():
        first, last = m.sensor(f"rec_{field}_0"), m.sensor(f"rec_{field}_{len(sensors) - 1}")
        out[field] = slice(int(first.adr[0]), int(last.adr[0] + last.dim[0]))
    return out


def scene(design: Design, inclination_deg: float) -> mujoco.MjModel:
    """The export's physics (export.scene_spec without the visuals), instrumented."""
    m = instrument(export.mujoco_c_spec(design, inclination_deg)).compile()
    # A diverging run goes NaN and counts as fallen, as in MJX, instead of MuJoCo restarting it.
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
    return m


def at_inclination(m: mujoco.MjModel, inclination_deg: float) -> mujoco.MjModel:
    """A copy of a scene with the gravity of another climb angle (model.gravity's float32)."""
    m = copy.copy(m)
    m.opt.gravity[:] = np.asarray(model.gravity(inclination_deg), np.float64)
    return m


def start(m: mujoco.MjModel, servo: np.ndarray) -> tuple[np.ndarray, tuple]:
    """The export's start keyframe (qpos0, legs at the first servo targets (16,)): its
    STATE_SPEC vector and replay.observe's row of it."""
    d = mujoco.MjData(m)
    idx = model.index(m)
    d.qpos[idx.leg_qpos.reshape(-1)] = servo
    mujoco.mj_forward(m, d)
    state = np.empty(mujoco.mj_stateSize(m, STATE_SPEC))
    mujoco.mj_getState(m, d, state, STATE_SPEC)
    return state, replay.observe(m, d, idx)


def controls(m: mujoco.MjModel, ctrl: np.ndarray, gravity_scale: np.ndarray) -> np.ndarray:
    """(n, nu + 6 nbody) CONTROL_SPEC rows: ctrl (n, nu), then each body's xfrc_applied
    -(1 - s) m g (force at the centre of mass, no torque) for gravity_scale s (n,)."""
    weight = m.body_mass[:, None] * m.opt.gravity  # (nbody, 3)
    xfrc = np.zeros((len(ctrl), m.nbody, 6))
    xfrc[:, :, :3] = -(1.0 - np.asarray(gravity_scale, np.float64))[:, None, None] * weight
    return np.concatenate([ctrl, xfrc.reshape(len(ctrl), -1)], axis=1)


def recording(m: mujoco.MjModel, first: tuple, state: np.ndarray, sensordata: np.ndarray) -> replay.Recording:
    """replay.record's Recording from one rollout: `first` (replay.observe at the start), then
    the STATE_SPEC rows (n, nstate) and sensor rows (n, nsensordata) after each step.

    The sensors are evaluated inside each step, as replay.observe reads mjData after it;
    finite and servo_speed read the state after the step's integration, as it does."""
    n, s, at = len(state), _layout(m), mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_TIME)
    qpos, qvel = state[:, at:at + m.nq], state[:, at + m.nq:at + m.nq + m.nv]
    net = sensordata[:, s["cup_force"]].reshape(n, ik.N_LEGS, 3)
    rows = replay.Recording(
        torso_pos=sensordata[:, s["torso_pos"]], torso_up=sensordata[:, s["torso_axis"]][:, 2],
        finite=np.isfinite(qpos).all(axis=1), servo_force=sensordata[:, s["servo_force"]],
        servo_speed=qvel[:, model.index(m).leg_dof.reshape(-1)],
        face_pos=sensordata[:, s["faces"]].reshape(n, ik.N_LEGS, 3),
        axis_cos=sensordata[:, s["face_axes"]].reshape(n, ik.N_LEGS, 3)[..., 2],
        # The sensor reports the cup's force on the wall; the wall's on the cup, in its frame.
        cup_force=-net @ WALL_FRAME.T)
    return replay.Recording(*(np.concatenate([np.asarray(a)[None], b]) for a, b in zip(first, rows)))


def run(runner: mj_rollout.Rollout, models: list[mujoco.MjModel], states: np.ndarray, control: np.ndarray,
        datas: list[mujoco.MjData]) -> tuple[np.ndarray, np.ndarray]:
    """mujoco.rollout of runs (B,) from STATE_SPEC states (B, nstate) under CONTROL_SPEC rows
    (B, n, ncontrol): (states (B, n, nstate), sensordata (B, n, nsensordata)) after each step."""
    return runner.rollout(models, datas, states, control, control_spec=CONTROL_SPEC, nstep=control.shape[1])


@functools.cache
def _metrics_batch(cfg: RunConfig):
    """jit of (params (B,), start faces (B, 4, 3), observations (B, n, ...)) -> metrics (B,)."""
    return jax.jit(jax.vmap(lambda p, faces, steps: replay.recorded_metrics(p, cfg, faces, steps)))


def _pad(tree, size: int):
    """Leaves (B, ...) -> (size, ...), repeating the last row: one metrics compile per chunk shape."""
    return jax.tree.map(lambda x: np.concatenate([x, np.repeat(x[-1:], size - len(x), axis=0)]), tree)


def simulate_batch_c(designs: list[Design], inclinations_deg, cfg: RunConfig = RunConfig(),
                     threads: int | None = None):
    """simulate.simulate_batch in MuJoCo C on `threads` (default: every core): (metrics dict of
    numpy arrays (n_designs, n_inclinations), None); no trace rows (cfg.trace_every is ignored)."""
    designs = list(designs)
    angles = np.asarray(inclinations_deg, np.float32).reshape(-1)  # as simulate_batch passes them
    position = {d: i for i, d in enumerate(dict.fromkeys(designs))}  # the sweep pads a batch with copies
    unique = list(position)
    chunk = max(1, min(len(unique), CHUNK_BYTES // (len(angles) * cfg.n_steps * BYTES_PER_STEP)))
    with mj_rollout.Rollout(nthread=threads or os.cpu_count() or 1) as runner:
        parts = [_chunk(runner, unique[i:i + chunk], angles, cfg, chunk) for i in range(0, len(unique), chunk)]
    rows = np.array([position[d] for d in designs], int)
    return {k: np.concatenate([part[k] for part in parts])[rows] for k in parts[0]}, None


def _chunk(runner: mj_rollout.Rollout, designs: list[Design], angles: np.ndarray, cfg: RunConfig, size: int) -> dict:
    """Metrics (n_designs, n_angles) of designs at angles (k,), their metrics in a batch padded
    to `size` designs."""
    k = len(angles)
    params = [Params.from_designs(d) for d in designs]
    tables = [export.open_loop(p, cfg.n_steps, cfg.hold) for p in params]
    bases = [scene(d, float(angles[0])) for d in designs]
    starts = [start(m, table.servo[0]) for m, table in zip(bases, tables)]
    models = [at_inclination(m, angle) for m in bases for angle in angles]  # run i is design i // k
    control = np.stack([controls(m, tables[i // k].ctrl, tables[i // k].gravity_scale) for i, m in enumerate(models)])
    datas = [mujoco.MjData(models[0]) for _ in range(runner.nthread)]
    states, sensordata = run(runner, models, np.stack([starts[i // k][0] for i in range(len(models))]), control, datas)
    observed = [replay.observations(params[i // k], tables[i // k], recording(m, starts[i // k][1], x, y))
                for i, (m, x, y) in enumerate(zip(models, states, sensordata))]
    stacked = jax.tree.map(lambda *runs: np.stack(runs), *observed)
    out = _metrics_batch(cfg)(*_pad((Params.from_designs([d for d in designs for _ in angles]), *stacked), size * k))
    return {key: np.asarray(v)[: len(models)].reshape(len(designs), k) for key, v in out.items()}


ENGINES: dict[str, Callable] = {"mjx": simulate.simulate_batch, "mujoco_c": simulate_batch_c}


def choose_engine(name: str = "auto") -> Callable:
    """simulate_batch of an engine: 'mjx', 'mujoco_c', or 'auto' (MuJoCo C where JAX runs on
    the CPU, where it is the faster, MJX on an accelerator)."""
    if name == "auto":
        name = "mujoco_c" if jax.default_backend() == "cpu" else "mjx"
    if name not in ENGINES:
        raise ValueError(f"engine {name!r}: choose one of 'auto', {', '.join(map(repr, ENGINES))}")
    return ENGINES[name]
