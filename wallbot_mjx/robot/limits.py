"""Limits from hardware practice, per physics step: a cup's safety factor in each vacuum-gripper
load case, and whether a servo runs above its continuous rating.

A cup holds with its suction F (applied, N). The leg loads it along the wall with T (the
tangential contact force) and pulls it off with P = F - N (N the wall's normal force). The
vacuum-gripper catalogues (Schmalz; data file, [safety_factors]) size a cup for one load case at
a time, each with a safety factor S: shear, a cup loaded along the wall (cases II/III), holds
while T <= mu F, so S = mu F / T; pull-off, a cup pulled straight off as on a ceiling (case I),
holds while P <= F, so S = F / P. adhesion.load_factor is both at once, mu F / (T + mu P).
Unloaded directions have no bound; they report adhesion.LOAD_FACTOR_CAP, as load_factor does.
A claw or magnet (effectors.py) is judged the same way with its own F and mu: mu F is its
capacity along the wall, F straight off it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import jax.numpy as jnp

from wallbot_mjx.robot import components, geometry, mass, power
from wallbot_mjx.robot.adhesion import LOAD_FACTOR_CAP as MARGIN_CAP  # an unloaded cup's margin

if TYPE_CHECKING:  # for annotations: Params is read by field (duck-typed pytree), never built here
    from wallbot_mjx.robot.design import Params


def _ratio(capacity, load) -> jnp.ndarray:
    return jnp.where(load > 1e-9, jnp.minimum(capacity / jnp.maximum(load, 1e-9), MARGIN_CAP), MARGIN_CAP)


def shear_margin(p: Params, applied, cup_force) -> jnp.ndarray:
    """Returns mu F / T of each cup, (4,).

    applied: (4,) suction force; cup_force: (4, 3) the wall's contact force on each cup (normal,
    tangent1, tangent2).
    """
    return _ratio(p.friction * applied, jnp.linalg.norm(cup_force[..., 1:], axis=-1))


def pull_off_margin(applied, cup_force) -> jnp.ndarray:
    """Returns F / P of each cup, (4,), with P = F - N the force pulling it off the wall.

    A cup pressed onto the wall, P <= 0, has no pull-off load.
    """
    return _ratio(applied, applied - cup_force[..., 0])


def above_continuous(p: Params, force, velocity) -> jnp.ndarray:
    """Flags the servos (shape of `force`) that carry more than their continuous rating.

    That is the winding's torque (power.winding_torque_nm, what heats them) above
    continuous_torque_fraction x stall.
    """
    return jnp.abs(power.winding_torque_nm(p, force, velocity)) > p.servo_continuous_torque_nm


def max_payload_kg(p: Params, shear, pull_off, combined) -> jnp.ndarray:
    """Returns the heaviest payload the robot carries with its margins still at the safety factors.

    Closed-form statics: the robot's smallest shear, pull-off and combined margins (a run's) stay at
    the data file's safety factors S. The effectors' loads come from the weight the legs carry (the
    gait is quasi-static): the robot's mass m less the effectors' own, which bear on the wall
    directly. A payload D more scales those loads by (m + D) / m and each margin by m / (m + D),
    which meets S at D = m (margin / S - 1). The payload rides at the body's centre, near the
    robot's centre of mass, so the lever arms stay. The effectors' weight does load them a little
    (a pull-off scales with the whole weight), so D errs on the safe side.

    Args:
        p: the robot's parameters.
        shear: the run's smallest shear margin (scalar).
        pull_off: the run's smallest pull-off margin (scalar).
        combined: the run's smallest combined margin (scalar).

    Returns:
        The present payload plus the smallest D, at least 0, kg.
    """
    factor = lambda key: components.constant("safety_factors", key)
    carried = mass.total_mass_kg(p) - geometry.N_LEGS * mass.cup_mass_kg(p)
    extra = carried * jnp.minimum(
        jnp.minimum(shear / factor("shear") - 1.0, pull_off / factor("pull_off") - 1.0),
        combined / factor("combined") - 1.0,
    )
    return jnp.maximum(p.payload_kg + extra, 0.0)
