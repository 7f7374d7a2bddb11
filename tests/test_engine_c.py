"""The MuJoCo C engine: the replay's physics and recording through mujoco.batch, MJX's metrics, the
MjSpec compiler's models from one template, the same results at any thread count.

The MJX runs (one compile per config, the slow part) are made once per config by the
module fixture.
"""

import jax
import mujoco
import numpy as np
import pytest
from mujoco import batch as mj_batch

from helpers import AGREEMENT, ANGLES, BASELINE_FOLDER, CARBON, INVERSE, SPEC, SUMS, random_designs
from wallbot_mjx import engines
from wallbot_mjx.engines import mjx, mujoco_c, open_loop
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.export import layout, mjcf, replay
from wallbot_mjx.robot import ik, spec
from wallbot_mjx.robot.design import Design, Params

DESIGNS = [Design.baseline(), CARBON]
SHORT = RunConfig(duration_s=1.0)  # the new tests' runs: one compile of the engine's tables and fold
CONFIGS = {"gait": RunConfig(duration_s=12.0), "hold": RunConfig(duration_s=3.0, hold=True)}


def mjx_metrics(cfg: RunConfig) -> dict:
    # One design per batch: the same compiled shape and config as test_export's MJX runs.
    rows = [mjx.simulate_batch([d], [90.0], cfg)[0] for d in DESIGNS]
    return {k: np.concatenate([r[k] for r in rows]) for k in rows[0]}


@pytest.fixture(scope="module")
def both_engines() -> dict:
    return {
        name: (mjx_metrics(cfg), mujoco_c.simulate_batch(DESIGNS + DESIGNS[:1], [90.0], cfg)[0])
        for name, cfg in CONFIGS.items()
    }


# MJX's compile on a 2-core CPU makes this 3+ minutes; the default suite checks the C engine against the
# export's replay and its own fields, and benchmarks/engine_agreement.py is the full MJX comparison.
@pytest.mark.slow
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
    """The committed baseline export, stepped by replay.py's Python loop and by a Batch as the engine steps it.

    Same model and controls, so the only difference is the let-go ramp: replay scales gravity,
    the engine adds -(1 - s) m g as forces, equal to round-off. After the ramp both compute
    bit for bit the same steps from states 1e-14 apart; the contact solver amplifies that when
    a cup lands (~1e-7 N, 1e-8 rad/s) and it settles again, so poses agree to 1e-9 m and the
    float32 metrics to their last digit."""
    run = replay.load(BASELINE_FOLDER)
    looped = replay.record(run, 90.0)

    m = mujoco_c.instrument(mujoco.MjSpec.from_file(str(BASELINE_FOLDER / layout.SCENE_XML))).compile()
    m.opt.gravity[:] = np.asarray(spec.gravity(90.0), np.float64)  # the replay loop's
    d = mujoco_c.start(m, run.ctrl[0, spec.index(m).servo_actuators])
    keyframe = mujoco.MjData(run.model)
    mujoco.mj_resetDataKeyframe(run.model, keyframe, 0)  # what a plain MuJoCo user starts from
    np.testing.assert_allclose(keyframe.qpos, d.qpos, rtol=1e-5, atol=1e-9)  # to_xml keeps 6 digits
    b = mj_batch.Batch(m, 1, 1)
    b.qpos[0], live = d.qpos, b.bind("sensordata")
    b.forward()
    first = live.copy()  # the start's sensors, before the rollout refreshes them
    control = mujoco_c.controls(m.body_mass, m.opt.gravity, run.ctrl, run.gravity_scale)
    rows = b.rollout(len(run.ctrl), control[None], mujoco_c.CONTROL_SPEC, record=("sensordata",))["sensordata"]
    b.forward(stage=mujoco.mjtStage.mjSTAGE_VEL)  # the final state's, as closed_loop ends
    rolled = mujoco_c.recording(mujoco_c.sensor_layout(m), np.concatenate([first, rows[0], live])[None])
    rolled = mujoco_c.Recording(*(x[0] for x in rolled))

    tolerance = {"servo_speed": 1e-6, "servo_force": 1e-6, "cup_force": 1e-5}  # rad/s, N m, N; else m, 1
    for field, a, b in zip(mujoco_c.Recording._fields, looped, rolled):
        assert np.shape(a) == np.shape(b), field
        np.testing.assert_allclose(b, a, rtol=0, atol=tolerance.get(field, 1e-9), err_msg=field)
    p = Params.from_designs(run.design)
    table = open_loop.open_loop(p, len(run.ctrl))
    cfg = RunConfig(duration_s=len(run.ctrl) * spec.TIMESTEP_S)
    expected, got = (
        mujoco_c.recorded_metrics(p, cfg, *mujoco_c.observations(p, table, rec)) for rec in (looped, rolled)
    )
    for key in expected:
        np.testing.assert_allclose(got[key], expected[key], rtol=1e-6, err_msg=key)


def test_a_model_with_some_sensor_groups_reads_them_where_the_full_recording_does():
    """The Warp engine's model carries the cup contact sensors alone (instrument's groups): the same
    sensors, read through its own layout, give the same forces as in the full recording's model."""
    scene = spec.mujoco_c_spec(Design.baseline(), 90.0)
    full, cups = mujoco_c.instrument(scene).compile(), mujoco_c.instrument(scene, ("cup_force",)).compile()
    assert (full.nsensor, cups.nsensor) == (47, ik.N_LEGS)
    layouts = mujoco_c.sensor_layout(full), mujoco_c.sensor_layout(cups)
    assert set(layouts[1]) == {"cup_force"} and "cup_force" in layouts[0] and len(layouts[0]) > 1
    servo = open_loop.open_loop(Params.from_designs(Design.baseline()), 1).servo[0, 0]
    forces = []
    for m, at in zip((full, cups), layouts):
        d = mujoco_c.start(m, servo)
        mujoco.mj_step(m, d)
        forces.append(d.sensordata[at["cup_force"]])
    np.testing.assert_array_equal(forces[0], forces[1])  # the same model and step: the same floats
    assert np.abs(forces[0]).max() > 0.1  # the cups press on the wall, N


def test_runs_start_as_the_export_does():
    design = CARBON
    table = open_loop.open_loop(Params.from_designs(design), 10)
    exported = mjcf.scene_spec(design, 45.0, table).compile()
    m = mujoco_c.scene(design, 45.0)
    for field in ("timestep", "iterations", "ls_iterations", "integrator", "cone", "solver", "impratio", "gravity"):
        np.testing.assert_array_equal(getattr(m.opt, field), getattr(exported.opt, field), err_msg=field)
    for field in ("body_mass", "body_inertia", "actuator_gainprm", "geom_size", "pair_solreffriction"):
        np.testing.assert_array_equal(getattr(m, field), getattr(exported, field), err_msg=field)
    runs = mujoco_c.setup([design], np.array([45.0], np.float32), SHORT, 1)
    # The start pose is float32 IK: the engine's batched gait program and the export's one-run program are
    # compiled with different XLA options, which may round a joint angle 1 ulp apart (measured 1.2e-7 rad).
    np.testing.assert_allclose(runs.batch.qpos[0], exported.key("start").qpos, rtol=0, atol=5e-7)
    assert m.nsensordata == 3 + 3 + 4 + 16 + 16 + 4 * (3 + 3 + 3)


# Designs of every topology (spec.topology) and every effector, on every surface, for the field checks.
TOPOLOGIES = [Design.from_dict(d.to_dict()) for d in random_designs(3, seed=21)] + [
    CARBON.replace(obstacle="step", obstacle_height_m=0.012, obstacle_at_m=0.2, heading_deg=30.0),
    Design.baseline().replace(obstacle="ridge", obstacle_height_m=0.01, obstacle_width_m=0.04, heading_deg=-75.0),
    Design.baseline().replace(
        obstacle="crack", obstacle_width_m=0.02, obstacle_at_m=0.3, effector="claw", surface="rough_concrete_brick"
    ),
    Design.baseline().replace(obstacle="crack", obstacle_width_m=0.03, effector="magnet", surface="painted_steel"),
]
# (rtol, atol) of the fields the builder sets or MuJoCo's set_const derives from them: the builder's
# float32 numbers (fields.assignments) against the compiler's float64 ones, as tests/test_build.py
# measured them for MJX; set_const derives in float64 here, so its fields are as close as their inputs.
C_TOLERANCES = {
    "jnt_range": ANGLES,
    "actuator_ctrlrange": ANGLES,
    "body_subtreemass": SUMS,
    "dof_M0": SUMS,
    "body_invweight0": INVERSE,
    "dof_invweight0": INVERSE,
    "actuator_acc0": INVERSE,
}
# The compiled fields that differ between designs of one topology but that the batch cannot expand are
# no arrays (stat.meaninertia, extent, center: the solver's scale and the rendering's), so every array
# field is compared: a new design-dependent number in spec.py fails here until the builder sets it.


def _arrays(m: mujoco.MjModel) -> dict:
    return {name: getattr(m, name) for name in mj_batch.MODEL_FIELDS if not name.startswith("opt.")}


@pytest.mark.parametrize("topology", ["flat", "raised", "crack"])
def test_expanded_fields_are_the_compiled_scenes(topology):
    """Each run's model (the template with its expanded fields, after set_const) against the MjSpec
    compile of its own design and angle, every array field: no design needs a model of its own."""
    designs = [d for d in TOPOLOGIES if spec.topology(d) == topology]
    angles = np.array([30.0, 135.0], np.float32)
    runs = mujoco_c.setup(designs, angles, SHORT, 2)
    for i in range(len(runs.design)):
        got, want = runs.batch.get_model(i), mujoco_c.scene(designs[i // 2], float(angles[i % 2]))
        np.testing.assert_array_equal(got.opt.gravity, want.opt.gravity)
        for name, value in _arrays(want).items():
            rtol, atol = C_TOLERANCES.get(name, SPEC)
            np.testing.assert_allclose(getattr(got, name), value, rtol=rtol, atol=atol, err_msg=f"{name}, run {i}")


def test_results_are_bit_identical_at_any_thread_count():
    """mujoco.batch promises one MjData per simulation's results at any thread count; the engine's
    numpy and jitted fold are deterministic, so every metric is equal bit for bit, run to run too."""
    designs, angles = TOPOLOGIES[:2] + TOPOLOGIES[3:4], [45.0, 90.0]
    one, _ = mujoco_c.simulate_batch(designs, angles, SHORT, threads=1)
    for threads in (2, 3):
        again, _ = mujoco_c.simulate_batch(designs, angles, SHORT, threads=threads)
        for key in one:
            np.testing.assert_array_equal(again[key], one[key], err_msg=f"{key} at {threads} threads")


def test_a_run_that_goes_nan_is_a_flagged_row():
    """A run whose state goes NaN stops (its warnings rise) and is recorded as not finite: fallen,
    its row flagged; the other runs of its batch run on untouched."""
    designs = [Design.baseline(), CARBON]
    runs = mujoco_c.setup(designs, np.array([90.0], np.float32), SHORT, 2)
    clean = mujoco_c.run_metrics(runs, SHORT)[0]
    runs = mujoco_c.setup(designs, np.array([90.0], np.float32), SHORT, 2)
    runs.batch.qvel[1, 0] = np.nan
    out = mujoco_c.run_metrics(runs, SHORT)[0]
    assert list(out["finite"]) == [True, False] and list(out["fell"]) == [bool(clean["fell"][0]), True]
    for key in clean:
        np.testing.assert_array_equal(out[key][0], clean[key][0], err_msg=key)


def test_rows_after_a_fall_are_not_read(monkeypatch):
    """The fold stops at a fall: what the fallen robot does next, even NaN rows, changes none of its
    metrics (it stays finite, and peels no later), and the run beside it is untouched."""
    designs = [Design.baseline().replace(effector="magnet", surface="painted_steel"), Design.baseline()]
    cfg = RunConfig(duration_s=3.0)  # the magnet falls at 90 deg at ~1.4 s (docs/commands.md)
    closed_loop = mujoco_c.closed_loop

    def nan_after(runs, cfg):
        sensordata, vacuum = closed_loop(runs, cfg)
        sensordata[runs.params.suction == 0, round(2.0 / spec.TIMESTEP_S) :] = np.nan
        return sensordata, vacuum

    clean = mujoco_c.simulate_batch(designs, [90.0], cfg)[0]
    monkeypatch.setattr(mujoco_c, "closed_loop", nan_after)
    garbled = mujoco_c.simulate_batch(designs, [90.0], cfg)[0]
    assert list(clean["fell"][:, 0]) == [True, False] and clean["fell_at_s"][0, 0] < 2.0 and clean["finite"].all()
    for key in clean:
        np.testing.assert_array_equal(garbled[key], clean[key], err_msg=key)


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
