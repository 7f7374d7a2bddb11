"""Limits from practice (issue 12): the new metrics against closed-form statics, and the
constraints and objectives that read them.

Physics: MuJoCo C holds (all four cups on, no gait) of two designs on a floor, a vertical wall
and a ceiling, 2 s each: one batch, a few seconds. Nothing moves in a hold, so statics applies:
the cups' loads balance gravity, and every signal is a constant, whose RMS is itself.
Fold: synthetic step streams of known torques through fold.accumulate / summarize, whose RMS,
runs above the rating and currents have closed forms.
"""

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from wallbot_mjx.engines import fold, mujoco_c
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.robot import adhesion, components, ik, mass, spec
from wallbot_mjx.robot.design import Design, Params
from wallbot_mjx.study import config, optimisers, tables

G = components.constant("physics", "gravity_m_s2")
DESIGNS = {"mg996r": Design.baseline(), "ds3218": Design.baseline().replace(servo="ds3218")}
ANGLES = (0.0, 90.0, 180.0)  # floor, wall, ceiling
HOLD = RunConfig(duration_s=2.0, hold=True)  # measured over [0.5, 2) s, after the cups settle
CAP = adhesion.LOAD_FACTOR_CAP


@pytest.fixture(scope="module")
def holds() -> dict:
    out, _ = mujoco_c.simulate_batch(list(DESIGNS.values()), list(ANGLES), HOLD)
    return {(name, angle): {k: np.asarray(v)[i, j] for k, v in out.items()}
            for i, name in enumerate(DESIGNS) for j, angle in enumerate(ANGLES)}


def weight_n(d: Design) -> float:
    return float(mass.total_mass_kg(Params.from_designs(d))) * G


def test_holds_stay_put(holds):
    """What the closed forms below assume: every hold stays on, sealed and still."""
    for run in holds.values():
        assert not run["fell"] and not run["peeled"] and run["finite"]
        assert abs(run["climb_speed_m_s"]) < 5e-4  # the soft-contact creep, < 0.5 mm/s (test_physics)


@pytest.mark.parametrize("name", DESIGNS)
def test_pull_off_on_a_ceiling_is_a_quarter_of_the_weight(holds, name):
    """Upside down, the four cups carry the weight straight off the wall: sum(F - N) = m g, and
    with the robot symmetric front-back and left-right each cup carries m g / 4, so the pull-off
    margin is F / (m g / 4) (Schmalz's load case I)."""
    d, run = DESIGNS[name], holds[(name, 180.0)]
    expected = run["cup_force_n"] / (weight_n(d) / 4)
    # Statics is exact for a still robot; what is left is the hold's residual motion (servo
    # torques steady to 1e-3 N m) and float32: 0.03 % measured. 0.5 % is far inside the spread
    # a wrong load would make (a missed cup, m g / 3, is 33 %).
    assert run["min_pull_off_margin"] == pytest.approx(expected, rel=5e-3)


@pytest.mark.parametrize("name", DESIGNS)
def test_pull_off_on_a_wall_balances_the_tipping_moment(holds, name):
    """On a vertical wall the weight, at the height h of the centre of mass, tips the robot off the
    wall about the lower cups: the upper pair is pulled with P = m g (h - h_cup) / (2 d), d the
    distance between the rows of cups. h_cup: the legs hold the cups at their ball joints, which
    carry no moment, so the shear at the face acts on the legs h_cup above the wall."""
    d, run = DESIGNS[name], holds[(name, 90.0)]
    p = Params.from_designs(d)
    m = spec.compile_model(d, 90.0)
    data = mujoco.MjData(m)
    index = spec.index(m)
    data.qpos[index.leg_qpos.reshape(-1)] = np.asarray(ik.stance_angles(p)).reshape(-1)
    mujoco.mj_forward(m, data)
    h = data.subtree_com[0][2]  # the whole robot's, at the stance the hold holds
    faces = data.site_xpos[index.cup_sites]
    rows = faces[:, 1].max() - faces[:, 1].min()
    pull = weight_n(d) * (h - d.cup_height_m) / (2 * rows)
    # Left out: the cups' own weight below their joints, the joints' springs, the body's sag in
    # the hold (it shortens h by ~1 mm); together 2.4 % (baseline) here. 5 % is twice that, and
    # a lever taken from the wall (h) instead of the joints would be 20 % off.
    assert run["min_pull_off_margin"] == pytest.approx(run["cup_force_n"] / pull, rel=0.05)


@pytest.mark.parametrize("name", DESIGNS)
def test_shear_on_a_wall_is_at_most_a_quarter_of_the_weight_per_cup(holds, name):
    """Along a vertical wall the cups' friction carries the weight: the tangential forces sum to
    m g, so the most loaded of four cups carries at least m g / 4 and the shear margin is at most
    mu F / (m g / 4). Below it by the legs' squeeze: the position servos hold the legs' diagonal
    stance against the sagging body, an internal force along the wall (~3-4 N a cup)."""
    d, run = DESIGNS[name], holds[(name, 90.0)]
    bound = float(Params.from_designs(d).friction) * run["cup_force_n"] / (weight_n(d) / 4)
    assert run["min_shear_margin"] <= bound * (1 + 1e-4)  # a strict bound; 1e-4: float32 sums
    assert run["min_shear_margin"] > 0.5 * bound  # the squeeze is internal, smaller than the weight's share
    # mu F / T and F / P bound the combined margin mu F / (T + mu P) from above where P > 0
    assert run["min_adhesion_margin"] <= min(run["min_shear_margin"], run["min_pull_off_margin"]) * (1 + 1e-4)


def test_on_a_floor_no_cup_is_pulled_off(holds):
    """On a floor the weight presses every cup onto it (F - N = -m g / 4 < 0): no pull-off load."""
    for name in DESIGNS:
        assert holds[(name, 0.0)]["min_pull_off_margin"] == CAP


@pytest.mark.parametrize("key", [(n, a) for n in DESIGNS for a in ANGLES])
def test_a_still_servo_has_its_static_torque_as_rms_and_one_current(holds, key):
    """The RMS of a constant is the constant: in a hold the RMS torque over the window is the
    static holding torque (peak_torque_ratio x stall; the joints at rest, the winding carries
    the actuator force), the peak current its RMS, and a servo above its rating never drops below.
    Not quite constant: the soft contacts' creep (< 0.5 mm/s) lets the torques drift up by up to
    6 % over the window on a floor or ceiling (0.185 -> 0.196 N m, ds3218 at 0 deg), 0.3 % on the
    wall, so the checks are the exact inequalities plus that drift."""
    d, run = DESIGNS[key[0]], holds[key]
    servo = components.spec("servo", d.servo)
    stall, continuous = servo["stall_torque_nm"], servo["stall_torque_nm"] * servo["continuous_torque_fraction"]
    rms, peak = run["rms_torque_ratio"] * continuous, run["peak_torque_ratio"] * stall
    # RMS <= max for any signal (1e-3: the back-EMF share b omega of a creeping joint, ~5e-5 N m);
    # RMS >= 0.95 max: a drift of up to 6 % puts the RMS ~3 % under its end (2.6 % measured).
    assert 0.95 * peak <= rms <= peak * (1 + 1e-3)
    assert 0.95 * run["servo_current_peak_a"] <= run["servo_current_rms_a"] <= run["servo_current_peak_a"] * (1 + 1e-3)
    if peak < continuous:  # never above the rating
        assert run["time_above_continuous_s"] == 0.0
    if run["time_above_continuous_s"] == np.inf:  # above it throughout: its RMS is too
        assert run["rms_torque_ratio"] > 1.0
    if key[1] == 90.0 and abs(run["rms_torque_ratio"] - 1.0) > 0.01:  # steady to 0.3 % on the wall: 1 %
        assert (run["time_above_continuous_s"] == np.inf) == (run["rms_torque_ratio"] > 1.0)


@pytest.mark.parametrize("key", [(n, a) for n in DESIGNS for a in ANGLES])
def test_hold_currents_follow_torques_power_and_ratings(holds, key):
    """Held still (omega = 0), servo i draws |tau_i| / k_t + idle and the power model charges it
    V tau_i^2 / (tau_stall k_t) + V idle. With only the largest |tau| known (peak_torque_ratio),
    the sum of |tau_i| lies between it and Cauchy-Schwarz's sqrt(16 sum tau_i^2), which the servo
    power gives: the current is bounded by two metrics computed by other code."""
    d, run = DESIGNS[key[0]], holds[key]
    servo = components.spec("servo", d.servo)
    stall, volts, idle = servo["stall_torque_nm"], servo["voltage_v"], servo["idle_current_a"]
    k_t = stall / (servo["stall_current_a"] - idle)
    efficiency = components.constant("electronics", "servo_converter_efficiency")
    sum_sq = (run["servo_power_w"] * efficiency - 16 * volts * idle) * stall * k_t / volts
    windings = run["servo_current_peak_a"] - 16 * idle
    # 1 %: the hold's torque wander and float32 (the bounds are exact for constant torques)
    assert run["peak_torque_ratio"] * stall / k_t * 0.99 <= windings <= np.sqrt(16 * sum_sq) / k_t * 1.01
    # The ratios read the data file's ratings; the battery carries the regulator's input and the rest.
    regulator = components.spec("regulator", d.regulator)
    battery = components.spec("battery", d.battery)
    assert run["regulator_peak_ratio"] == pytest.approx(run["servo_current_peak_a"] / regulator["peak_current_a"])
    assert run["regulator_continuous_ratio"] == pytest.approx(
        run["servo_current_rms_a"] / regulator["continuous_current_a"])
    others = run["pump_power_w"] + run["valve_power_w"] + run["electronics_power_w"]
    drawn = (volts * run["servo_current_peak_a"] / efficiency + others) / battery["voltage_v"]
    assert run["battery_current_peak_a"] == pytest.approx(drawn, rel=0.01)  # constants, 1 %: as above
    assert run["battery_current_ratio"] == pytest.approx(
        run["battery_current_peak_a"] / battery["max_continuous_discharge_a"])


# --- the fold on synthetic steps -------------------------------------------------------------

STEPS = HOLD.n_steps  # 1000 steps of 2 ms; the hold's window is steps 250..999 (0.5 s to 2 s)
T = np.arange(STEPS) * spec.TIMESTEP_S


def fold_metrics(d: Design, servo_force: np.ndarray, servo_speed=None) -> dict:
    """fold's metrics of a still robot on four sealed cups whose servos exert servo_force (n, 16)."""
    p = Params.from_designs(d)
    n = len(servo_force)
    cup = np.tile(np.array([[30.0, 3.0, 0.0]], np.float32), (4, 1))
    values = dict(
        t=T[:n], torso_pos=np.tile([0.0, 0.0, float(p.standoff_m)], (n, 1)), torso_up=np.ones(n),
        torso_yaw=np.zeros(n),
        finite=np.ones(n, bool), servo_force=servo_force,
        servo_speed=np.zeros((n, 16)) if servo_speed is None else servo_speed,
        faces=np.zeros((n, 4, 3)), axis_cos=np.ones((n, 4)), cup_force=np.tile(cup, (n, 1, 1)),
        applied=np.full((n, 4), float(adhesion.cup_force_n(p))), vacuum=np.ones((n, 4)),
        valve_open=np.ones((n, 4), bool), loaded=np.ones((n, 4), bool), body_xy=np.zeros((n, 2)),
        reachable=np.ones((n, 4), bool))
    steps = fold.Observation(**{k: jnp.asarray(v, jnp.float32 if np.asarray(v).dtype.kind == "f" else None)
                                for k, v in values.items()})
    first = fold.initial_accumulator(jnp.zeros((4, 3)), jnp.ones(4, bool))
    acc = jax.lax.scan(lambda a, o: (fold.accumulate(p, HOLD, a, o)[0], None), first, steps)[0]
    return {k: float(v) for k, v in fold.summarize(p, acc, *fold.window(p, HOLD)).items()}


def continuous_nm(d: Design) -> float:
    servo = components.spec("servo", d.servo)
    return servo["stall_torque_nm"] * servo["continuous_torque_fraction"]


def test_rms_of_a_sine_is_its_amplitude_over_root_two():
    """One servo swings sinusoidally over whole periods of the window: RMS = A / sqrt(2) (the
    samples of whole periods sum sin^2 to exactly half their number)."""
    d = Design.baseline()
    amplitude = 1.2 * continuous_nm(d)
    force = np.zeros((STEPS, 16))
    force[:, 5] = amplitude * np.sin(2 * np.pi * T / 0.25)  # six periods of 0.25 s in the 1.5 s window
    out = fold_metrics(d, force)
    # float32 sums of 750 squares: 1e-5
    assert out["rms_torque_ratio"] == pytest.approx(amplitude / np.sqrt(2) / continuous_nm(d), rel=1e-5)


def test_time_above_joins_the_window_ends_and_is_inf_when_never_below():
    """Runs above the rating at [0.5, 0.6) s, [1.0, 1.2) s and [1.8, 2.0) s: the window's gait
    cycles repeat, so its last run goes on into its first, 0.2 + 0.1 = 0.3 s, longer than the
    middle one; make the middle longer and it wins. A servo above it throughout never cools: inf."""
    d = Design.baseline()
    above = 1.1 * continuous_nm(d)

    def runs(*spans):
        force = np.zeros((STEPS, 16))
        for lo, hi in spans:
            force[(T >= lo - 1e-9) & (T < hi - 1e-9), 3] = -above  # either sign heats the winding
        return force

    dt = spec.TIMESTEP_S
    assert fold_metrics(d, runs((0.5, 0.6), (1.0, 1.2), (1.8, 2.0)))["time_above_continuous_s"] == (
        pytest.approx(0.3, abs=dt / 2))  # ends joined: 0.1 + 0.2 beat the middle 0.2
    assert fold_metrics(d, runs((0.5, 0.55), (1.0, 1.4), (1.9, 2.0)))["time_above_continuous_s"] == (
        pytest.approx(0.4, abs=dt / 2))  # the middle run, longer than the joined ends (0.15)
    assert fold_metrics(d, runs((0.0, 2.0)))["time_above_continuous_s"] == np.inf
    assert fold_metrics(d, runs())["time_above_continuous_s"] == 0.0


def test_current_is_the_sum_of_torque_over_k_t_plus_idle():
    """Held still, each servo draws |tau| / k_t + idle; its battery carries that at the servo
    voltage through the converter, plus the pumps, valves and electronics."""
    d = Design.baseline()
    servo = components.spec("servo", d.servo)
    k_t = servo["stall_torque_nm"] / (servo["stall_current_a"] - servo["idle_current_a"])
    torques = np.linspace(-0.4, 0.5, 16)  # a hold's spread of torques, both signs
    out = fold_metrics(d, np.tile(torques, (STEPS, 1)))
    expected = np.sum(np.abs(np.float32(torques)) / k_t + servo["idle_current_a"])
    assert out["servo_current_peak_a"] == pytest.approx(expected, rel=1e-5)  # float32
    assert out["servo_current_rms_a"] == pytest.approx(expected, rel=1e-5)
    others = out["pump_power_w"] + out["valve_power_w"] + out["electronics_power_w"]
    battery = components.spec("battery", d.battery)
    efficiency = components.constant("electronics", "servo_converter_efficiency")
    assert out["battery_current_peak_a"] == pytest.approx(
        (servo["voltage_v"] * expected / efficiency + others) / battery["voltage_v"], rel=1e-5)
    # The shear and pull-off margins of these cups: mu F / 3 N and F / (F - 30 N)
    force = float(adhesion.cup_force_n(Params.from_designs(d)))
    assert out["min_shear_margin"] == pytest.approx(float(Params.from_designs(d).friction) * force / 3.0, rel=1e-5)
    assert out["min_pull_off_margin"] == pytest.approx(force / (force - 30.0), rel=1e-5)


def test_a_backdriven_servo_draws_more_and_a_regenerating_one_only_idle():
    """I = max(sgn(f) (f - b omega), 0) / k_t: a load that turns the servo against its force
    (lowering) adds the back-EMF to the winding current; one that it drives faster than its
    force would (overhauling, f - b omega of the other sign) draws none from the supply."""
    d = Design.baseline()
    servo = components.spec("servo", d.servo)
    k_t = servo["stall_torque_nm"] / (servo["stall_current_a"] - servo["idle_current_a"])
    b = servo["stall_torque_nm"] / servo["no_load_speed_rad_s"]
    force, speed = np.zeros((STEPS, 16)), np.zeros((STEPS, 16))
    force[:, 0], speed[:, 0] = 0.3, -1.0  # backdriven
    force[:, 1], speed[:, 1] = 0.3, 5.0  # 0.3 - 0.144 * 5 < 0: regenerating
    out = fold_metrics(d, force, speed)
    expected = (0.3 + b) / k_t + 16 * servo["idle_current_a"]
    assert out["servo_current_peak_a"] == pytest.approx(expected, rel=1e-5)


# --- data, constraints and objectives ---------------------------------------------------------

def test_limits_come_from_the_data_file():
    data = components.catalogue()
    defaults = config.Constraints()
    assert defaults.shear_margin_at_least == data["safety_factors"]["shear"] == 2.0
    assert defaults.pull_off_margin_at_least == data["safety_factors"]["pull_off"] == 2.0
    assert defaults.adhesion_margin_at_least == data["safety_factors"]["combined"] == 1.5
    assert defaults.time_above_continuous_at_most_s == data["servo_thermal"]["time_above_continuous_s"]
    assert defaults.climb_height_per_charge_at_least_m == 0.0  # no mission unless a sweep sets one
    for path in ("quick.toml", "full.toml"):  # on by default, at the defaults
        assert config.load(config_path(path)).constraints == defaults
    for section in ("safety_factors", "servo_thermal", *(f"regulators.{r}" for r in data["regulators"])):
        table = data
        for part in section.split("."):
            table = table[part]
        assert table["source"], section
    for name, entry in data["regulators"].items():
        assert entry["peak_current_a"] >= entry["continuous_current_a"] > 0 and entry["mass_kg"] > 0, name
    for name, entry in data["batteries"].items():
        assert entry["capacity_ah"] * entry["voltage_v"] == pytest.approx(entry["energy_wh"], rel=0.01), name
        if "c_rating" in entry:  # a LiPo's label: C x capacity
            assert entry["max_continuous_discharge_a"] == pytest.approx(entry["c_rating"] * entry["capacity_ah"])
    for name, entry in data["servos"].items():
        assert 0 < entry["continuous_torque_fraction"] < 1, name


def config_path(name: str):
    from pathlib import Path

    return Path(__file__).parents[1] / "sweeps" / name


def test_the_regulator_is_a_component_with_mass():
    light, heavy = (Design.baseline().replace(regulator=r) for r in ("pololu_d24v150f6", "hobbywing_ubec_10a"))
    gained = float(mass.total_mass_kg(Params.from_designs(heavy)) - mass.total_mass_kg(Params.from_designs(light)))
    assert gained == pytest.approx(0.036 - 0.019, abs=1e-6)  # float32 sums of ~2 kg: 1e-6 kg
    with pytest.raises(ValueError, match="regulator: unknown choice"):
        Design.baseline().replace(regulator="nope")


PASSING = {"finite": True, "measured_s": 8.0, "fell": False, "peeled": False, "reachable": True,
           "peak_torque_ratio": 0.5, "min_adhesion_margin": 3.0, "min_shear_margin": 3.0,
           "min_pull_off_margin": 3.0, "rms_torque_ratio": 0.5, "time_above_continuous_s": 1.0,
           "regulator_peak_ratio": 0.5, "regulator_continuous_ratio": 0.5, "battery_current_ratio": 0.2,
           "climb_height_per_charge_m": 0.0}
BREAKS = {  # metric: (a value past its default limit, the reason's name)
    "min_shear_margin": (1.99, "shear margin"),
    "min_pull_off_margin": (1.99, "pull-off margin"),
    "rms_torque_ratio": (1.01, "servo rms torque"),
    "time_above_continuous_s": (np.inf, "servo time above rating"),
    "regulator_peak_ratio": (1.01, "regulator peak current"),
    "regulator_continuous_ratio": (1.01, "regulator continuous current"),
    "battery_current_ratio": (1.01, "battery current"),
}


def test_each_limit_is_a_named_constraint():
    limits = config.Constraints()
    assert limits.violations(PASSING) == []  # a design that does not climb passes: no mission by default
    for metric, (value, reason) in BREAKS.items():
        assert limits.violations({**PASSING, metric: value}) == [reason], metric
    mission = dataclasses.replace(limits, climb_height_per_charge_at_least_m=10.0)
    assert mission.violations({**PASSING, "climb_height_per_charge_m": 9.9}) == ["climb height per charge"]
    assert mission.violations({**PASSING, "climb_height_per_charge_m": 10.0}) == []


BASE_SWEEP = {"name": "t", "samples": 4, "sampler": "random", "inclinations_deg": [90], "duration_s": 8.0,
              "design": {"a1_m": [0.05, 0.09]}}


def test_the_second_objective_is_power_or_range():
    assert config.parse(BASE_SWEEP).objectives == config.OBJECTIVES  # today's default
    farther = config.parse({**BASE_SWEEP, "objectives": {"climb_height_per_charge_m": "max", "climb_speed_m_s": "max"}})
    assert farther.objectives == {"climb_speed_m_s": "max", "climb_height_per_charge_m": "max"}  # speed first
    parsed = config.parse({**BASE_SWEEP, "constraints": {"climb_height_per_charge_at_least_m": 50.0}})
    assert parsed.constraints.climb_height_per_charge_at_least_m == 50.0
    for bad in ({"climb_speed_m_s": "max", "climb_height_per_charge_m": "min"},
                {"climb_speed_m_s": "max", "mean_power_w": "min", "climb_height_per_charge_m": "max"},
                {"climb_speed_m_s": "max", "mass_kg": "min"}, {"climb_speed_m_s": "max"}):
        with pytest.raises(ValueError, match="objectives: the sweep optimises"):
            config.parse({**BASE_SWEEP, "objectives": bad})


def test_front_and_search_follow_the_chosen_objective():
    """Three feasible designs: fast and thirsty with a small battery, slow and frugal, and one
    with the big battery that goes farthest. By power the front is the first two; by range, the
    fast one and the far one."""
    farther = config.parse({**BASE_SWEEP, "objectives": {"climb_speed_m_s": "max", "climb_height_per_charge_m": "max"}})
    rows = []
    for i, (speed, watts, height) in enumerate([(0.012, 40.0, 30.0), (0.006, 20.0, 25.0), (0.010, 45.0, 60.0)]):
        metrics = {m: np.float32(1.0) for m in fold.METRICS}
        metrics.update(fell=False, peeled=False, reachable=True, finite=True, climb_speed_m_s=speed,
                       mean_power_w=watts, climb_height_per_charge_m=height)
        rows.append({"design_id": i, "inclination_deg": 90.0, **Design.baseline().to_dict(), **metrics,
                     "feasible": True, "reason": ""})
    by_power = tables.designs(rows, config.parse(BASE_SWEEP))
    by_range = tables.designs(rows, farther)
    assert [d["pareto_rank"] for d in by_power] == [0, 0, 1]
    assert [d["pareto_rank"] for d in by_range] == [0, 1, 0]
    scalarise = optimisers.Scalarise(by_range, farther.objectives)
    assert scalarise.ideal.tolist() == pytest.approx([0.012, 60.0])  # the best of each, both maximised
    assert scalarise(by_range[2], 0.0) < scalarise(by_range[0], 0.0)  # all weight on range: the far one
    assert scalarise(by_range[0], 1.0) < scalarise(by_range[2], 1.0)  # all on speed: the fast one
    assert optimisers.Scalarise(by_power, config.OBJECTIVES).ideal.tolist() == pytest.approx([0.012, 20.0])  # the default pair
