"""Electrical power drawn from the battery.

Each servo is a DC motor behind a gearbox, driven by PWM from a fixed supply: the
controller sets the applied voltage V_app = V * f / tau_stall (f the actuator force, at
most the stall torque), the joint damping is the back-EMF, and the winding carries
I = (f - b*omega) / k_t. The supply delivers V_app * I: copper loss R I^2 (so holding a
load costs power) plus mechanical power; a hobby driver does not regenerate, so it is
not below zero. Pumps run all the time and draw more the harder they pull (their load is
the manifold's vacuum), each open valve holds its coil, the electronics draw a constant.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import jax.numpy as jnp

from wallbot_mjx.robot import components

if TYPE_CHECKING:  # for annotations: Params is read by field (duck-typed pytree), never built here
    from wallbot_mjx.robot.design import Params


class Power(NamedTuple):
    """Battery-side power, W (scalars)."""

    servos: jnp.ndarray
    pumps: jnp.ndarray
    valves: jnp.ndarray
    electronics: jnp.ndarray

    @property
    def total(self):
        """Returns the sum of the four draws, W."""
        return self.servos + self.pumps + self.valves + self.electronics


def back_emf_nm_s_rad(p: Params) -> jnp.ndarray:
    """Returns the motor's back-EMF as a damping b = tau_stall / omega_no_load.

    At the force limit the servo follows its torque-speed line tau = tau_stall (1 - omega / omega_no_load).
    """
    return p.servo_stall_torque_nm / p.servo_no_load_speed_rad_s


def torque_constant_nm_a(p: Params) -> jnp.ndarray:
    """Returns the output torque per winding ampere, from the stall point: tau_stall / (I_stall - I_idle)."""
    return p.servo_stall_torque_nm / (p.servo_stall_current_a - p.servo_idle_current_a)


def winding_torque_nm(p: Params, force, velocity) -> jnp.ndarray:
    """Returns the torque the winding's current makes (shape of `force`).

    That is the actuator force less the back-EMF's share, f - b*omega. Copper loss, what heats a
    servo, goes with its square.
    """
    return force - back_emf_nm_s_rad(p) * velocity


def servo_power_w(p: Params, force, velocity) -> jnp.ndarray:
    """Returns the supply-side power of each servo (shape of `force`), from actuator force and joint speed."""
    current = winding_torque_nm(p, force, velocity) / torque_constant_nm_a(p)
    applied_voltage = p.servo_voltage_v * force / p.servo_stall_torque_nm
    return jnp.maximum(applied_voltage * current, 0.0) + p.servo_voltage_v * p.servo_idle_current_a


def servo_current_a(p: Params, force, velocity) -> jnp.ndarray:
    """Returns the current each servo draws from its supply (shape of `force`).

    That is the winding current while the driver drives along the force,
    max(sgn(f) (f - b*omega), 0) / k_t, plus the idle current.

    An analog servo (MG996R) drives its motor in pulses at its 50 Hz frame rate, each longer than
    the winding's L/R (7 mH / 2 ohm = 3.5 ms, measured on an opened MG996R: data file), so over a
    frame its supply carries the winding current, this. A driver that chops at kHz (digital
    servos) draws only the duty times it (V_app I / V, what servo_power_w charges), so for those
    this is an upper bound: the safe side of a supply limit.
    """
    driving = jnp.maximum(jnp.sign(force) * winding_torque_nm(p, force, velocity), 0.0)
    return driving / torque_constant_nm_a(p) + p.servo_idle_current_a


def battery_current_a(p: Params, servo_current, other_w) -> jnp.ndarray:
    """Returns the battery's current at its nominal voltage.

    That is the regulator's output (servo voltage x the servos' summed current `servo_current`, A)
    through the converter, plus `other_w` W drawn directly (pumps, valves, electronics).
    """
    efficiency = components.constant("electronics", "servo_converter_efficiency")
    return (p.servo_voltage_v * servo_current / efficiency + other_w) / p.battery_voltage_v


def pump_power_w(p: Params, load) -> jnp.ndarray:
    """Returns the pumps' draw against `load`, the vacuum they pull as a fraction of their maximum.

    It rises from the free-flow fraction of the rated power up to the rating, linear between (data file).
    """
    return p.n_pumps * p.pump_power_w * (p.pump_free_power_fraction + (1.0 - p.pump_free_power_fraction) * load)


def power(p: Params, servo_force, servo_velocity, valve_open, pump_load) -> Power:
    """Returns the battery-side power by consumer, W.

    Args:
        p: the robot's parameters.
        servo_force: the servos' actuator forces (16,).
        servo_velocity: the servos' joint speeds (16,).
        valve_open: which cups' valves are open (4,) bool.
        pump_load: the pumps' load () (adhesion.pump_load).
    """
    efficiency = components.constant("electronics", "servo_converter_efficiency")
    return Power(
        servos=servo_power_w(p, servo_force, servo_velocity).sum() / efficiency,
        pumps=pump_power_w(p, pump_load),
        valves=valve_open.sum() * p.valve_power_w,
        electronics=jnp.asarray(components.constant("electronics", "power_w")),
    )
