"""What a run tells the designer: speed, power, safety, endurance (one robot, scalars)."""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

from wallbot_mjx import adhesion, components, gait, mass
from wallbot_mjx.design import Params

# The keys of metrics.json / results.csv, in order, with what they mean.
METRICS = {
    "climb_speed_m_s": "body travel up-slope per second over whole gait cycles after warm-up (drift in hold mode)",
    "mean_power_w": "mean electrical power drawn from the battery over the same window",
    "servo_power_w": "part of mean_power_w drawn by the 16 servos (holding torque included)",
    "pump_power_w": "part drawn by the pumps",
    "valve_power_w": "part drawn by the solenoid valves",
    "electronics_power_w": "part drawn by controller and relay board",
    "energy_per_m_j": "mean_power_w / climb_speed_m_s (inf if it does not climb)",
    "cost_of_transport": "mean_power_w / (mass * g * climb_speed) (inf if it does not climb)",
    "slip_m": "largest travel of one cup along the wall while it had to hold",
    "fell": "the body left the wall, slid 0.2 m below its path, tilted past 45 deg or went NaN",
    "peeled": "a cup that had to hold lost its seal",
    "min_attached_cups": "fewest cups attached at any moment after the first 0.1 s",
    "peak_torque_ratio": "largest servo torque over its stall torque (1 = stalled)",
    "min_adhesion_margin": "smallest factor by which a holding cup's load could grow before it slips or peels",
    "endurance_s": "usable battery energy / mean_power_w",
    "climb_height_per_charge_m": "endurance_s * climb speed: distance up the surface per charge",
    "mass_kg": "total mass",
    "cup_force_n": "holding force of one cup at full vacuum",
    "cycle_period_s": "gait cycle actually run (stretched if the vacuum or swing needs it)",
    "measured_s": "length of the measurement window",
    "reachable": "every IK target of the run was reachable within the servo range",
    "finite": "the simulation stayed finite",
}


def summarize(p: Params, acc, start, end) -> dict:
    """Metrics from the rollout's accumulator; `start`, `end` bound the window (s)."""
    span = jnp.maximum(end - start, 1e-9)
    speed = (acc.y_end - acc.y_start) / span
    watts = acc.energy_j / span
    total = watts.sum()
    total_mass = mass.total_mass_kg(p)
    g = components.constant("physics", "gravity_m_s2")
    climbing = speed > 1e-6
    endurance = p.battery_energy_j / total
    finite = jnp.isfinite(speed) & jnp.isfinite(total)
    return {
        "climb_speed_m_s": speed,
        "mean_power_w": total,
        "servo_power_w": watts[0],
        "pump_power_w": watts[1],
        "valve_power_w": watts[2],
        "electronics_power_w": watts[3],
        "energy_per_m_j": jnp.where(climbing, total / jnp.where(climbing, speed, 1.0), jnp.inf),
        "cost_of_transport": jnp.where(climbing, total / (total_mass * g * jnp.where(climbing, speed, 1.0)), jnp.inf),
        "slip_m": acc.slip_m.max(),
        "fell": acc.fell | ~finite,
        "peeled": acc.peeled,
        "min_attached_cups": acc.min_attached,
        "peak_torque_ratio": acc.peak_torque_ratio,
        "min_adhesion_margin": acc.min_load_factor,
        "endurance_s": endurance,
        "climb_height_per_charge_m": endurance * jnp.maximum(speed, 0.0),
        "mass_kg": total_mass,
        "cup_force_n": adhesion.cup_force_n(p),
        "cycle_period_s": gait.timing(p).cycle,
        "measured_s": end - start,
        "reachable": acc.reachable,
        "finite": finite,
    }


def records(out: dict, inclinations_deg, design) -> list[dict]:
    """metrics.json rows: one per inclination, JSON-ready (inf -> None), with the design's fields.

    out: metric -> array (n_inclinations,), as `simulate` returns."""
    rows = []
    for i, angle in enumerate(np.asarray(inclinations_deg).reshape(-1)):
        row = {"inclination_deg": float(angle)}
        for key in METRICS:
            value = np.asarray(out[key])[i].item()
            row[key] = None if isinstance(value, float) and not math.isfinite(value) else value
        row["design"] = design.to_dict()
        rows.append(row)
    return rows
