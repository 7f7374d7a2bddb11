"""Where the robot's parts are: the four legs' hips and directions, and the cup's face, from `Params`;
and the kinds of obstacle a wall may have across the path (terrain.py draws them).

A leaf of the robot layer: ik, mass, adhesion and the spec read the same positions here.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import jax.numpy as jnp

if TYPE_CHECKING:  # for annotations: Params is read by field (duck-typed pytree), never built here
    from wallbot_mjx.robot.design import Params


# (x, y) signs of the hips: front-right, front-left, rear-left, rear-right (+y is up-slope).
LEG_SIGNS = ((1, 1), (-1, 1), (-1, -1), (1, -1))
N_LEGS = len(LEG_SIGNS)
# Each leg points out along its body diagonal.
LEG_YAWS = tuple(math.atan2(sy, sx) for sx, sy in LEG_SIGNS)
# A design's `obstacle` is traced as its index here (Params.obstacle_kind): 0 is a flat wall.
OBSTACLE_KINDS = ("none", "step", "ridge", "crack")


def hip_position(p: Params, leg: int) -> jnp.ndarray:
    """Returns the hip (M1 axis) of `leg` in the body frame, (3,)."""
    sx, sy = LEG_SIGNS[leg]
    return jnp.stack([sx * p.body_width_m / 2, sy * p.body_length_m / 2, 0.0 * p.body_width_m])


def cup_area_m2(p: Params) -> jnp.ndarray:
    """Returns the nominal area of a cup's face."""
    return jnp.pi * (p.cup_diameter_m / 2) ** 2
