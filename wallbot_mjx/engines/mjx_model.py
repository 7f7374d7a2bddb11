"""Design -> model fields: the numbers `spec.build_spec` writes and the compiler derives, for either engine.

Every design of one topology (spec.topology) shares one compiled model (the template): ids,
types, addresses, every number that is not the design's. `assignments` lists the fields
that depend on the design, as the compiler stores them (positions, sizes, masses, gains,
limits), from the same per-part functions build_spec reads (spec.torso, spec.legs, ...): one
source of each number. The MJX engine writes them into its mjx.Model on device
(`model_fields`, then `_derived`: what MuJoCo's compiler derives from them at mj_setConst:
subtree masses, inverse weights and M0 at qpos0, bounding radii), vmapped over designs by
`model_batch`, so ten thousand designs cost one compile and no host work each. The MuJoCo C
engine gets the same values for a batch of designs (`BatchAssignments`) and expands them into
its mujoco.batch.Batch, whose set_const derives the rest.

Left at the template's: stat.meansize, stat.extent and stat.center (MJX reads none of them;
MuJoCo uses them for rendering scale), and geom_rbound_hfield (mjx_private), used by height
fields alone and static, so that every design keeps one compiled function.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from wallbot_mjx.engines import mjx_private
from wallbot_mjx.robot import ik, spec
from wallbot_mjx.robot.design import Params
from wallbot_mjx.robot.spec import Index


class Assignment(NamedTuple):
    """One design-dependent part of a model field: model.<field>[rows] = values."""

    field: str  # an MjModel / mjx.Model array field
    rows: tuple  # a static index into it
    values: jnp.ndarray  # shaped as field[rows]


def model_batch(template: mjx.Model, idx: Index, params: Params) -> mjx.Model:
    """Builds n designs' models: params leaves (n,) -> every traced field of `template` with a leading (n,) axis."""
    return jax.vmap(model_fields, in_axes=(None, None, 0))(template, idx, params)


def model_fields(template: mjx.Model, idx: Index, p: Params) -> mjx.Model:
    """Returns the model of one design (p with scalar leaves): `template` with every design-dependent field set."""
    fields = {}
    for a in assignments(template, idx, p):
        fields[a.field] = fields.get(a.field, getattr(template, a.field)).at[a.rows].set(a.values)
    return _derived(template.replace(**fields))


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

        self._values = jax.jit(jax.vmap(values))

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


def _derived(m: mjx.Model) -> mjx.Model:
    """The fields MuJoCo's compiler derives (mj_setConst), computed at qpos0 like it does."""
    d = mjx.make_data(m).replace(qpos=m.qpos0)
    d = mjx.transmission(m, mjx.factor_m(m, mjx.crb(m, mjx.com_pos(m, mjx.kinematics(m, d)))))
    minv = jax.vmap(lambda e: mjx_private.solve_m(m, d, e))(jnp.eye(m.nv))  # (nv, nv), symmetric
    m_diag = jnp.diag(mjx.full_m(m, d))  # armature included, as in dof_M0

    def body_weight(body):
        # Mean diagonal of J M^-1 J' at the body's centre of mass, translation and rotation.
        jacp, jacr = mjx.jac(m, d, d.xipos[body], body)  # (nv, 3) each
        return jnp.stack([jnp.trace(jacp.T @ minv @ jacp), jnp.trace(jacr.T @ minv @ jacr)]) / 3

    rbound, aabb = _bounds(m)
    return m.replace(
        body_subtreemass=jnp.asarray(_subtree(m)) @ m.body_mass,
        body_invweight0=jax.vmap(body_weight)(jnp.arange(m.nbody)),
        dof_invweight0=jnp.asarray(_dof_groups(m)) @ jnp.diag(minv),
        dof_M0=m_diag,
        actuator_acc0=jnp.linalg.norm(mjx_private.actuator_moment(d) @ minv, axis=1),
        geom_rbound=rbound,
        geom_aabb=aabb,
        stat=m.stat.replace(meaninertia=m_diag.mean(), meanmass=m.body_mass[1:].mean()),
    )


def _subtree(m: mjx.Model) -> np.ndarray:
    """(nbody, nbody) 1 where the column body lies in the row body's subtree (itself included)."""
    out = np.eye(m.nbody, dtype=np.float32)
    for body in range(m.nbody - 1, 0, -1):  # children come after their parents
        out[m.body_parentid[body]] += out[body]
    return out


def _dof_groups(m: mjx.Model) -> np.ndarray:
    """(nv, nv) averaging over the dofs MuJoCo gives one inverse weight: a free joint's
    translations, its rotations, a ball joint's rotations; a hinge or slide alone."""
    groups = []
    for jnt, adr in enumerate(m.jnt_dofadr):
        typ = m.jnt_type[jnt]
        if typ == mujoco.mjtJoint.mjJNT_FREE:
            groups += [range(adr, adr + 3), range(adr + 3, adr + 6)]
        elif typ == mujoco.mjtJoint.mjJNT_BALL:
            groups.append(range(adr, adr + 3))
        else:
            groups.append(range(adr, adr + 1))
    out = np.zeros((m.nv, m.nv), np.float32)
    for group in groups:
        out[np.ix_(group, group)] = 1.0 / len(group)
    return out


def _bounds(m: mjx.Model) -> tuple[jnp.ndarray, jnp.ndarray]:
    """geom_rbound (ngeom,) and geom_aabb (ngeom, 6: centre, half-sizes in the geom frame)
    from geom_size, for the primitive types of the robot; others (the wall plane) keep the template's."""
    s = m.geom_size
    g = mujoco.mjtGeom
    rules = {  # type: (bounding radius, half-sizes)
        g.mjGEOM_SPHERE: (s[:, 0], jnp.stack([s[:, 0]] * 3, axis=1)),
        g.mjGEOM_CAPSULE: (s[:, 0] + s[:, 1], jnp.stack([s[:, 0], s[:, 0], s[:, 0] + s[:, 1]], axis=1)),
        g.mjGEOM_CYLINDER: (jnp.hypot(s[:, 0], s[:, 1]), jnp.stack([s[:, 0], s[:, 0], s[:, 1]], axis=1)),
        g.mjGEOM_BOX: (jnp.linalg.norm(s, axis=1), s),
    }
    rbound, aabb = m.geom_rbound, m.geom_aabb
    for typ, (radius, half) in rules.items():
        mask = m.geom_type == typ
        rbound = jnp.where(mask, radius, rbound)
        aabb = jnp.where(mask[:, None], jnp.concatenate([jnp.zeros_like(half), half], axis=1), aabb)
    return rbound, aabb
