"""The MJX engine's designs built on device: the field builder (fields.py) written into one mjx.Model.

`model_fields` sets every design-dependent field of the template (fields.assignments), then
`_derived` computes what MuJoCo's compiler derives from them at mj_setConst: subtree masses,
inverse weights and M0 at qpos0, bounding radii. `model_batch` vmaps it over designs, so ten
thousand designs cost one compile and no host work each.

Left at the template's: stat.meansize, stat.extent and stat.center (MJX reads none of them;
MuJoCo uses them for rendering scale), and geom_rbound_hfield (mjx_private), used by height
fields alone and static, so that every design keeps one compiled function.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from wallbot_mjx.engines import mjx_private
from wallbot_mjx.engines.fields import assignments
from wallbot_mjx.robot.design import Params
from wallbot_mjx.robot.spec import Index


def model_batch(template: mjx.Model, idx: Index, params: Params) -> mjx.Model:
    """Builds n designs' models: params leaves (n,) -> every traced field of `template` with a leading (n,) axis."""
    return jax.vmap(model_fields, in_axes=(None, None, 0))(template, idx, params)


def model_fields(template: mjx.Model, idx: Index, p: Params) -> mjx.Model:
    """Returns the model of one design (p with scalar leaves): `template` with every design-dependent field set."""
    fields = {}
    for a in assignments(template, idx, p):
        fields[a.field] = fields.get(a.field, getattr(template, a.field)).at[a.rows].set(a.values)
    return _derived(template.replace(**fields))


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
