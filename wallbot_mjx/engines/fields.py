"""Design -> model fields: the numbers `spec.build_spec` writes and the compiler derives, for either engine.

Every design of one topology (spec.topology) shares one compiled model (the template): ids,
types, addresses, every number that is not the design's. `assignments` lists the fields
that depend on the design, as the compiler stores them (positions, sizes, masses, gains,
limits), from the same per-part functions build_spec reads (spec.torso, spec.legs, ...): one
source of each number. The MJX engine writes them into its mjx.Model on device
(mjx_model.py, which adds what MuJoCo's compiler derives from them); the MuJoCo C engine gets
the same values for a batch of designs (`BatchAssignments`) and expands them into its
mujoco.batch.Batch, whose set_const derives the rest. This module does not import MJX, so the
MuJoCo C engine starts without it.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from wallbot_mjx import HOST_COMPILE
from wallbot_mjx.robot import ik, spec
from wallbot_mjx.robot.design import Params
from wallbot_mjx.robot.spec import Index


class Assignment(NamedTuple):
    """One design-dependent part of a model field: model.<field>[rows] = values."""

    field: str  # an MjModel / mjx.Model array field
    rows: tuple  # a static index into it
    values: jnp.ndarray  # shaped as field[rows]


class BatchAssignments:
    """`assignments` of batches of designs on one MuJoCo C template m, in one jitted call a batch,
    with `extra(p)` of each design (any pytree of its numbers) computed alongside: called with
    params (leaves (n,)), (the assignments with float64 values (n, *field[rows].shape), extra with
    numpy leaves (n, ...))."""

    def __init__(self, m: mujoco.MjModel, idx: Index, extra: Callable[[Params], Any] = lambda p: ()):
        self._layout: list[tuple[str, tuple]] = []

        def values(p: Params):
            found = assignments(m, idx, p)
            self._layout = [(a.field, a.rows) for a in found]  # static: recorded while tracing
            return [a.values for a in found], extra(p)

        # Milliseconds of work a batch, so the quick compile: measured on the 2-core CPU with a fresh
        # compile cache, 8 designs: 0.9 s against 3.6-4.8 s with XLA's full optimisation.
        self._values = jax.jit(jax.vmap(values), compiler_options=HOST_COMPILE)

    def __call__(self, params: Params) -> tuple[list[Assignment], Any]:
        values, extra = self._values(params)
        found = [Assignment(field, rows, np.asarray(v, np.float64)) for (field, rows), v in zip(self._layout, values)]
        return found, jax.tree.map(np.asarray, extra)


def _vec(*xs) -> jnp.ndarray:
    """(k,) from scalars, some of them Python zeros."""
    return jnp.stack(jnp.broadcast_arrays(*xs))


def assignments(m, idx: Index, p: Params) -> list[Assignment]:
    """Returns the fields `spec.build_spec` sets, as the compiler stores them, in a model `m`.

    `m` is an mjx.Model or MjModel of the design's topology; later assignments of a field win over
    earlier ones."""
    out = []

    def put(field: str, rows, values) -> None:
        rows = rows if isinstance(rows, tuple) else (rows,)
        shape = np.zeros(np.shape(getattr(m, field)), bool)[rows].shape
        out.append(Assignment(field, rows, jnp.broadcast_to(jnp.asarray(values), shape)))

    torso, legs, cup, servos = spec.torso(p), spec.legs(p), spec.cup(p), spec.servos(p)
    leg_bodies = np.append(idx.link_bodies, idx.cup_bodies[:, None], axis=1)  # (4, 5): link1..link4, cup

    put("body_pos", idx.torso_body, _vec(*torso.pos))
    put("body_pos", idx.link_bodies[:, 0], jnp.stack(legs.hips))
    for j, length in enumerate(legs.lengths):  # each link's child (the next link, or the cup) sits at its tip
        put("body_pos", leg_bodies[:, j + 1], _vec(length, 0, 0))
    put("body_pos", idx.seal_bodies, _vec(*cup.seal))
    put("body_quat", idx.cup_bodies, legs.cup_quat)
    # Inertias are diagonal in the body frame (mass.py), so body_iquat stays the identity; the
    # seal body is massless (the cup carries the assembly).
    for bodies, inertial in [(idx.torso_body, torso.inertial), *zip(leg_bodies.T, legs.inertials)]:
        put("body_mass", bodies, inertial.mass)
        put("body_ipos", bodies, inertial.com)
        put("body_inertia", bodies, inertial.inertia)

    # Capsules from (0,0,0) to (L,0,0): half-length L/2 at the midpoint.
    put("geom_size", idx.torso_geom, _vec(*torso.half_size))
    for j, length in enumerate(legs.lengths):
        put("geom_size", idx.link_geoms[:, j], _vec(legs.link_radius, length / 2, 0))
        put("geom_pos", idx.link_geoms[:, j], _vec(length / 2, 0, 0))
    put("geom_size", idx.cup_geoms, _vec(cup.radius, cup.half_height, 0))
    put("geom_pos", idx.cup_geoms, _vec(*cup.centre))
    put("site_pos", idx.cup_sites, _vec(*cup.face))
    if idx.obstacle_geom >= 0:
        box = spec.obstacle_box(p)
        put("geom_size", idx.obstacle_geom, _vec(*box.size))
        put("geom_pos", idx.obstacle_geom, _vec(*box.pos))
        put("geom_quat", idx.obstacle_geom, box.quat)

    # The wall, what stands on it, and every geom paired with them carry the design's sliding friction.
    obstacle = np.array([idx.obstacle_geom] if idx.obstacle_geom >= 0 else [], int)
    touching = np.unique(np.concatenate([m.pair_geom1, m.pair_geom2, obstacle]))
    put("geom_friction", (touching, 0), p.friction)
    put("pair_friction", (slice(None), slice(0, 2)), p.friction)

    servo_rows = idx.servo_actuators.reshape(ik.N_LEGS, -1)
    put("jnt_range", idx.servo_joints, servos.limits)
    put("dof_damping", idx.leg_dof, servos.damping)
    put("dof_armature", idx.leg_dof, servos.armature)
    put("actuator_ctrlrange", servo_rows, servos.limits)
    put("actuator_forcerange", servo_rows, jnp.stack([-servos.stall, servos.stall]))
    put("actuator_gainprm", (servo_rows, 0), servos.kp)
    put("actuator_biasprm", (servo_rows, 1), -servos.kp)
    if (idx.suction_actuators >= 0).all():
        put("actuator_gainprm", (idx.suction_actuators, 0), spec.suction_gain(p))

    # MuJoCo puts a free joint's qpos0 and spring reference at its body's pose (the body's own
    # orientation is the identity for every design).
    adr = int(m.jnt_qposadr[m.body_jntadr[idx.torso_body]])
    put("qpos0", slice(adr, adr + 3), _vec(*torso.pos))
    put("qpos_spring", slice(adr, adr + 3), _vec(*torso.pos))
    return out
