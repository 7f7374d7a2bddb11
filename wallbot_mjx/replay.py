"""`wallbot replay`: an exported folder's scene.xml and gait.csv in MuJoCo C, with the MJX metrics.

The climb itself needs nothing of this package: load scene.xml, reset to the `start`
keyframe, and before each `mj_step` set `ctrl` to the next gait.csv row and gravity to
the scene's times the row's gravity_scale. The metrics are those of rollout.py (same
window, power model and checks), evaluated on arrays recorded after each step and fed
to power.py, adhesion.py and metrics.summarize.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Iterator, NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from wallbot_mjx import adhesion, export, ik, metrics, model, power
from wallbot_mjx.design import Design, Params
from wallbot_mjx.rollout import FALL_DROP_M, FALL_LIFT_M, FALL_TILT_COS, SETTLE_S, Accumulator, RunConfig, window
from wallbot_mjx.simulate_cli import _cell


class Export(NamedTuple):
    """An export folder, loaded."""

    model: mujoco.MjModel
    design: Design
    ctrl: np.ndarray  # (n, nu)
    gravity_scale: np.ndarray  # (n,)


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
    in_contact: np.ndarray  # (n, 4)


def load(folder) -> Export:
    folder = Path(folder)
    m = mujoco.MjModel.from_xml_path(str(folder / export.SCENE_XML))
    names, ctrl, gravity_scale = export.read_gait(folder / export.GAIT_CSV)
    expected = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(m.nu)]
    if names != expected:
        raise ValueError(f"{folder / export.GAIT_CSV}: columns {names} are not the model's actuators {expected}")
    return Export(m, Design.from_toml(folder / export.DESIGN_TOML), ctrl, gravity_scale)


def inclination_of(m: mujoco.MjModel) -> float:
    """The climb angle of a scene's gravity (inverse of model.gravity)."""
    return round(math.degrees(math.atan2(-m.opt.gravity[1], -m.opt.gravity[2])), 4)  # to_xml keeps 6 digits


def start(m: mujoco.MjModel) -> mujoco.MjData:
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, export.START_KEY))
    mujoco.mj_forward(m, d)
    return d


def steps(m: mujoco.MjModel, d: mujoco.MjData, ctrl, gravity_scale, gravity) -> Iterator[int]:
    """Plays the gait: before step i, ctrl row i and gravity * gravity_scale[i]; yields i after it."""
    gravity = np.asarray(gravity, np.float64)
    for i in range(len(ctrl)):
        d.ctrl[:] = ctrl[i]
        m.opt.gravity[:] = gravity * gravity_scale[i]
        mujoco.mj_step(m, d)
        yield i


def observe(m: mujoco.MjModel, d: mujoco.MjData, idx: model.Index) -> tuple:
    """One Recording row, as rollout.step reads it from mjx.Data."""
    con = d.contact
    active = con.dist < con.includemargin
    rows = d.efc_force[con.efc_address[:, None] + np.arange(3)] if d.ncon else np.zeros((0, 3))
    cup_force, in_contact = np.zeros((ik.N_LEGS, 3)), np.zeros(ik.N_LEGS, bool)
    for leg in range(ik.N_LEGS):
        mine = np.isin(con.geom, [idx.cup_geoms[leg], idx.seal_geoms[leg]]).any(axis=1) & active
        cup_force[leg] = rows[mine].sum(axis=0)
        in_contact[leg] = mine.any()
    return (d.xpos[idx.torso_body].copy(), d.xmat[idx.torso_body][8], np.isfinite(d.qpos).all(),
            d.actuator_force[idx.servo_actuators].copy(), d.qvel[idx.leg_dof.reshape(-1)].copy(),
            d.site_xpos[idx.cup_sites].copy(), d.site_xmat[idx.cup_sites][:, 8].copy(), cup_force, in_contact)


def record(run: Export, inclination_deg: float) -> Recording:
    """Runs the export at `inclination_deg`, recording the state before and after every step."""
    m, idx = run.model, model.index(run.model)
    d = start(m)
    first = observe(m, d, idx)
    rows = [observe(m, d, idx) for _ in steps(m, d, run.ctrl, run.gravity_scale, model.gravity(inclination_deg))]
    return Recording(*(np.stack(column) for column in zip(first, *rows)))


def summarize(p: Params, table: export.OpenLoop, rec: Recording) -> dict:
    """The rollout's Accumulator over the recorded steps, then metrics.summarize."""
    cfg = RunConfig(duration_s=len(table.time_s) * model.TIMESTEP_S)
    begin, end = (float(x) for x in window(p, cfg))
    t = table.time_s
    measuring, settled = (t >= begin) & (t < end), t >= SETTLE_S
    # The rollout applies the vacuum of the step's start and judges holding by the one after it.
    after = np.concatenate([table.vacuum[1:], np.asarray(adhesion.update_vacuum(
        p, table.vacuum[-1], table.valve_open[-1], table.valve_open[-1], model.TIMESTEP_S))[None]])
    applied = table.vacuum * float(adhesion.cup_force_n(p))
    holding = table.loaded & (after >= adhesion.LOAD_VACUUM)
    now = Recording(*(x[1:] for x in rec))  # after each step
    sealed = np.asarray(adhesion.sealed(now.face_pos[..., 2], now.axis_cos))
    attached = sealed & now.in_contact & (after >= adhesion.ATTACHED_VACUUM)

    watts = np.asarray(jax.vmap(lambda f, v, valve: jnp.stack(power.power(p, f, v, valve)))(
        now.servo_force, now.servo_speed, table.valve_open))
    cups = adhesion.CupContacts(now.in_contact[..., None], np.zeros((len(t), 1, 3)),
                                np.zeros((len(t), ik.N_LEGS, 1, 3)), now.cup_force[:, :, None, :])
    load = np.where(holding, np.asarray(jax.vmap(lambda a, c: adhesion.load_factor(p, a, c))(applied, cups)),
                    adhesion.LOAD_FACTOR_CAP)
    moved = np.linalg.norm(np.diff(rec.face_pos[:, :, :2], axis=0), axis=-1)
    fell = ((now.torso_pos[:, 2] - float(p.standoff_m) > FALL_LIFT_M)
            | (now.torso_pos[:, 1] - table.body_advance < -FALL_DROP_M)
            | (now.torso_up < FALL_TILT_COS) | ~now.finite)
    # Body travel from the window's opening to its close (row k is the state after k steps);
    # the rollout reads both ends the same way when its window closes with the run.
    y_start, y_end = rec.torso_pos[np.count_nonzero(t < begin), 1], rec.torso_pos[np.count_nonzero(t < end), 1]
    acc = Accumulator(
        y_start=jnp.asarray(y_start, jnp.float32),
        energy_j=jnp.asarray((watts * (measuring * model.TIMESTEP_S)[:, None]).sum(axis=0), jnp.float32),
        peak_torque_ratio=jnp.asarray(np.max(np.abs(now.servo_force).max(axis=1) * measuring, initial=0.0)
                                      / float(p.servo_stall_torque_nm), jnp.float32),
        min_load_factor=jnp.asarray(np.min(load.min(axis=1)[measuring], initial=adhesion.LOAD_FACTOR_CAP),
                                    jnp.float32),
        slip_m=jnp.asarray(np.where(measuring[:, None] & holding, moved, 0.0).sum(axis=0), jnp.float32),
        face_xy=jnp.asarray(rec.face_pos[-1, :, :2], jnp.float32),
        fell=jnp.asarray(fell.any()),
        peeled=jnp.asarray((settled[:, None] & holding & ~attached).any()),
        min_attached=jnp.asarray(np.min(attached.sum(axis=1)[settled], initial=ik.N_LEGS)),
        reachable=jnp.asarray(table.reachable.all()),
    )
    return metrics.summarize(p, acc, jnp.asarray(y_end, jnp.float32), jnp.asarray(begin), jnp.asarray(end))


def replay(folder, inclination_deg: float | None = None) -> list[dict]:
    """The MuJoCo C run of an export folder as metrics.json records (one row); by default at
    the scene's own inclination."""
    run = load(folder)
    angle = inclination_of(run.model) if inclination_deg is None else inclination_deg
    p = Params.from_designs(run.design)
    values = summarize(p, export.open_loop(p, len(run.ctrl)), record(run, angle))
    return metrics.records({k: np.asarray(v)[None] for k, v in values.items()}, [angle], run.design)


def add_arguments(parser) -> None:
    parser.add_argument("folder", help="an export folder (models/<name>/)")
    parser.add_argument("--inclination", type=float, help="climb angle, deg (default: the scene's gravity)")
    parser.add_argument("--out", help="also write the records here as JSON (metrics.json's format)")


def main(args) -> int:
    (row,) = replay(args.folder, args.inclination)
    predicted = json.loads((Path(args.folder) / export.METRICS_JSON).read_text())
    mjx_row = next((r for r in predicted if abs(r["inclination_deg"] - row["inclination_deg"]) < 1e-6), None)
    print(f"{'metric':<28}{'MuJoCo C':>14}{'MJX (metrics.json)' if mjx_row else '':>20}")
    for key in metrics.METRICS:
        other = f"{_cell(mjx_row[key]):>20}" if mjx_row else ""
        print(f"{key:<28}{_cell(row[key]):>14}{other}")
    if args.out:
        Path(args.out).write_text(json.dumps([row], indent=2) + "\n")
    return 0

