"""The robot model (on the MuJoCo C engine, the one `auto` runs on a CPU) against closed-form statics and the
paper's reported trends; MJX runs the same model, checked against it by
benchmarks/engine_agreement.py and, behind `slow`, tests/test_engine_c.py."""

import numpy as np
import pytest

from wallbot_mjx.engines import fold
from wallbot_mjx.engines.fold import HOLD_SETTLE_S, RunConfig
from wallbot_mjx.engines.mujoco_c import simulate_batch
from wallbot_mjx.robot import adhesion, components, spec
from wallbot_mjx.robot.design import Design, Params

HOLD_S = 5.0
BASE = Design.baseline()


def total_mass(d: Design) -> float:
    return float(np.sum(spec.compile_model(d).body_mass))


def statics_vacuum_kpa(d: Design) -> float:
    """Vacuum at which four cups' friction just carries the weight on a vertical wall:
    4 mu F = m g (gravity along the wall adds no normal load; the tipping moment only
    shifts normal force between upper and lower cups)."""
    area = np.pi * (d.cup_diameter_m / 2) ** 2 * d.cup_area_factor
    friction = components.spec("surface", d.surface)["friction"]
    return total_mass(d) * components.constant("physics", "gravity_m_s2") / (4 * friction * area * 1e3)


THRESHOLD_KPA = statics_vacuum_kpa(BASE)
HOLD_DESIGNS = {
    "ample": BASE,  # 45 kPa: ~5x the statics threshold
    "below": BASE.replace(vacuum_kpa=0.85 * THRESHOLD_KPA),
    "above": BASE.replace(vacuum_kpa=1.6 * THRESHOLD_KPA),
    "none": BASE.replace(vacuum_kpa=0.0),
    "heavier": BASE.replace(payload_kg=0.5),
}


@pytest.fixture(scope="module")
def holds():
    out, _ = simulate_batch(
        list(HOLD_DESIGNS.values()), [90.0], RunConfig(duration_s=HOLD_SETTLE_S + HOLD_S, hold=True)
    )
    return {name: {k: v[i, 0] for k, v in out.items()} for i, name in enumerate(HOLD_DESIGNS)}


@pytest.fixture(scope="module")
def climbs():
    out, _ = simulate_batch([BASE], [0.0, 45.0, 90.0], RunConfig(duration_s=12.0))
    return {k: v[0] for k, v in out.items()}


def test_hold_with_ample_suction_moves_less_than_a_millimetre_in_five_seconds(holds):
    run = holds["ample"]
    assert not run["fell"] and not run["peeled"]
    assert abs(run["climb_speed_m_s"]) * HOLD_S < 1e-3


def test_slip_threshold_agrees_with_friction_statics(holds):
    # The simulated threshold lies in [0.85, 1.6] x the statics of 4 mu F = m g. Above it, not
    # at it: MuJoCo's soft friction creeps faster as the load nears mu*N (at 1.3x the cups
    # creep ~1 cm/s, tilt and lose their seal within a second), and the compliant servos
    # shift normal load between the cups. Below the statics nothing can hold it.
    below, above = holds["below"], holds["above"]
    assert below["fell"] or below["climb_speed_m_s"] < -2e-3, below
    assert not above["fell"] and abs(above["climb_speed_m_s"]) * HOLD_S < 5e-3, above


def test_without_suction_it_falls_and_the_metrics_say_so(holds):
    run = holds["none"]
    assert run["fell"]
    # a run that fell has no rates and no margins (fold.WINDOW_METRICS), and says when it fell
    assert all(np.isnan(run[key]) for key in fold.WINDOW_METRICS) and np.isfinite(run["fell_at_s"])


def test_holding_power_is_above_zero_and_grows_with_mass(holds):
    idle_w = (
        16 * components.spec("servo", BASE.servo)["voltage_v"] * components.spec("servo", BASE.servo)["idle_current_a"]
    )
    light, heavy = holds["ample"], holds["heavier"]
    assert light["servo_power_w"] > 2 * idle_w
    assert heavy["servo_power_w"] > light["servo_power_w"]
    assert heavy["mass_kg"] == pytest.approx(light["mass_kg"] + 0.5, rel=1e-5)


def test_baseline_climbs_slower_and_costlier_as_the_wall_steepens(climbs):
    speed, power = climbs["climb_speed_m_s"], climbs["mean_power_w"]
    assert not climbs["fell"].any() and not climbs["peeled"].any()
    assert (speed > 1e-3).all()
    assert speed[0] > speed[1] > speed[2]
    assert power[0] < power[1] < power[2]


def test_simulation_keeps_three_cups_attached(climbs):
    assert (climbs["min_attached_cups"] >= 3).all()


def test_cup_force_is_vacuum_times_effective_area():
    d = BASE
    expected = d.vacuum_kpa * 1e3 * np.pi * (d.cup_diameter_m / 2) ** 2 * d.cup_area_factor
    assert float(adhesion.cup_force_n(Params.from_designs(d))) == pytest.approx(expected, rel=1e-5)
