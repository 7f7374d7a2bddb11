"""The wall's obstacle across the path: a step, a ridge or a crack, as pure functions of the design.

The obstacle is a band across the heading, a distance `s` along the heading from the body's
start (the origin of the wall plane): its near edge at s = obstacle_at_m, its far edge
obstacle_width_m further (a step has no far edge: its top goes on). A step or a ridge raises
the wall there by obstacle_height_m; a crack is a band where no cup seals (its floor is left
at the wall plane: a cup that lands there holds nothing, it does not fall in). A cup seals only
on a flat patch: its face centre at least a cup radius from every edge (`flat`; fold.sealed_on_wall); the gait
(gait.py) moves its footholds a further FOOTHOLD_CLEARANCE_M clear (`on_flat`), puts each at the
wall's height there (`height`), lifts a swing over the highest wall between its footholds
(`top_between`) and keeps the body its stand-off above the mean height of its footholds; what it
does differently from a flat wall it does only near the band (`near`) or with the feet on two levels.

One robot, traced numbers: `p.obstacle_kind` is the index of the design's kind in KINDS
(geometry.OBSTACLE_KINDS), so
every kind shares the gait's compiled function; with no obstacle every height is 0 and every
patch flat.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import jax.numpy as jnp

from wallbot_mjx.robot import components, geometry

if TYPE_CHECKING:  # for annotations: Params is read by field (duck-typed pytree), never built here
    from wallbot_mjx.robot.design import Params

KINDS = geometry.OBSTACLE_KINDS
STEP, RIDGE, CRACK = (KINDS.index(k) for k in ("step", "ridge", "crack"))
STEP_LENGTH_M = 3.0  # a step's top runs on this far, past the wall plane's 1.5 m half-size
FOOTHOLD_CLEARANCE_M = components.constant("terrain", "foothold_clearance_m")
LANDING_PRESS_M = components.constant("terrain", "landing_press_m")


def heading_direction(p: Params) -> jnp.ndarray:
    """Returns (2,) the unit vector of the heading in the wall plane.

    0 deg up-slope (+y), 90 deg to the right (+x)."""
    heading = jnp.radians(p.heading_deg)
    return jnp.stack([jnp.sin(heading), jnp.cos(heading)])


def along(p: Params, xy) -> jnp.ndarray:
    """Returns the distance along the heading (m) of wall-plane points xy (..., 2)."""
    direction = heading_direction(p)
    return _project(direction[0], direction[1], xy)


def _project(x, y, xy):
    return xy[..., 0] * x + xy[..., 1] * y


def edges(p: Params) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Returns the (near, far) edges of the band, s in m: a step's far edge is STEP_LENGTH_M on, past the wall."""
    far = jnp.where(p.obstacle_kind == STEP, STEP_LENGTH_M, p.obstacle_width_m)
    return p.obstacle_at_m, p.obstacle_at_m + far


def rise_m(p: Params) -> jnp.ndarray:
    """Returns how far the band stands above the wall plane: a step's or ridge's height, 0 otherwise."""
    raised = (p.obstacle_kind == STEP) | (p.obstacle_kind == RIDGE)
    return jnp.where(raised, p.obstacle_height_m, 0.0)


def height(p: Params, s) -> jnp.ndarray:
    """Returns the wall's height above its plane at s (...)."""
    return band(p).height(s)


def top_between(p: Params, s0, s1) -> jnp.ndarray:
    """Returns the highest wall a cup's rim passes over from s0 to s1 (...)."""
    near, far = edges(p)
    radius = p.cup_diameter_m / 2
    crosses = (jnp.maximum(s0, s1) + radius > near) & (jnp.minimum(s0, s1) - radius < far)
    return jnp.where(crosses, rise_m(p), 0.0)


def _keep_out(p: Params, margin) -> tuple[tuple, tuple]:
    """Two open intervals of s, ((lo, hi), (lo, hi)), where a cup centre comes within `margin` of an
    edge or lies over the crack; one interval twice where they overlap (a narrow ridge, a crack)."""
    near, far = edges(p)
    merged = (p.obstacle_kind == CRACK) | (far - near < 2 * margin)
    return (
        (near - margin, jnp.where(merged, far + margin, near + margin)),
        (jnp.where(merged, near - margin, far - margin), far + margin),
    )


def flat(p: Params, s) -> jnp.ndarray:
    """Tells whether a cup centred at s (...) sits on one flat patch of wall (its lip can seal)."""
    return band(p).flat(s)


class Band(NamedTuple):
    """The numbers of one design's wall that along, height and flat read: scalars, or (R, 1) arrays
    of R runs. Its methods use operators only, so numpy leaves give numpy (the MuJoCo C engine's
    closed loop judges every run's seals so: fold.seals) and traced ones jax."""

    direction_x: jnp.ndarray  # heading_direction
    direction_y: jnp.ndarray
    near: jnp.ndarray  # edges
    far: jnp.ndarray
    rise: jnp.ndarray  # rise_m
    keep_out: tuple  # _keep_out at a cup radius: ((lo, hi), (lo, hi))
    plain: jnp.ndarray  # no obstacle: every patch flat

    def along(self, xy):
        """Returns the distance along the heading (m) of wall-plane points xy (..., 2)."""
        return _project(self.direction_x, self.direction_y, xy)

    def height(self, s):
        """Returns the wall's height above its plane at s."""
        return self.rise * ((s >= self.near) & (s < self.far))

    def flat(self, s):
        """Tells whether a cup centred at s sits on one flat patch of wall."""
        inside = [(s > lo) & (s < hi) for lo, hi in self.keep_out]
        return self.plain | ~(inside[0] | inside[1])


def band(p: Params) -> Band:
    """Collects the numbers of p's wall that Band's methods read."""
    direction = heading_direction(p)
    near, far = edges(p)
    return Band(
        direction[0], direction[1], near, far, rise_m(p), _keep_out(p, p.cup_diameter_m / 2), p.obstacle_kind == 0
    )


def on_flat(p: Params, xy) -> jnp.ndarray:
    """Footholds xy (..., 2) moved along the heading to the nearer end of any keep-out interval they
    lie in (a cup radius and FOOTHOLD_CLEARANCE_M from an edge), so each cup lands on a flat patch;
    unmoved without an obstacle. The nearer end keeps the move within a cup radius and the clearance:
    pushed past the interval, a leg's foothold can lie beyond its reach with the cup lifted."""
    s = along(p, xy)
    moved = s
    for lo, hi in _keep_out(p, p.cup_diameter_m / 2 + FOOTHOLD_CLEARANCE_M):
        moved = jnp.where((moved > lo) & (moved < hi), jnp.where(moved - lo < hi - moved, lo, hi), moved)
    shift = jnp.where(p.obstacle_kind == 0, 0.0, moved - s)
    return xy + shift[..., None] * heading_direction(p)


def near(p: Params, s0, s1) -> jnp.ndarray:
    """Tells whether a cup going from s0 to s1 (...) comes near the obstacle's band.

    Near: within a cup radius and FOOTHOLD_CLEARANCE_M, the swings and landings the obstacle shapes.
    Everywhere else the wall is flat and the gait is the flat wall's, to the last bit."""
    near_edge, far_edge = edges(p)
    margin = p.cup_diameter_m / 2 + FOOTHOLD_CLEARANCE_M
    return (
        (p.obstacle_kind > 0) & (jnp.maximum(s0, s1) + margin >= near_edge) & (jnp.minimum(s0, s1) - margin <= far_edge)
    )


def crossing_places(p: Params, stance_xy) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Returns (reach, clear): the body's s when its front cups reach the obstacle and when its rear cups
    have cleared it; stance_xy (4, 2): its stance footholds relative to it (ik.stance_feet)."""
    feet = along(p, stance_xy)
    near, far = edges(p)
    radius = p.cup_diameter_m / 2
    beyond = jnp.where(p.obstacle_kind == STEP, near, far)
    return near - feet.max() - radius, beyond - feet.min() + radius
