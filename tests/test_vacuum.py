"""The pump-down, the pump curve and the lip's leak against closed forms of vacuum practice."""

import dataclasses

import numpy as np
import pytest

from wallbot_mjx.robot import adhesion, components, power
from wallbot_mjx.robot.design import Design, Params

ATM_PA = components.constant("physics", "atmosphere_kpa") * 1e3


def params(lip_gap_um: float | None = None, **changes) -> Params:
    """The baseline's Params with design changes and, optionally, the surface's lip gap set directly."""
    p = Params.from_designs(Design.baseline().replace(**changes))
    return p if lip_gap_um is None else dataclasses.replace(p, lip_gap_um=np.float32(lip_gap_um))


def step_until(p: Params, wait_s: float, dt: float = 1e-4) -> float:
    """The vacuum fraction of one sealed cup after `wait_s` of update_vacuum's steps."""
    vacuum, open_ = np.zeros(4, np.float32), np.ones(4, bool)
    for _ in range(int(round(wait_s / dt))):
        vacuum = adhesion.update_vacuum(p, vacuum, open_, open_, dt)
    return float(vacuum[0])


def test_an_ideal_pump_down_is_the_textbook_exponential():
    """A pump of constant speed S and no leak: P(t) = P_atm exp(-S t / V), so the vacuum v
    reaches a fraction f of the set point after -V/S ln(1 - f v_set / P_atm)."""
    p = Params(**{**vars(params(lip_gap_um=0.0)), "pump_max_vacuum_kpa": np.float32(1e9)})  # flat pump curve
    volume, speed = float(adhesion.cup_volume_m3(p)), float(p.n_pumps * p.pump_flow_m3_s)
    expected = -volume / speed * np.log1p(-adhesion.LOAD_VACUUM * float(p.vacuum_kpa) * 1e3 / ATM_PA)
    assert float(adhesion.load_wait_s(p)) == pytest.approx(expected, rel=1e-3)  # float32 roots of a near-flat curve


@pytest.mark.parametrize("gap_um", [0.0, 5.0, 11.0])
def test_the_steps_reach_the_load_vacuum_when_the_closed_form_says(gap_um):
    p = params(lip_gap_um=gap_um)
    wait = float(adhesion.load_wait_s(p))
    # Euler steps of 0.1 ms on a ~0.1 s pump-down: 1e-3 of the set point either side of the mark
    assert step_until(p, 0.98 * wait) < adhesion.LOAD_VACUUM < step_until(p, 1.02 * wait) + 1e-3


def test_the_held_vacuum_balances_the_pumps_against_the_leak():
    p = params(lip_gap_um=14.0, vacuum_kpa=65.0)  # a leak the pumps cannot beat to the set point
    held_pa = float(adhesion.held_vacuum_fraction(p)) * 65e3
    speed = float(p.n_pumps * p.pump_flow_m3_s) * (1 - held_pa / (float(p.pump_max_vacuum_kpa) * 1e3))
    inflow = ATM_PA * float(adhesion.leak_m3_s_pa(p)) * held_pa
    assert (ATM_PA - held_pa) * speed == pytest.approx(inflow, rel=1e-4)  # float32 root of a quadratic
    assert held_pa < 65e3 and float(adhesion.load_wait_s(p)) == np.inf
    assert step_until(p, 2.0) == pytest.approx(held_pa / 65e3, abs=2e-3)  # the steps settle there too


def test_the_lip_leak_is_poiseuille_flow_through_the_gap():
    """Q = perimeter h^3 dp / (12 mu w): a 40 mm cup at 50 kPa leaks 0.0009 L/min through 1 um
    and 0.9 L/min through 10 um (the data file's figures): the h^3 law."""
    per_l_min = {gap: float(adhesion.leak_m3_s_pa(params(lip_gap_um=gap))) * 50e3 * 6e4 for gap in (1.0, 10.0)}
    assert per_l_min[1.0] == pytest.approx(0.00088, rel=0.05) and per_l_min[10.0] == pytest.approx(0.88, rel=0.05)


def test_the_pumps_draw_more_the_harder_they_pull():
    p = params()
    free, full = (float(power.pump_power_w(p, load)) for load in (0.0, 1.0))
    assert full == pytest.approx(float(p.n_pumps * p.pump_power_w))
    assert free == pytest.approx(full * components.spec("pump", "diaphragm_12v_370")["free_flow_power_fraction"])


@pytest.mark.parametrize("effectors", [("suction_cup",), ("suction_cup", "claw", "magnet")])
def test_the_c_engines_numpy_block_steps_as_the_mjx_step(effectors):
    """vacuum_steps (numpy, a block of k steps of R runs) against k calls of step_vacuum, the MJX
    rollout's own step, over random valves, seals and vacuums; with claws and magnets among the
    runs, whose engagement ramp numpy skips otherwise."""
    rng = np.random.default_rng(0)
    designs = [Design.baseline().replace(effector=effectors[i % len(effectors)]) for i in range(6)]
    rates = adhesion.vacuum_rates(Params.from_designs(designs), 0.002)
    rates = type(rates)(*(np.broadcast_to(x, (6,))[:, None] for x in rates))  # (R, 1), as the engine holds them
    vacuum = rng.uniform(0.0, 1.0, (6, 4)).astype(np.float32)
    valve_open, is_sealed = rng.random((6, 5, 4)) < 0.7, rng.random((6, 4)) < 0.7
    block = adhesion.vacuum_steps(rates, vacuum, valve_open, is_sealed)
    for j in range(5):
        vacuum = adhesion.step_vacuum(rates, vacuum, valve_open[:, j], is_sealed)
        # the same float32 operations in numpy and XLA: equal here, 1e-6 allows a fused rounding
        np.testing.assert_allclose(block[:, j], vacuum, rtol=1e-6, atol=1e-7)
