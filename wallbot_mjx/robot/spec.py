"""The robot as a `mujoco.MjSpec`: a wall plane, a free body, four legs of M1-M4 and a cup.

One topology for every design: only numbers (lengths, masses, gains, limits) change
between designs, which keeps every design on one compiled MJX function.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from wallbot_mjx.robot import adhesion, components, ik, mass, power, terrain
from wallbot_mjx.robot.design import Design, Params

TIMESTEP_S = 0.002
JOINTS = ("m1", "m2", "m3", "m4")
# M1, M2 turn about the wall normal; M3, M4 about a wall-parallel axis (paper Sec. II.1).
JOINT_AXES = ((0, 0, 1), (0, 0, 1), (0, 1, 0), (0, 1, 0))
CUP_MARGIN_M = 0.0005  # adhesion reaches across this gap (the lip), as MuJoCo C does within a margin
SEAL_RADIUS_M = 0.002
CUP_ARMATURE = 1e-4  # the light passive cup joint: stable at TIMESTEP_S, less contact creep
# Robot-wall contacts are explicit pairs (no other contact is ever computed). Their friction
# rows use the shortest safe time constant, 2 steps: MuJoCo's soft friction lets a loaded
# cup creep at a speed proportional to that time constant; at 2 steps the baseline hanging
# on a vertical wall creeps < 0.2 mm/s (MuJoCo C, 3.17) instead of ~0.8 mm/s at the default.
FRICTION_SOLREF = (2 * TIMESTEP_S, 1.0)


class Index(NamedTuple):
    """Static addresses into the compiled model, identical for every design: leg-major, (4,)
    per leg and (4, 4) per leg and joint M1..M4. The one address table of the project."""

    torso_body: int
    torso_geom: int  # the body plate
    link_bodies: np.ndarray  # (4, 4) link1..link4
    link_geoms: np.ndarray  # (4, 4) their capsules
    cup_bodies: np.ndarray  # (4,)
    cup_geoms: np.ndarray  # (4,) cylinders
    seal_bodies: np.ndarray  # (4,) where the suction acts
    seal_geoms: np.ndarray  # (4,)
    cup_sites: np.ndarray  # (4,) cup face centres
    servo_joints: np.ndarray  # (4, 4) hinges M1..M4
    leg_qpos: np.ndarray  # (4, 4) their qpos addresses
    leg_dof: np.ndarray  # (4, 4) their dof addresses
    cup_qpos: np.ndarray  # (4,) first qpos address of each cup's ball joint
    servo_actuators: np.ndarray  # (16,) leg-major, M1..M4 per leg


def name(leg: int, part: str) -> str:
    return f"leg{leg}_{part}"


def _host(p: Params) -> Params:
    return jax.tree.map(lambda x: np.asarray(x, np.float64), p)


def _set_inertial(body, inertial: mass.Inertial):
    body.explicitinertial = True
    body.mass = float(inertial.mass)
    body.ipos = np.asarray(inertial.com, np.float64)
    body.inertia = np.asarray(inertial.inertia, np.float64)


def build_spec(design: Design, inclination_deg: float = 90.0, native_adhesion: bool = False) -> mujoco.MjSpec:
    """The MjSpec of `design` at `inclination_deg`.

    native_adhesion adds one MuJoCo adhesion actuator per cup (after the 16 servos), for
    MuJoCo C; the MJX rollout applies the same force itself (adhesion.py).
    """
    p = _host(Params.from_designs(design))
    spec = mujoco.MjSpec()
    spec.modelname = "wallbot"
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.compiler.autolimits = True
    spec.compiler.degree = False
    opt = spec.option
    opt.timestep = TIMESTEP_S
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = 10.0  # stiff friction: attached cups creep < 1 mm in 5 s
    opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    opt.iterations = 10
    opt.ls_iterations = 10
    opt.gravity = np.asarray(gravity(inclination_deg), np.float64)

    friction = [float(p.friction), 0.005, 0.0001]
    spec.worldbody.add_geom(
        name="wall", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1.5, 1.5, 0.01],
        contype=0, conaffinity=0, friction=friction, rgba=[0.75, 0.75, 0.72, 1])
    walls = ["wall"] + _add_obstacle(spec, design, p, friction)

    torso = spec.worldbody.add_body(name="torso", pos=[0, 0, float(p.standoff_m)])
    torso.add_freejoint(name="root")
    _set_inertial(torso, mass.torso(p))
    torso.add_geom(name="torso_plate", type=mujoco.mjtGeom.mjGEOM_BOX,
                   size=[p.body_width_m / 2, p.body_length_m / 2, p.body_thickness_m / 2],
                   contype=0, conaffinity=0, friction=friction, rgba=[0.6, 0.62, 0.66, 1])
    torso.add_site(name="torso_centre")

    links = mass.leg_links(p)
    stall = float(p.servo_stall_torque_nm)
    limits = np.asarray(servo_limits(p), np.float64)
    for leg in range(ik.N_LEGS):
        parent = torso
        pos = np.asarray(ik.hip_position(p, leg), np.float64)
        quat = _quat_z(ik.LEG_YAWS[leg])
        for j, joint in enumerate(JOINTS):
            body = parent.add_body(name=name(leg, f"link{j + 1}"), pos=pos, quat=quat)
            _set_inertial(body, links[j])
            body.add_joint(
                name=name(leg, joint), type=mujoco.mjtJoint.mjJNT_HINGE, axis=JOINT_AXES[j],
                range=limits[leg, j], limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                damping=float(servo_damping(p)), armature=float(p.servo_armature_kg_m2))
            length = float(getattr(p, mass.LINKS[j]))
            body.add_geom(name=name(leg, f"link{j + 1}"), type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                          fromto=[0, 0, 0, length, 0, 0], size=[float(p.link_width_m) / 2, 0, 0],
                          contype=0, conaffinity=0, rgba=[0.7, 0.72, 0.78, 1])
            parent, pos, quat = body, [length, 0, 0], [1, 0, 0, 0]
        # The cup hangs level when link a4 is at the approach angle k.
        cup = parent.add_body(name=name(leg, "cup"), pos=pos, quat=np.asarray(cup_mount_quat(p), np.float64))
        _set_inertial(cup, links[4])
        cup.add_joint(name=name(leg, "cup"), type=mujoco.mjtJoint.mjJNT_BALL,
                      stiffness=components.constant("cups", "joint_stiffness_nm_rad"),
                      damping=components.constant("cups", "joint_damping_nms_rad"), armature=CUP_ARMATURE)
        h, r = float(p.cup_height_m), float(p.cup_diameter_m) / 2
        cup.add_geom(name=name(leg, "cup"), type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[r, h / 2, 0],
                     pos=[0, 0, -h / 2], contype=0, conaffinity=0, condim=3,
                     friction=friction, margin=CUP_MARGIN_M, rgba=[0.15, 0.15, 0.18, 1])
        cup.add_site(name=name(leg, "cup_face"), pos=[0, 0, -h])
        # The vacuum's resultant acts at the face centre, not at the rim where the cylinder
        # touches: suction pulls on a body of its own whose one contact sits there.
        # Welded to the cup, massless: the cup body carries the assembly's inertia.
        seal = cup.add_body(name=name(leg, "seal"), pos=[0, 0, -h + SEAL_RADIUS_M])
        _set_inertial(seal, mass.Inertial(np.zeros(()), np.zeros(3), np.zeros(3)))
        seal.add_geom(name=name(leg, "seal"), type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[SEAL_RADIUS_M, 0, 0],
                      contype=0, conaffinity=0, condim=3, friction=friction, margin=CUP_MARGIN_M,
                      rgba=[0.9, 0.3, 0.2, 1])

    for wall in walls:
        for geom in ["torso_plate"] + [name(leg, part) for leg in range(ik.N_LEGS) for part in ("cup", "seal")]:
            pair = spec.add_pair(geomname1=wall, geomname2=geom, condim=3, friction=[friction[0], friction[0], friction[1], friction[2], friction[2]],
                                 margin=0.0 if geom == "torso_plate" else CUP_MARGIN_M)
            pair.solreffriction = FRICTION_SOLREF

    kp = float(p.servo_kp_nm_rad)
    for leg in range(ik.N_LEGS):
        for j, joint in enumerate(JOINTS):
            act = spec.add_actuator(name=name(leg, joint), target=name(leg, joint),
                                    trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_position(kp=kp)
            act.ctrlrange = limits[leg, j]
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.forcerange = [-stall, stall]
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    if native_adhesion:
        force = float(adhesion.cup_force_n(p))
        for leg in range(ik.N_LEGS):
            act = spec.add_actuator(name=name(leg, "suction"), target=name(leg, "seal"),
                                    trntype=mujoco.mjtTrn.mjTRN_BODY)
            act.set_to_adhesion(gain=force)
            act.ctrlrange = [0, 1]
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    return spec


def _add_obstacle(spec: mujoco.MjSpec, design: Design, p: Params, friction) -> list[str]:
    """The obstacle across the path (terrain.py) as a box on the wall, turned to the heading: a step or
    a ridge the robot's cups and body plate touch (the names returned, for their contact pairs), or a
    crack drawn on the wall (no geometry: fold.sealed_on_wall keeps cups from sealing over it)."""
    if design.obstacle == "none":
        return []
    near, far = (float(e) for e in terrain.edges(p))
    direction = np.asarray(terrain.heading_direction(p), np.float64)
    raised = design.obstacle != "crack"
    depth = float(p.obstacle_height_m) if raised else 1e-4  # a crack's drawing sits just on the wall
    spec.worldbody.add_geom(
        name="obstacle", type=mujoco.mjtGeom.mjGEOM_BOX, size=[1.5, (far - near) / 2, depth / 2],
        pos=[*(direction * (near + far) / 2), depth / 2], quat=_quat_z(-math.radians(design.heading_deg)),
        contype=0, conaffinity=0, friction=friction,
        rgba=[0.62, 0.6, 0.56, 1] if raised else [0.1, 0.1, 0.1, 1])
    return ["obstacle"] if raised else []


def mujoco_c_spec(design: Design, inclination_deg: float) -> mujoco.MjSpec:
    """The robot for MuJoCo C: native adhesion, and MuJoCo's own solver budget rather than
    MJX's: at 10 line-search iterations MuJoCo C's Newton solver can give up with 0
    iterations when a cup lands, and kick the robot off."""
    spec = build_spec(design, inclination_deg, native_adhesion=True)
    defaults = mujoco.MjSpec().option
    spec.option.iterations, spec.option.ls_iterations = defaults.iterations, defaults.ls_iterations
    return spec


def compile_model(design: Design, inclination_deg: float = 90.0, native_adhesion: bool = False) -> mujoco.MjModel:
    return build_spec(design, inclination_deg, native_adhesion).compile()


def index(m: mujoco.MjModel) -> Index:
    """The address table of a compiled robot (any design, any engine's copy of it)."""
    obj = mujoco.mjtObj

    def ids(kind, parts) -> np.ndarray:
        return np.array([[mujoco.mj_name2id(m, kind, name(leg, part)) for part in parts] for leg in range(ik.N_LEGS)])

    links = [f"link{j + 1}" for j in range(len(JOINTS))]
    joints = ids(obj.mjOBJ_JOINT, JOINTS)
    return Index(
        torso_body=mujoco.mj_name2id(m, obj.mjOBJ_BODY, "torso"),
        torso_geom=mujoco.mj_name2id(m, obj.mjOBJ_GEOM, "torso_plate"),
        link_bodies=ids(obj.mjOBJ_BODY, links),
        link_geoms=ids(obj.mjOBJ_GEOM, links),
        cup_bodies=ids(obj.mjOBJ_BODY, ["cup"])[:, 0],
        cup_geoms=ids(obj.mjOBJ_GEOM, ["cup"])[:, 0],
        seal_bodies=ids(obj.mjOBJ_BODY, ["seal"])[:, 0],
        seal_geoms=ids(obj.mjOBJ_GEOM, ["seal"])[:, 0],
        cup_sites=ids(obj.mjOBJ_SITE, ["cup_face"])[:, 0],
        servo_joints=joints,
        leg_qpos=m.jnt_qposadr[joints],
        leg_dof=m.jnt_dofadr[joints],
        cup_qpos=m.jnt_qposadr[ids(obj.mjOBJ_JOINT, ["cup"])[:, 0]],
        servo_actuators=ids(obj.mjOBJ_ACTUATOR, JOINTS).reshape(-1),
    )


def servo_limits(p: Params) -> jnp.ndarray:
    """(4, 4, 2) joint and control range of each servo: its range centred on the stance pose."""
    centre = ik.stance_angles(p)
    half = p.servo_range_rad / 2
    return jnp.stack([centre - half, centre + half], axis=-1)


def servo_damping(p: Params) -> jnp.ndarray:
    """Back-EMF as joint damping (power.back_emf_nm_s_rad): with the force limit at stall torque
    the servo follows its torque-speed line."""
    return power.back_emf_nm_s_rad(p)


def cup_mount_quat(p: Params) -> jnp.ndarray:
    """The cup's frame in link a4's: turned back by k about y, so it hangs level at the stance."""
    half = -p.approach_angle_rad / 2
    return jnp.stack([jnp.cos(half), 0.0 * half, jnp.sin(half), 0.0 * half])


def gravity(inclination_deg) -> jnp.ndarray:
    """Gravity for a climb angle (traceable): 0 floor, 90 vertical wall, 180 ceiling; up-slope is +y."""
    a = jnp.radians(inclination_deg)
    g = components.constant("physics", "gravity_m_s2")
    return jnp.stack([0.0 * a, -g * jnp.sin(a), -g * jnp.cos(a)])


def inclination_of(m: mujoco.MjModel) -> float:
    """The climb angle of a scene's gravity (inverse of `gravity`)."""
    return round(math.degrees(math.atan2(-m.opt.gravity[1], -m.opt.gravity[2])), 4)  # to_xml keeps 6 digits


def check_inclinations(angles) -> list[float]:
    """The climb angles as floats, or ValueError naming the first outside [0, 180] degrees."""
    out = []
    for angle in angles:
        if not 0.0 <= angle <= 180.0:  # also refuses NaN
            raise ValueError(f"inclination: {angle} is outside [0, 180] degrees")
        out.append(float(angle))
    return out


def _quat_z(angle: float) -> list[float]:
    return [math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)]
