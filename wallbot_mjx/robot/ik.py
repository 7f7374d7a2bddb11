"""The paper's inverse kinematics, eq. (1)-(4), and forward kinematics beside it.

Frames. The wall is the plane z = 0 with +z its normal; the body is parallel to it at
height Z (the stand-off). Each leg has a hip frame at its hip joint M1, rotated about z
by the leg's yaw so that +x points outward; z stays normal to the wall. M1, M2 turn about
z (links a1, a2 in the wall plane); M3, M4 turn about the hip frame's y after M1+M2, so
positive angles point links a3, a4 toward the wall. k = theta3 + theta4 is the approach
angle of link a4; the cup hangs below its tip with its face `cup_height_m` lower.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import jax.numpy as jnp

from wallbot_mjx.robot.geometry import LEG_YAWS, N_LEGS, hip_position

if TYPE_CHECKING:  # for annotations: Params is read by field (duck-typed pytree), never built here
    from wallbot_mjx.robot.design import Params

# Elbow branch (sign of theta2) per leg: front elbows point up-slope, rear ones down-slope,
# so the legs never fold across the body.
ELBOW_BRANCH = (-1.0, 1.0, -1.0, 1.0)


class LegAngles(NamedTuple):
    """Joint angles of M1..M4 (rad, shape (...,)) and whether the target was reachable."""

    theta: jnp.ndarray  # (..., 4)
    reachable: jnp.ndarray  # (...,) bool


def body_to_hip(leg: int, v: jnp.ndarray) -> jnp.ndarray:
    """Rotates a body-frame vector (3,) into the hip frame of `leg`."""
    c, s = jnp.cos(LEG_YAWS[leg]), jnp.sin(LEG_YAWS[leg])
    return jnp.stack([c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]])


def wall_chain(p: Params, drop: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray]:
    """Solves Eq. (3): theta3 for a vertical drop of `drop` from M3 to the tip of a4 at approach k.

    Returns (theta3, in-plane reach of the a3-a4 chain, whether |sin theta3| <= 1).
    """
    k = p.approach_angle_rad
    s3 = (drop - p.a4_m * jnp.sin(k)) / p.a3_m
    ok = jnp.abs(s3) <= 1.0
    theta3 = jnp.arcsin(jnp.clip(s3, -1.0, 1.0))
    reach = p.a3_m * jnp.cos(theta3) + p.a4_m * jnp.cos(k)
    return theta3, reach, ok


def stance_feet(p: Params) -> jnp.ndarray:
    """Returns the (4, 3) nominal footholds in the body frame.

    They lie out along each leg's diagonal, on the wall, at `reach_fraction` of the way from the
    shortest to the longest in-plane reach.
    """
    _, reach34, _ = wall_chain(p, p.standoff_m - p.cup_height_m)
    l2 = p.a2_m + reach34
    rho = jnp.abs(l2 - p.a1_m) + p.reach_fraction * (p.a1_m + l2 - jnp.abs(l2 - p.a1_m))
    rows = []
    for leg in range(N_LEGS):
        yaw = LEG_YAWS[leg]
        rows.append(hip_position(p, leg) + jnp.stack([rho * jnp.cos(yaw), rho * jnp.sin(yaw), -p.standoff_m]))
    return jnp.stack(rows)


def solve_legs(p: Params, feet: jnp.ndarray) -> LegAngles:
    """Solves the IK of all legs for body-frame cup targets (4, 3): angles (4, 4), reachable (4,).

    Reachable also asks every angle to stay within the servo's range, which is centred
    on the stance pose (the horns are mounted so).
    """
    rows = [solve(p, leg, body_to_hip(leg, feet[leg] - hip_position(p, leg))) for leg in range(N_LEGS)]
    theta = jnp.stack([r.theta for r in rows])
    within = jnp.all(jnp.abs(theta - stance_angles(p)) <= p.servo_range_rad / 2, axis=1)
    return LegAngles(theta, jnp.stack([r.reachable for r in rows]) & within)


def stance_angles(p: Params) -> jnp.ndarray:
    """Returns the (4, 4) joint angles with every cup on its stance foothold: the middle of each servo's range."""
    feet = stance_feet(p)
    return jnp.stack([solve(p, leg, body_to_hip(leg, feet[leg] - hip_position(p, leg))).theta for leg in range(N_LEGS)])


def solve(p: Params, leg: int, target: jnp.ndarray) -> LegAngles:
    """Returns the joint angles that put the cup face centre of `leg` on `target` (hip frame, (3,)).

    target[2] is the face height relative to the hip plane (negative: toward the wall).
    Unreachable targets give the nearest angles and reachable=False, never NaN.
    """
    x, y, z = target[0], target[1], target[2]
    theta3, reach34, ok_wall = wall_chain(p, -z - p.cup_height_m)
    theta4 = p.approach_angle_rad - theta3
    # Eq. (1)-(2) with the second link extended by the in-plane reach of M3-M4 (the chain
    # lies in the vertical plane through a2).
    l1, l2 = p.a1_m, p.a2_m + reach34
    r2 = x**2 + y**2
    cos2 = (r2 - l1**2 - l2**2) / (2 * l1 * l2)
    ok_plane = jnp.abs(cos2) <= 1.0
    cos2 = jnp.clip(cos2, -1.0, 1.0)
    sin2 = ELBOW_BRANCH[leg] * jnp.sqrt(1.0 - cos2**2)
    theta2 = jnp.arctan2(sin2, cos2)
    theta1 = jnp.arctan2(y, x) - jnp.arctan2(l2 * sin2, l1 + l2 * cos2)
    return LegAngles(jnp.stack([theta1, theta2, theta3, theta4]), ok_wall & ok_plane)


def forward(p: Params, theta: jnp.ndarray) -> jnp.ndarray:
    """Returns the cup face centre in the hip frame (3,) for joint angles `theta` (4,).

    The passive cup joint is at rest (the cup tilts with link a4 when theta3 + theta4 differs from k).
    """
    t1, t2, t3, t4 = theta[0], theta[1], theta[2], theta[3]
    tilt = t3 + t4 - p.approach_angle_rad
    reach34 = p.a3_m * jnp.cos(t3) + p.a4_m * jnp.cos(t3 + t4) - p.cup_height_m * jnp.sin(tilt)
    drop = p.a3_m * jnp.sin(t3) + p.a4_m * jnp.sin(t3 + t4) + p.cup_height_m * (jnp.cos(tilt) - 1.0)
    elbow = p.a1_m * jnp.stack([jnp.cos(t1), jnp.sin(t1)])
    tip = elbow + (p.a2_m + reach34) * jnp.stack([jnp.cos(t1 + t2), jnp.sin(t1 + t2)])
    return jnp.stack([tip[0], tip[1], -drop - p.cup_height_m])
