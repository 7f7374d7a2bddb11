"""`wallbot replay`: an exported folder's scene.xml and gait.csv in MuJoCo C, with the MJX metrics.

The climb itself needs nothing of this package: load scene.xml, reset to the `start`
keyframe, and before each `mj_step` set `ctrl` to the next gait.csv row and gravity to
the scene's times the row's gravity_scale. The metrics are those of rollout.py (same
window, power model and checks), evaluated on arrays recorded after each step and fed
to the rollout's own accumulate() and metrics.summarize.
"""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path
from typing import Iterator, NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from wallbot_mjx import adhesion, export, ik, metrics, model, rollout
from wallbot_mjx.design import Design, Params
from wallbot_mjx.rollout import RunConfig
from wallbot_mjx.simulate_cli import cell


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
    cup_force = np.zeros((ik.N_LEGS, 3))
    for leg in range(ik.N_LEGS):
        mine = np.isin(con.geom, [idx.cup_geoms[leg], idx.seal_geoms[leg]]).any(axis=1) & active
        cup_force[leg] = rows[mine].sum(axis=0)
    return (d.xpos[idx.torso_body].copy(), d.xmat[idx.torso_body][8], np.isfinite(d.qpos).all(),
            d.actuator_force[idx.servo_actuators].copy(), d.qvel[idx.leg_dof.reshape(-1)].copy(),
            d.site_xpos[idx.cup_sites].copy(), d.site_xmat[idx.cup_sites][:, 8].copy(), cup_force)


def record(run: Export, inclination_deg: float) -> Recording:
    """Runs the export at `inclination_deg`, recording the state before and after every step."""
    m, idx = run.model, model.index(run.model)
    d = start(m)
    first = observe(m, d, idx)
    rows = [observe(m, d, idx) for _ in steps(m, d, run.ctrl, run.gravity_scale, model.gravity(inclination_deg))]
    return Recording(*(np.stack(column) for column in zip(first, *rows)))


def summarize(p: Params, table: export.OpenLoop, rec: Recording) -> dict:
    """The rollout's own accumulate() over the recorded steps, then metrics.summarize."""
    cfg = RunConfig(duration_s=len(table.time_s) * model.TIMESTEP_S)
    return recorded_metrics(p, cfg, *observations(p, table, rec))


def observations(p: Params, table: export.OpenLoop, rec: Recording) -> tuple[np.ndarray, rollout.Observation]:
    """What recorded_metrics reads: the cup faces at the start (4, 3) and one Observation per
    step (leaves with a leading (n,) axis), in the rollout's float32."""
    # The rollout applies the vacuum of the step's start and judges holding by the one after it.
    after = np.concatenate([table.vacuum[1:], np.asarray(adhesion.update_vacuum(
        p, table.vacuum[-1], table.valve_open[-1], table.valve_open[-1], model.TIMESTEP_S))[None]])
    now = Recording(*(x[1:] for x in rec))  # after each step
    steps = rollout.Observation(
        t=table.time_s, torso_pos=now.torso_pos, torso_up=now.torso_up, finite=now.finite,
        servo_force=now.servo_force, servo_speed=now.servo_speed, faces=now.face_pos, axis_cos=now.axis_cos,
        cup_force=now.cup_force, applied=table.vacuum * float(adhesion.cup_force_n(p)), vacuum=after,
        valve_open=table.valve_open, loaded=table.loaded, body_advance=table.body_advance,
        reachable=table.reachable)
    as_rollout = lambda x: np.asarray(x, np.float32 if x.dtype.kind == "f" else x.dtype)  # noqa: E731
    return as_rollout(rec.face_pos[0]), jax.tree.map(as_rollout, steps)


@functools.partial(jax.jit, static_argnums=1)
def recorded_metrics(p: Params, cfg: RunConfig, faces, steps: rollout.Observation) -> dict:
    """metrics.summarize of one run from observations(): the same accumulate() as the rollout."""
    first = rollout.initial_accumulator(faces, jnp.ones(ik.N_LEGS, bool))
    acc = jax.lax.scan(lambda acc, obs: (rollout.accumulate(p, cfg, acc, obs)[0], None), first, steps)[0]
    return metrics.summarize(p, acc, *rollout.window(p, cfg))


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
        other = f"{cell(mjx_row[key]):>20}" if mjx_row else ""
        print(f"{key:<28}{cell(row[key]):>14}{other}")
    if args.out:
        Path(args.out).write_text(json.dumps([row], indent=2) + "\n")
    return 0

