"""The MuJoCo C engine: the replay's physics and recording through mujoco.rollout, MJX's metrics.

The MJX runs (one compile per config, the slow part) are made once per config by the
module fixture.
"""

import jax
import mujoco
import numpy as np
import pytest
from mujoco import rollout as mj_rollout

from wallbot_mjx import engines
from wallbot_mjx.engines import mjx, mujoco_c, open_loop
from wallbot_mjx.export import layout, mjcf, replay
from wallbot_mjx.robot import ik, spec
from wallbot_mjx.robot.design import Design, Params
from wallbot_mjx.engines.fold import RunConfig
from helpers import AGREEMENT, BASELINE_FOLDER, CARBON

DESIGNS = [Design.baseline(), CARBON]
CONFIGS = {"gait": RunConfig(duration_s=12.0), "hold": RunConfig(duration_s=3.0, hold=True)}


def mjx_metrics(cfg: RunConfig) -> dict:
    # One design per batch: the same compiled shape and config as test_export's MJX runs.
    rows = [mjx.simulate_batch([d], [90.0], cfg)[0] for d in DESIGNS]
    return {k: np.concatenate([r[k] for r in rows]) for k in rows[0]}


@pytest.fixture(scope="module")
def both_engines() -> dict:
    return {name: (mjx_metrics(cfg), mujoco_c.simulate_batch(DESIGNS + DESIGNS[:1], [90.0], cfg)[0])
            for name, cfg in CONFIGS.items()}


@pytest.mark.parametrize("mode", CONFIGS)
def test_both_engines_give_the_same_metrics(both_engines, mode):
    mjx, c = both_engines[mode]
    assert c.keys() == mjx.keys()
    assert {k: (v.dtype, v.shape) for k, v in c.items()} == {k: (v.dtype, (3, 1)) for k, v in mjx.items()}
    for k in c:  # the repeated design (the sweep pads batches so) gets the first one's row
        np.testing.assert_array_equal(c[k][2], c[k][0])
    c = {k: v[:2] for k, v in c.items()}
    assert not c["fell"].any() and (c["fell"] == mjx["fell"]).all() and (c["peeled"] == mjx["peeled"]).all()
    assert c["reachable"].all() and c["finite"].all()
    assert (c["climb_speed_m_s"] > 0).all() == (mode == "gait")  # in hold mode: the creep, ~ -0.1 mm/s
    for key, rtol in AGREEMENT.items():
        # The hold's creep (~ -0.13 mm/s) differs between the engines by 1.7e-6 and 2e-7 m/s here,
        # but a drift near zero follows float noise: one design's moved 1.2e-4 m/s between a batch
        # and a single MJX run (tests/test_sweep.py). 5e-5 m/s besides the rtol leaves that room.
        np.testing.assert_allclose(c[key], mjx[key], rtol=rtol, atol=5e-5 if key == "climb_speed_m_s" else 0.0)
    for key in ("mass_kg", "cup_force_n", "cycle_period_s", "measured_s"):  # no physics in these
        np.testing.assert_allclose(c[key], mjx[key], rtol=1e-6)


def test_c_engine_equals_the_replay_loop_on_an_export():
    """The committed baseline export, stepped by replay.py's Python loop and by the engine.

    Same model and controls, so the only difference is the let-go ramp: replay scales gravity,
    the engine adds -(1 - s) m g as forces, equal to round-off. After the ramp both compute
    bit for bit the same steps from states 1e-14 apart; the contact solver amplifies that when
    a cup lands (~1e-7 N, 1e-8 rad/s) and it settles again, so poses agree to 1e-9 m and the
    float32 metrics to their last digit."""
    run = replay.load(BASELINE_FOLDER)
    looped = replay.record(run, 90.0)

    m = mujoco_c.at_inclination(mujoco_c.instrument(mujoco.MjSpec.from_file(str(BASELINE_FOLDER / layout.SCENE_XML)))
                                .compile(), 90.0)  # the replay loop's gravity, spec.gravity(90)
    d = mujoco_c.start(m, run.ctrl[0, spec.index(m).servo_actuators])
    keyframe = mujoco.MjData(run.model)
    mujoco.mj_resetDataKeyframe(run.model, keyframe, 0)  # what a plain MuJoCo user starts from
    np.testing.assert_allclose(keyframe.qpos, d.qpos, rtol=1e-5, atol=1e-9)  # to_xml keeps 6 digits
    state = np.empty(mujoco.mj_stateSize(m, mujoco_c.STATE_SPEC))
    mujoco.mj_getState(m, d, state, mujoco_c.STATE_SPEC)
    control = mujoco_c.controls(m, run.ctrl, run.gravity_scale)
    with mj_rollout.Rollout(nthread=1) as runner:
        states, sensordata = mujoco_c.roll(runner, [m], state[None], control[None], [mujoco.MjData(m)])
    rolled = mujoco_c.recording(m, mujoco_c.observe(m, d, spec.index(m)), states[0], sensordata[0])

    tolerance = {"servo_speed": 1e-6, "servo_force": 1e-6, "cup_force": 1e-5}  # rad/s, N m, N; else m, 1
    for field, a, b in zip(mujoco_c.Recording._fields, looped, rolled):
        assert np.shape(a) == np.shape(b), field
        np.testing.assert_allclose(b, a, rtol=0, atol=tolerance.get(field, 1e-9), err_msg=field)
    p = Params.from_designs(run.design)
    table = open_loop.open_loop(p, len(run.ctrl))
    cfg = RunConfig(duration_s=len(run.ctrl) * spec.TIMESTEP_S)
    expected, got = (mujoco_c.recorded_metrics(p, cfg, *mujoco_c.observations(p, table, rec)) for rec in (looped, rolled))
    for key in expected:
        np.testing.assert_allclose(got[key], expected[key], rtol=1e-6, err_msg=key)


def test_scene_has_the_exports_physics_and_start():
    design = CARBON
    table = open_loop.open_loop(Params.from_designs(design), 10)
    exported = mjcf.scene_spec(design, 45.0, table).compile()
    m = mujoco_c.scene(design, 90.0)
    m45 = mujoco_c.at_inclination(m, 45.0)
    for field in ("timestep", "iterations", "ls_iterations", "integrator", "cone", "solver", "impratio", "gravity"):
        np.testing.assert_array_equal(getattr(m45.opt, field), getattr(exported.opt, field), err_msg=field)
    np.testing.assert_array_equal(m.opt.gravity, np.asarray(spec.gravity(90.0), np.float64))
    for field in ("body_mass", "body_inertia", "actuator_gainprm", "geom_size", "pair_solreffriction"):
        np.testing.assert_array_equal(getattr(m, field), getattr(exported, field), err_msg=field)
    state, first = mujoco_c.start_state(m, table.servo[0])
    at = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_TIME)
    np.testing.assert_array_equal(state[at:at + m.nq], exported.key("start").qpos)
    assert m.nsensordata == 3 + 3 + 16 + 4 * (3 + 3 + 3)


def test_hold_table_mirrors_hold_command():
    p = Params.from_designs(Design.baseline())
    table = open_loop.open_loop(p, 200, hold=True)
    assert table.ctrl.shape == (200, 20) and (table.vacuum == 1).all() and table.valve_open.all()
    assert table.loaded.all() and (table.body_xy == 0).all() and table.reachable.all()
    np.testing.assert_allclose(table.gravity_scale, open_loop.open_loop(p, 200).gravity_scale)
    stance = np.asarray(ik.solve_legs(p, ik.stance_feet(p)).theta).reshape(-1)
    np.testing.assert_allclose(table.servo[0], stance, atol=1e-6)  # not pressed yet at t = 0
    assert not np.allclose(table.servo[-1], stance, atol=1e-4)  # pressed onto the wall later


def test_choose_engine(monkeypatch):
    assert engines.choose("mjx") is mjx.simulate_batch
    assert engines.choose("mujoco_c") is mujoco_c.simulate_batch
    assert jax.default_backend() == "cpu"
    assert engines.choose("auto") is mujoco_c.simulate_batch
    monkeypatch.setattr(jax, "default_backend", lambda: "gpu")
    monkeypatch.setattr(engines, "warp_installed", lambda: False)
    assert engines.choose("auto") is mjx.simulate_batch
    monkeypatch.setattr(engines, "warp_installed", lambda: True)
    assert engines.auto_name() == "warp"
    with pytest.raises(ValueError, match="'auto', 'mjx', 'mujoco_c', 'warp'"):
        engines.choose("bullet")
