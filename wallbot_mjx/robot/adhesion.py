"""Suction for MJX, with the semantics of MuJoCo's adhesion actuator.

MuJoCo's `<adhesion body=cup gain=F>` pushes `ctrl * F` along the normals of the body's
active contacts, shared equally among them, pulling the cup onto the wall; without
contact it does nothing. MJX's JAX backend has no BODY transmission, so `wrench` applies
that force itself, as `xfrc_applied` on the cup body, from the contacts of the step before.
`ctrl` here is the cup's vacuum fraction, which builds through the pump and decays
through the valve or a broken seal (`update_vacuum`); `gait.csv` of an export carries the
same number to a native adhesion actuator in MuJoCo C.

A claw or a magnet (effectors.py) holds the same way, with its own force and friction: its
"vacuum" is its engagement, which ramps up over its engage time once it touches (held at 0 on
a surface it cannot grip) and decays through its release time constant.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import jax.numpy as jnp
import numpy as np

from wallbot_mjx.robot import components
from wallbot_mjx.robot.geometry import cup_area_m2

if TYPE_CHECKING:  # for annotations: Params is read by field (duck-typed pytree), never built here
    from wallbot_mjx.robot.design import Params

ATTACHED_VACUUM = 0.5  # a cup counts as attached above half of its full vacuum
LOAD_VACUUM = 0.9  # the gait loads a cup only once its vacuum is this far up
LEAK_TAU_S = 0.01  # a lifted lip lets the atmosphere in almost at once
LOAD_FACTOR_CAP = 100.0  # unloaded cups have an unbounded margin; report this instead


def cup_force_n(p: Params) -> jnp.ndarray:
    """Returns the holding force of one effector at full vacuum (engagement): a cup's vacuum x effective area,
    a claw's or magnet's from the data file (effectors.py)."""
    return jnp.where(p.suction > 0, p.vacuum_kpa * 1e3 * cup_area_m2(p) * p.cup_area_factor, p.effector_hold_n)


def cup_volume_m3(p: Params) -> jnp.ndarray:
    """Returns the air a cup's pump-down removes: the cup's inside and its tube."""
    return cup_area_m2(p) * components.constant("cups", "depth_fraction") * p.cup_diameter_m + components.constant(
        "cups", "tube_volume_m3"
    )


def leak_m3_s_pa(p: Params) -> jnp.ndarray:
    """Returns the lip's leak conductance, atmospheric m^3/s per Pa of vacuum.

    Poiseuille flow through the gap h under the lip: perimeter h^3 / (12 mu lip_width)."""
    gap = p.lip_gap_um * 1e-6
    return (
        jnp.pi
        * p.cup_diameter_m
        * gap**3
        / (12 * components.constant("cups", "air_viscosity_pa_s") * components.constant("cups", "lip_width_m"))
    )


def _pump_down(p: Params) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray]:
    """The pump-down of one sealed cup as V dv/dt = a (v - r1)(v - r2), v the vacuum in Pa:
    isothermal, the pumps' flow S = n Q_free (1 - v / v_max) drawing air at P_atm - v, the lip
    letting in G v at the atmosphere (V dv/dt = (P_atm - v) S - P_atm G v). Returns (a, r1, r2),
    r1 < r2 the roots: r1 is the vacuum the pumps hold against the leak.

    The pumps share one manifold: a cup being attached gets all of their flow, the others,
    already sealed, draw only their leak."""
    atm = components.constant("physics", "atmosphere_kpa") * 1e3
    v_max = p.pump_max_vacuum_kpa * 1e3
    speed = p.n_pumps * p.pump_flow_m3_s
    a = speed / v_max
    b = atm + v_max + atm * leak_m3_s_pa(p) * v_max / speed
    far = (b + jnp.sqrt(b**2 - 4 * atm * v_max)) / 2
    return a, atm * v_max / far, far  # the near root from the product of the roots: no cancellation


def held_vacuum_fraction(p: Params) -> jnp.ndarray:
    """Returns the vacuum a sealed cup reaches, as a fraction of the set point.

    1 unless the leak wins first. A claw or magnet engages fully where it can hold at all, not at all elsewhere."""
    _, held, _ = _pump_down(p)
    cup = jnp.minimum(held / jnp.maximum(p.vacuum_kpa * 1e3, 1.0), 1.0)
    return jnp.where(p.suction > 0, cup, jnp.where(p.effector_hold_n > 0, 1.0, 0.0))


def load_wait_s(p: Params) -> jnp.ndarray:
    """Returns the time from sealing until the vacuum reaches LOAD_VACUUM of the set point (the integral of
    _pump_down's ODE from no vacuum, in closed form); inf if the pumps cannot hold that much.
    A claw or magnet: LOAD_VACUUM of its engage time (the gait cannot tell a surface it will not grip)."""
    a, r1, r2 = _pump_down(p)
    target = LOAD_VACUUM * p.vacuum_kpa * 1e3
    reachable = target < r1
    safe = jnp.where(reachable, target, 0.5 * r1)
    wait = cup_volume_m3(p) / (a * (r2 - r1)) * jnp.log(r1 * (r2 - safe) / ((r1 - safe) * r2))
    return jnp.where(p.suction > 0, jnp.where(reachable, wait, jnp.inf), LOAD_VACUUM * p.engage_time_s)


def release_wait_s(p: Params) -> jnp.ndarray:
    """Returns the time from release until the hold has fallen to 1 - LOAD_VACUUM of full (first-order decay)."""
    return -p.release_tau_s * jnp.log(1.0 - LOAD_VACUUM)


def sealed(face_height, axis_normal_cos):
    """Tells whether each cup lip seals: face close to the wall and the cup axis near its normal.

    face_height: (..., 4) height of the face centre above the wall; axis_normal_cos: (..., 4).
    Comparisons only, so numpy arrays give numpy (the MuJoCo C engine's closed loop) and jax arrays jax."""
    near = face_height < components.constant("cups", "seal_distance_m")
    aligned = axis_normal_cos > math.cos(math.radians(components.constant("cups", "seal_tilt_deg")))
    return near & aligned


class VacuumRates(NamedTuple):
    """The numbers of one design that `step_vacuum` reads for steps of dt (scalars; or (R, 1) arrays,
    one row a run): _pump_down's ODE, V dv/dt = a (v - r1)(v - r2), in fractions of the set point."""

    gain: jnp.ndarray  # dt a set_point / V: one explicit Euler step's gain
    near: jnp.ndarray  # r1 / set_point
    far: jnp.ndarray  # r2 / set_point
    engage_step: jnp.ndarray  # dt / engage time: a claw's or magnet's ramp
    held: jnp.ndarray  # held_vacuum_fraction: its full engagement
    leak_keep: jnp.ndarray  # exp(-dt / LEAK_TAU_S): what a lifted lip keeps of its vacuum in a step
    release_keep: jnp.ndarray  # exp(-dt / release_tau_s): what a vented cup (or released effector) keeps
    suction: jnp.ndarray  # a cup (pump-down) rather than a claw or magnet (engagement ramp)


def vacuum_rates(p: Params, dt) -> VacuumRates:
    """Returns the VacuumRates of design p for steps of dt (s)."""
    a, r1, r2 = _pump_down(p)
    set_point = jnp.maximum(p.vacuum_kpa * 1e3, 1.0)  # Pa; a cup with no vacuum set holds none (F = 0)
    return VacuumRates(
        dt * a * set_point / cup_volume_m3(p),
        r1 / set_point,
        r2 / set_point,
        dt / p.engage_time_s,
        held_vacuum_fraction(p),
        jnp.exp(-dt / LEAK_TAU_S),
        jnp.exp(-dt / p.release_tau_s),
        p.suction > 0,
    )


def update_vacuum(p: Params, vacuum, valve_open, is_sealed, dt):
    """Advances the vacuum (4,), as a fraction of the set point, by one step.

    _pump_down's ODE (explicit Euler: its time constant, V / S ~ 0.2 s, is 100 steps) while the
    valve is open and the lip sealed, up to the set point where the vacuum switch stops pumping;
    toward 0 otherwise, first order (vent through the valve, or the leak of a lifted lip). A claw's
    or magnet's engagement ramps linearly over its engage time instead, up to held_vacuum_fraction.

    Args:
        p: the design's parameters.
        vacuum: (4,) each cup's vacuum, fraction of the set point.
        valve_open: (4,) bool, each cup's valve.
        is_sealed: (4,) bool, whether each lip seals (`sealed`).
        dt: the step, s.

    Returns:
        (4,) the vacuum after the step, fraction of the set point.
    """
    return step_vacuum(vacuum_rates(p, dt), vacuum, valve_open, is_sealed)


def step_vacuum(r: VacuumRates, vacuum, valve_open, is_sealed):
    """Computes update_vacuum from a design's VacuumRates.

    Args:
        r: the design's VacuumRates (scalars, or (R, 1) arrays, one row a run).
        vacuum: (4,) or (R, 4) each cup's vacuum, fraction of the set point.
        valve_open: (4,) or (R, 4) bool, each cup's valve.
        is_sealed: (4,) or (R, 4) bool, whether each lip seals.

    Returns:
        The vacuum after the step, shaped as `vacuum`.
    """
    return _stepped(r, vacuum, valve_open & is_sealed, jnp.where(valve_open, r.leak_keep, r.release_keep), jnp)


def vacuum_steps(r: VacuumRates, vacuum: np.ndarray, valve_open: np.ndarray, is_sealed: np.ndarray) -> np.ndarray:
    """Steps step_vacuum k times in numpy, for the MuJoCo C engine's closed loop over R runs at once.

    The valves' masks are formed once for the k steps, and the claws' and magnets' ramp only if a
    run has one: numpy's cost is per operation, ~1.2 us on (8, 4) arrays, so a block of 5 steps of
    8 runs takes ~65 us against ~90 us as 5 calls of step_vacuum. The floats are those of the 5 calls.

    Args:
        r: the runs' VacuumRates, (R, 1) arrays.
        vacuum: (R, 4) each cup's vacuum before the first step.
        valve_open: (R, k, 4) bool, each cup's valve in each step.
        is_sealed: (R, 4) bool, whether each lip seals, through the k steps.

    Returns:
        (R, k, 4) the vacuum after each step.
    """
    pumping = valve_open & is_sealed[:, None]
    kept = np.where(valve_open, r.leak_keep[:, None], r.release_keep[:, None])
    out, engaging = np.empty(valve_open.shape, vacuum.dtype), not r.suction.all()
    for j in range(valve_open.shape[1]):
        vacuum = out[:, j] = _stepped(r, vacuum, pumping[:, j], kept[:, j], np, engaging)
    return out


def _stepped(r: VacuumRates, vacuum, pumping, kept, xp, engaging: bool = True):
    """step_vacuum with its masks formed: pumping (the valve open on a sealed lip), kept (what the
    vacuum keeps if not pumped), in the array library xp (jax.numpy or numpy). Without engaging (no
    run a claw or magnet) numpy skips their ramp."""
    pumped = xp.minimum(xp.maximum(vacuum + r.gain * (vacuum - r.near) * (vacuum - r.far), 0.0), 1.0)
    if engaging:
        pumped = xp.where(r.suction, pumped, xp.minimum(vacuum + r.engage_step, r.held))
    return xp.where(pumping, pumped, vacuum * kept)


def pump_load(p: Params, vacuum, valve_open) -> jnp.ndarray:
    """Returns the vacuum the pumps pull against, as a fraction of their maximum.

    The manifold is at the highest vacuum of the cups open to it, none with every valve shut."""
    open_vacuum = jnp.where(valve_open, vacuum, 0.0).max() * p.vacuum_kpa / p.pump_max_vacuum_kpa
    return jnp.clip(open_vacuum, 0.0, 1.0)


class CupContacts(NamedTuple):
    """Each cup's share of the model's contact slots, (4, ncon) with a mask."""

    active: jnp.ndarray  # (4, ncon) the cup's contacts inside the solver (dist < includemargin)
    pos: jnp.ndarray  # (ncon, 3)
    normal: jnp.ndarray  # (4, ncon, 3) from the wall toward the cup
    force: jnp.ndarray  # (4, ncon, 3) normal, tangent1, tangent2 (elliptic cone rows)


def cup_contacts(contact, efc_force, geoms) -> CupContacts:
    """Sorts the MJX contacts by cup; geoms (4, k) are the geom ids that belong to each cup.

    The cups touch only the wall (contype/conaffinity), so any contact of a cup geom is
    a cup-wall contact."""
    is_first = (contact.geom[:, 0][None, None, :] == geoms[..., None]).any(axis=1)
    mine = is_first | (contact.geom[:, 1][None, None, :] == geoms[..., None]).any(axis=1)
    active = mine & (contact.dist < contact.includemargin)[None, :]
    normal = contact.frame[:, 0, :][None] * jnp.where(is_first, -1.0, 1.0)[..., None]
    rows = efc_force[contact.efc_address[:, None] + jnp.arange(3)]
    return CupContacts(active, contact.pos, normal, rows[None] * active[..., None])


def wrench(p: Params, vacuum, cups: CupContacts, cup_com) -> jnp.ndarray:
    """Returns xfrc_applied rows (4, 6) for the cup bodies.

    vacuum * F shared over active contacts, along -normal, at the contact points.

    Args:
        p: the design's parameters.
        vacuum: (4,) each cup's vacuum, fraction of the set point.
        cups: the MJX contacts sorted by cup (`cup_contacts`).
        cup_com: (4, 3) each cup's centre of mass.
    """
    n_active = cups.active.sum(axis=1)
    per_contact = vacuum * cup_force_n(p) / jnp.maximum(n_active, 1)
    f = -cups.normal * (per_contact[:, None, None] * cups.active[..., None])
    torque = jnp.cross(cups.pos[None] - cup_com[:, None, :], f)
    return jnp.concatenate([f.sum(axis=1), torque.sum(axis=1)], axis=-1)


def load_factor(p: Params, applied, cup_force) -> jnp.ndarray:
    """Returns by how much each cup's load could grow before it slips or peels, (4,).

    applied: (4,) suction force; cup_force: (4, 3) the wall's contact force on each cup
    (normal, tangent1, tangent2). The leg pulls the cup off the wall with P = suction - N
    and along it with T; it holds while T <= mu (suction - P), so lambda = mu F / (T + mu P)."""
    normal = cup_force[..., 0]
    tangential = jnp.linalg.norm(cup_force[..., 1:], axis=-1)
    pull = applied - normal
    denominator = tangential + p.friction * pull
    margin = p.friction * applied / jnp.maximum(denominator, 1e-9)
    return jnp.where(denominator > 1e-9, jnp.minimum(margin, LOAD_FACTOR_CAP), LOAD_FACTOR_CAP)
