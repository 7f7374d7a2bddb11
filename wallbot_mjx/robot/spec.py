"""The robot as a `mujoco.MjSpec`: a wall plane, a free body, four legs of M1-M4 and a cup.

One topology for every design on a flat wall (an obstacle adds its box: `topology`): only
numbers (lengths, masses, gains, limits) change between designs, which keeps every design on
one compiled MJX function and one MuJoCo C template. The numbers come from the per-part
functions (`torso`, `legs`, `cup`, `servos`, `suction_gain`, `obstacle_box`): `build_spec`
computes them in one compiled program (`parts`) and writes them into a spec in named steps
(options, wall, body, legs, pairs, actuators), the field builder (engines/fields.py) straight
into compiled models of either engine.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from wallbot_mjx import HOST_COMPILE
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
ROLLING_FRICTION = (0.005, 0.0001)  # MuJoCo's default torsional and rolling friction
WALL_HALF_SIZE_M = 1.5  # the wall plane's; an obstacle's box runs across all of it
CRACK_DRAWING_M = 1e-4  # a crack is drawn as a box this thin on the wall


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
    suction_actuators: np.ndarray  # (4,) the native adhesion actuators; -1 in a model without them
    obstacle_geom: int  # the obstacle's box; -1 on a flat wall


def name(leg: int, part: str) -> str:
    """Returns the MjSpec name of leg `leg`'s part `part`: leg{leg}_{part}."""
    return f"leg{leg}_{part}"


def topology(design: Design) -> str:
    """Returns what the design's scene holds beyond the robot and the wall plane.

    That is the one thing numbers cannot change: "flat" (nothing), "raised" (a step's or ridge's box,
    touched through contact pairs) or "crack" (a box drawn on the wall, touched by nothing)."""
    return {"none": "flat", "crack": "crack"}.get(design.obstacle, "raised")


# The model's numbers, part by part: pure functions of Params, read by build_spec below (host
# floats, through `parts`) and by the field builder (engines/fields.py, traced), so each number has one source.


class Torso(NamedTuple):
    """The body, level at its stand-off: its pose, mass and plate."""

    pos: tuple  # (3,)
    inertial: mass.Inertial
    half_size: tuple  # (3,) of the plate


class Legs(NamedTuple):
    """Every leg's chain of links (the same on each leg but for its hip)."""

    hips: list  # 4 x (3,) each leg's M1 axis in the body frame
    lengths: list  # a1..a4: each link's child body sits at its tip, along its x
    inertials: tuple  # mass.Inertial of link1..link4, then of the cup assembly
    link_radius: jnp.ndarray  # of the link capsules
    cup_quat: jnp.ndarray  # (4,) the cup's frame in link a4's


class Cup(NamedTuple):
    """A cup below its ball joint: a cylinder, its face, and the seal body just above the face."""

    radius: jnp.ndarray
    half_height: jnp.ndarray
    centre: tuple  # (3,) of the cylinder
    face: tuple  # (3,) the cup face centre (a site)
    seal: tuple  # (3,) the seal body, where the suction acts


class Servos(NamedTuple):
    """The 16 position servos: joint and control ranges, back-EMF damping, rotor, gain, stall torque."""

    limits: jnp.ndarray  # (4, 4, 2)
    damping: jnp.ndarray
    armature: jnp.ndarray
    kp: jnp.ndarray
    stall: jnp.ndarray


class Box(NamedTuple):
    """The obstacle's box on the wall (terrain.py): half-sizes, centre, orientation."""

    size: tuple  # (3,)
    pos: tuple  # (3,)
    quat: jnp.ndarray  # (4,)


def torso(p: Params) -> Torso:
    """Returns the body of design p, level at its stand-off: its pose, mass and plate."""
    return Torso(
        (0.0, 0.0, p.standoff_m), mass.torso(p), (p.body_width_m / 2, p.body_length_m / 2, p.body_thickness_m / 2)
    )


def legs(p: Params) -> Legs:
    """Returns every leg's chain of links of design p: hips, lengths, inertials, capsule radius, cup frame."""
    return Legs(
        [ik.hip_position(p, leg) for leg in range(ik.N_LEGS)],
        [getattr(p, n) for n in mass.LINKS],
        mass.leg_links(p),
        p.link_width_m / 2,
        cup_mount_quat(p),
    )


def cup(p: Params) -> Cup:
    """Returns the cup of design p below its ball joint: a cylinder, its face, and the seal body."""
    h = p.cup_height_m
    return Cup(p.cup_diameter_m / 2, h / 2, (0.0, 0.0, -h / 2), (0.0, 0.0, -h), (0.0, 0.0, -h + SEAL_RADIUS_M))


def servos(p: Params) -> Servos:
    """Returns the 16 position servos of design p: ranges, back-EMF damping, rotor, gain, stall torque."""
    return Servos(servo_limits(p), servo_damping(p), p.servo_armature_kg_m2, p.servo_kp_nm_rad, p.servo_stall_torque_nm)


def suction_gain(p: Params) -> jnp.ndarray:
    """Returns the native adhesion actuator's gain: the cup's holding force at full vacuum."""
    return adhesion.cup_force_n(p)


def obstacle_box(p: Params) -> Box:
    """Returns the band across the path (terrain.edges) turned to the heading.

    A crack's drawing sits just on the wall."""
    near, far = terrain.edges(p)
    direction = terrain.heading_direction(p)
    depth = jnp.where(p.obstacle_kind == terrain.CRACK, CRACK_DRAWING_M, p.obstacle_height_m)
    middle = (near + far) / 2
    half_turn = -jnp.radians(p.heading_deg) / 2  # about the wall normal, to the heading
    return Box(
        (WALL_HALF_SIZE_M, (far - near) / 2, depth / 2),
        (direction[0] * middle, direction[1] * middle, depth / 2),
        jnp.stack([jnp.cos(half_turn), 0.0 * half_turn, 0.0 * half_turn, jnp.sin(half_turn)]),
    )


class Parts(NamedTuple):
    """Every part's numbers of one design, as build_spec writes them."""

    torso: Torso
    legs: Legs
    cup: Cup
    servos: Servos
    suction_gain: jnp.ndarray
    obstacle: Box


@functools.partial(jax.jit, compiler_options=HOST_COMPILE)
def parts(p: Params) -> Parts:
    """Computes every part's numbers of design p in one program: eager, its ~70 operations would
    compile one by one (3 s of a first sweep with a fresh compile cache, on the 2-core CPU)."""
    return Parts(torso(p), legs(p), cup(p), servos(p), suction_gain(p), obstacle_box(p))


def _host(p: Params) -> Params:
    return jax.tree.map(lambda x: np.asarray(x, np.float64), p)


def _floats(values) -> np.ndarray:
    """A part's numbers (a tuple of scalars, or an array) as the float64 array a spec attribute takes."""
    if isinstance(values, tuple):
        return np.array([float(v) for v in values])
    return np.asarray(values, np.float64)


def _set_inertial(body, inertial: mass.Inertial):
    body.explicitinertial = True
    body.mass = float(inertial.mass)
    body.ipos = np.asarray(inertial.com, np.float64)
    body.inertia = np.asarray(inertial.inertia, np.float64)


def build_spec(design: Design, inclination_deg: float = 90.0, native_adhesion: bool = False) -> mujoco.MjSpec:
    """Builds the MjSpec of `design` at `inclination_deg`.

    In named steps: options, wall, body, legs, pairs, actuators.

    native_adhesion adds one MuJoCo adhesion actuator per cup (after the 16 servos), for
    MuJoCo C; the MJX rollout applies the same force itself (adhesion.py).
    """
    p = _host(Params.from_designs(design))
    numbers = parts(p)
    spec = _options(inclination_deg)
    walls = _wall(spec, design, p, numbers.obstacle)
    body = _body(spec, p, numbers.torso)
    _legs(body, p, numbers)
    _pairs(spec, walls, p)
    _actuators(spec, numbers, native_adhesion)
    return spec


def _options(inclination_deg: float) -> mujoco.MjSpec:
    """An empty spec with the compiler settings and the physics options every design shares."""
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
    return spec


def _friction(p: Params) -> list[float]:
    """A geom's (sliding, torsional, rolling) friction where the robot meets the wall."""
    return [float(p.friction), *ROLLING_FRICTION]


def _wall(spec: mujoco.MjSpec, design: Design, p: Params, box: Box) -> list[str]:
    """The wall plane and the obstacle across the path: a step or a ridge the robot's cups and body plate
    touch, or a crack drawn on the wall (no contact: fold.sealed_on_wall keeps cups from sealing over it).
    Returns the names of the geoms the robot touches, for their contact pairs."""
    spec.worldbody.add_geom(
        name="wall",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[WALL_HALF_SIZE_M, WALL_HALF_SIZE_M, 0.01],
        contype=0,
        conaffinity=0,
        friction=_friction(p),
        rgba=[0.75, 0.75, 0.72, 1],
    )
    kind = topology(design)
    if kind == "flat":
        return ["wall"]
    spec.worldbody.add_geom(
        name="obstacle",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=_floats(box.size),
        pos=_floats(box.pos),
        quat=_floats(box.quat),
        contype=0,
        conaffinity=0,
        friction=_friction(p),
        rgba=[0.62, 0.6, 0.56, 1] if kind == "raised" else [0.1, 0.1, 0.1, 1],
    )
    return ["wall", "obstacle"] if kind == "raised" else ["wall"]


def _body(spec: mujoco.MjSpec, p: Params, part: Torso) -> mujoco.MjsBody:
    """The free-floating body and its plate."""
    body = spec.worldbody.add_body(name="torso", pos=_floats(part.pos))
    body.add_freejoint(name="root")
    _set_inertial(body, part.inertial)
    body.add_geom(
        name="torso_plate",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=_floats(part.half_size),
        contype=0,
        conaffinity=0,
        friction=_friction(p),
        rgba=[0.6, 0.62, 0.66, 1],
    )
    body.add_site(name="torso_centre")
    return body


def _legs(torso_body: mujoco.MjsBody, p: Params, numbers: Parts) -> None:
    """Four chains of hinges M1..M4 and capsule links, each ending in a cup on a passive ball joint."""
    part, joints = numbers.legs, numbers.servos
    limits = np.asarray(joints.limits, np.float64)
    for leg in range(ik.N_LEGS):
        parent, pos, quat = torso_body, _floats(part.hips[leg]), _quat_z(ik.LEG_YAWS[leg])
        for j, joint in enumerate(JOINTS):
            body = parent.add_body(name=name(leg, f"link{j + 1}"), pos=pos, quat=quat)
            _set_inertial(body, part.inertials[j])
            body.add_joint(
                name=name(leg, joint),
                type=mujoco.mjtJoint.mjJNT_HINGE,
                axis=JOINT_AXES[j],
                range=limits[leg, j],
                limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                damping=float(joints.damping),
                armature=float(joints.armature),
            )
            length = float(part.lengths[j])
            body.add_geom(
                name=name(leg, f"link{j + 1}"),
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                fromto=[0, 0, 0, length, 0, 0],
                size=[float(part.link_radius), 0, 0],
                contype=0,
                conaffinity=0,
                rgba=[0.7, 0.72, 0.78, 1],
            )
            parent, pos, quat = body, [length, 0, 0], [1, 0, 0, 0]
        # The cup hangs level when link a4 is at the approach angle k.
        cup_body = parent.add_body(name=name(leg, "cup"), pos=pos, quat=_floats(part.cup_quat))
        _cup(cup_body, leg, part, p, numbers.cup)


def _cup(body: mujoco.MjsBody, leg: int, part: Legs, p: Params, shape: Cup) -> None:
    """A cup on its passive ball joint, its face site, and its seal body."""
    _set_inertial(body, part.inertials[4])
    body.add_joint(
        name=name(leg, "cup"),
        type=mujoco.mjtJoint.mjJNT_BALL,
        stiffness=components.constant("cups", "joint_stiffness_nm_rad"),
        damping=components.constant("cups", "joint_damping_nms_rad"),
        armature=CUP_ARMATURE,
    )
    body.add_geom(
        name=name(leg, "cup"),
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[float(shape.radius), float(shape.half_height), 0],
        pos=_floats(shape.centre),
        contype=0,
        conaffinity=0,
        condim=3,
        friction=_friction(p),
        margin=CUP_MARGIN_M,
        rgba=[0.15, 0.15, 0.18, 1],
    )
    body.add_site(name=name(leg, "cup_face"), pos=_floats(shape.face))
    # The vacuum's resultant acts at the face centre, not at the rim where the cylinder
    # touches: suction pulls on a body of its own whose one contact sits there.
    # Welded to the cup, massless: the cup body carries the assembly's inertia.
    seal = body.add_body(name=name(leg, "seal"), pos=_floats(shape.seal))
    _set_inertial(seal, mass.Inertial(np.zeros(()), np.zeros(3), np.zeros(3)))
    seal.add_geom(
        name=name(leg, "seal"),
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[SEAL_RADIUS_M, 0, 0],
        contype=0,
        conaffinity=0,
        condim=3,
        friction=_friction(p),
        margin=CUP_MARGIN_M,
        rgba=[0.9, 0.3, 0.2, 1],
    )


def _pairs(spec: mujoco.MjSpec, walls: list[str], p: Params) -> None:
    """The only contacts ever computed: each wall geom with the body plate, every cup and every seal."""
    mu = float(p.friction)
    for wall in walls:
        for geom in ["torso_plate"] + [name(leg, part) for leg in range(ik.N_LEGS) for part in ("cup", "seal")]:
            pair = spec.add_pair(
                geomname1=wall,
                geomname2=geom,
                condim=3,
                friction=[mu, mu, ROLLING_FRICTION[0], ROLLING_FRICTION[1], ROLLING_FRICTION[1]],
                margin=0.0 if geom == "torso_plate" else CUP_MARGIN_M,
            )
            pair.solreffriction = FRICTION_SOLREF


def _actuators(spec: mujoco.MjSpec, numbers: Parts, native_adhesion: bool) -> None:
    """A position servo on every hinge, leg-major; with native_adhesion, an adhesion actuator per seal body."""
    joints = numbers.servos
    limits, kp, stall = np.asarray(joints.limits, np.float64), float(joints.kp), float(joints.stall)
    for leg in range(ik.N_LEGS):
        for j, joint in enumerate(JOINTS):
            act = spec.add_actuator(name=name(leg, joint), target=name(leg, joint), trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_position(kp=kp)
            act.ctrlrange = limits[leg, j]
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.forcerange = [-stall, stall]
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    if native_adhesion:
        force = float(numbers.suction_gain)
        for leg in range(ik.N_LEGS):
            act = spec.add_actuator(
                name=name(leg, "suction"), target=name(leg, "seal"), trntype=mujoco.mjtTrn.mjTRN_BODY
            )
            act.set_to_adhesion(gain=force)
            act.ctrlrange = [0, 1]
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE


def mujoco_c_spec(design: Design, inclination_deg: float) -> mujoco.MjSpec:
    """Builds the robot's MjSpec for MuJoCo C: native adhesion, and MuJoCo's own solver budget.

    MuJoCo's budget rather than MJX's: at 10 line-search iterations MuJoCo C's Newton solver can
    give up with 0 iterations when a cup lands, and kick the robot off."""
    spec = build_spec(design, inclination_deg, native_adhesion=True)
    defaults = mujoco.MjSpec().option
    spec.option.iterations, spec.option.ls_iterations = defaults.iterations, defaults.ls_iterations
    return spec


def compile_model(design: Design, inclination_deg: float = 90.0, native_adhesion: bool = False) -> mujoco.MjModel:
    """Compiles build_spec's MjSpec of `design` at `inclination_deg` into an MjModel."""
    return build_spec(design, inclination_deg, native_adhesion).compile()


def index(m: mujoco.MjModel) -> Index:
    """Returns the address table of a compiled robot (any design, any engine's copy of it)."""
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
        suction_actuators=ids(obj.mjOBJ_ACTUATOR, ["suction"])[:, 0],
        obstacle_geom=mujoco.mj_name2id(m, obj.mjOBJ_GEOM, "obstacle"),
    )


def servo_limits(p: Params) -> jnp.ndarray:
    """Returns (4, 4, 2) the joint and control range of each servo: its range centred on the stance pose."""
    centre = ik.stance_angles(p)
    half = p.servo_range_rad / 2
    return jnp.stack([centre - half, centre + half], axis=-1)


def servo_damping(p: Params) -> jnp.ndarray:
    """Returns the back-EMF as joint damping (power.back_emf_nm_s_rad): with the force limit at stall torque
    the servo follows its torque-speed line."""
    return power.back_emf_nm_s_rad(p)


def cup_mount_quat(p: Params) -> jnp.ndarray:
    """Returns the cup's frame in link a4's: turned back by k about y, so it hangs level at the stance."""
    half = -p.approach_angle_rad / 2
    return jnp.stack([jnp.cos(half), 0.0 * half, jnp.sin(half), 0.0 * half])


def gravity(inclination_deg) -> jnp.ndarray:
    """Returns the gravity for a climb angle (traceable): 0 floor, 90 vertical wall, 180 ceiling; up-slope is +y."""
    a = jnp.radians(inclination_deg)
    g = components.constant("physics", "gravity_m_s2")
    return jnp.stack([0.0 * a, -g * jnp.sin(a), -g * jnp.cos(a)])


def inclination_of(m: mujoco.MjModel) -> float:
    """Returns the climb angle of a scene's gravity (inverse of `gravity`)."""
    return round(math.degrees(math.atan2(-m.opt.gravity[1], -m.opt.gravity[2])), 4)  # to_xml keeps 6 digits


def check_inclinations(angles) -> list[float]:
    """Returns the climb angles as floats, or raises ValueError naming the first outside [0, 180] degrees."""
    out = []
    for angle in angles:
        if not 0.0 <= angle <= 180.0:  # also refuses NaN
            raise ValueError(f"inclination: {angle} is outside [0, 180] degrees")
        out.append(float(angle))
    return out


def _quat_z(angle: float) -> list[float]:
    return [math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)]
