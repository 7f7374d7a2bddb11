"""Mass follows material and size: every body's mass, centre of mass and inertia from `Params`.

Pure jnp functions of one robot, so the MjSpec builder (host) and the batched model
builder (device) read the same numbers. Each body's parts lie on its local x or z axis,
so the inertia is diagonal in the body frame.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import jax.numpy as jnp

from wallbot_mjx.robot import components, geometry

if TYPE_CHECKING:  # for annotations: Params is read by field (duck-typed pytree), never built here
    from wallbot_mjx.robot.design import Params

# Servo housing treated as a 30 mm cube for its own inertia (MG996R: 40 x 20 x 38 mm).
SERVO_SIZE_M = 0.03
# Battery, pumps, valves and electronics sit in a block this thick above the plate.
PAYLOAD_BLOCK_HEIGHT_M = 0.04
LINKS = ("a1_m", "a2_m", "a3_m", "a4_m")


class Inertial(NamedTuple):
    """mass (), centre of mass in the body frame (3,), diagonal inertia about it (3,)."""

    mass: jnp.ndarray
    com: jnp.ndarray
    inertia: jnp.ndarray


def tube_section_m2(p: Params) -> jnp.ndarray:
    """Returns the cross-section of the square link tube."""
    inner = p.link_width_m - 2 * p.link_wall_m
    return p.link_width_m**2 - inner**2


def cup_mass_kg(p: Params) -> jnp.ndarray:
    """Returns the mass of one end effector: a cup's fitting and rubber, or a claw's or magnet's data-file mass."""
    rubber = components.constant("cups", "rubber_areal_density_kg_m2") * geometry.cup_area_m2(p)
    return jnp.where(p.suction > 0, components.constant("cups", "base_mass_kg") + rubber, p.effector_mass_kg)


def _combine(parts) -> Inertial:
    """Sum of (mass, position, own diagonal inertia) parts, by the parallel-axis theorem."""
    masses = jnp.stack([m for m, _, _ in parts])
    positions = jnp.stack([jnp.asarray(x) for _, x, _ in parts])
    total = masses.sum()
    com = (masses[:, None] * positions).sum(0) / total
    offset = positions - com
    shift = masses[:, None] * (jnp.sum(offset**2, axis=1, keepdims=True) - offset**2)
    inertia = jnp.stack([i for _, _, i in parts]).sum(0) + shift.sum(0)
    return Inertial(total, com, inertia)


def _box(mass, size):
    sx, sy, sz = size
    return mass / 12 * jnp.stack([sy**2 + sz**2, sx**2 + sz**2, sx**2 + sy**2])


def _tube(p: Params, length) -> tuple:
    """A link tube from the body origin along +x."""
    mass = p.density_kg_m3 * tube_section_m2(p) * length
    w = p.link_width_m
    own = jnp.stack([mass * w**2 / 6, mass * (length**2 + w**2) / 12, mass * (length**2 + w**2) / 12])
    return mass, jnp.stack([length / 2, 0.0 * length, 0.0 * length]), own


def _servo(p: Params, x) -> tuple:
    zero = 0.0 * x
    return p.servo_mass_kg, jnp.stack([x, zero, zero]), _box(p.servo_mass_kg, (SERVO_SIZE_M,) * 3)


def onboard_mass_kg(p: Params) -> jnp.ndarray:
    """Returns what rides on the body: battery, servo regulator, pumps, a valve per cup, electronics and payload."""
    return (
        p.battery_mass_kg
        + p.regulator_mass_kg
        + p.n_pumps * p.pump_mass_kg
        + geometry.N_LEGS * p.valve_mass_kg
        + components.constant("electronics", "mass_kg")
        + p.payload_kg
    )


def torso(p: Params) -> Inertial:
    """Returns the torso's inertial: plate + the four M1 servos at the hips + the on-board block at the centre."""
    plate_mass = p.density_kg_m3 * p.body_length_m * p.body_width_m * p.body_thickness_m
    zero = 0.0 * plate_mass
    parts = [
        (
            plate_mass,
            jnp.stack([zero, zero, zero]),
            _box(plate_mass, (p.body_width_m, p.body_length_m, p.body_thickness_m)),
        )
    ]
    for leg in range(geometry.N_LEGS):
        parts.append((p.servo_mass_kg, geometry.hip_position(p, leg), _box(p.servo_mass_kg, (SERVO_SIZE_M,) * 3)))
    block = onboard_mass_kg(p)
    block_size = (p.body_width_m * 0.6, p.body_length_m * 0.6, PAYLOAD_BLOCK_HEIGHT_M)
    block_z = p.body_thickness_m / 2 + PAYLOAD_BLOCK_HEIGHT_M / 2
    parts.append((block, jnp.stack([zero, zero, zero + block_z]), _box(block, block_size)))
    return _combine(parts)


def leg_links(p: Params) -> tuple[Inertial, Inertial, Inertial, Inertial, Inertial]:
    """Returns the bodies of one leg: link1..link4 (tube + the servo that drives the next joint) and the cup."""
    link1 = _combine([_tube(p, p.a1_m), _servo(p, p.a1_m)])  # carries M2
    link2 = _combine([_tube(p, p.a2_m), _servo(p, p.a2_m)])  # carries M3
    link3 = _combine([_tube(p, p.a3_m), _servo(p, p.a3_m)])  # carries M4
    link4 = _combine([_tube(p, p.a4_m)])
    m_cup = cup_mass_kg(p)
    r, h = p.cup_diameter_m / 2, p.cup_height_m
    cup_inertia = m_cup * jnp.stack([(3 * r**2 + h**2) / 12, (3 * r**2 + h**2) / 12, r**2 / 2])
    cup = Inertial(m_cup, jnp.stack([0.0 * h, 0.0 * h, -h / 2]), cup_inertia)
    return link1, link2, link3, link4, cup


def total_mass_kg(p: Params) -> jnp.ndarray:
    """Returns the robot's mass: the torso and four legs of links and cups, kg."""
    return torso(p).mass + geometry.N_LEGS * sum(b.mass for b in leg_links(p))


def structure_volume_m3(p: Params) -> jnp.ndarray:
    """Returns the volume of the structure material: plate + 16 link tubes."""
    links = sum(getattr(p, name) for name in LINKS)
    return p.body_length_m * p.body_width_m * p.body_thickness_m + geometry.N_LEGS * tube_section_m2(p) * links


def budget(p: Params) -> dict:
    """Returns the mass budget by component group, kg (for reports)."""
    return {
        "structure": p.density_kg_m3 * structure_volume_m3(p),
        "servos": 4 * geometry.N_LEGS * p.servo_mass_kg,
        "cups": geometry.N_LEGS * cup_mass_kg(p),
        "battery": p.battery_mass_kg,
        "regulator": p.regulator_mass_kg,
        "pumps": p.n_pumps * p.pump_mass_kg,
        "valves": geometry.N_LEGS * p.valve_mass_kg,
        "electronics": jnp.asarray(components.constant("electronics", "mass_kg")),
        "payload": p.payload_kg,
    }
