"""A robot design: the user's `Design` (names, units, validation) and the traced `Params` pytree.

`Design` is what a designer writes (TOML, `--set key=value`, sweep rows): link lengths,
cup, materials, components by name, gait. `Params` is the same robot as numbers only
(component names resolved through the data file), a frozen dataclass pytree whose
leaves are traced, so every design of the one topology shares one compiled function.
This module imports NumPy and JAX only when the first `Params` is made: reading and checking a
design (the command line's errors) costs neither's start-up.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import tomllib

from wallbot_mjx.robot import components

if TYPE_CHECKING:
    import jax


@dataclass(frozen=True)
class Design:
    """One robot. Defaults are `Design.baseline()`, a paper-like robot (see its docstring)."""

    # Leg links (paper Fig. 7): M1->M2 (a1) and M2->M3 (a2) in the wall plane,
    # M3->M4 (a3) and M4->cup (a4) in the plane normal to the wall.
    a1_m: float = 0.07
    a2_m: float = 0.07
    a3_m: float = 0.05
    a4_m: float = 0.06
    approach_angle_deg: float = 60.0  # k of eq. (3)-(4): angle of link a4 below the wall-parallel plane
    standoff_m: float = 0.07  # Z: distance of the body plane (hip joints) from the wall
    reach_fraction: float = 0.6  # stance foothold: fraction of the way from shortest to longest reach
    # Central body: a plate of the structure material, hips at its corners.
    body_length_m: float = 0.20  # along the up-slope
    body_width_m: float = 0.14
    body_thickness_m: float = 0.004
    # Links are square tubes of the structure material.
    link_width_m: float = 0.02
    link_wall_m: float = 0.002
    # Suction cup.
    cup_diameter_m: float = 0.04
    cup_height_m: float = 0.012  # passive joint to cup face (its lever for peeling under shear)
    vacuum_kpa: float = 45.0  # the vacuum switch's set point (gauge): pumping stops there; at most the pump's maximum
    cup_area_factor: float = 0.8  # effective area / nominal area (the lip deforms inward)
    # Components, by name in data/components.toml.
    material: str = "aluminium_6061"
    servo: str = "mg996r"
    battery: str = "lipo_3s_2200"
    regulator: str = "pololu_d24v150f6"  # the servos' supply (UBEC/BEC)
    # What the robot climbs and holds with: the surface sets the friction, the suction lip's leak
    # gap and what a claw or magnet grips (effectors.py); the effector replaces the cup at each tip.
    surface: str = "painted_wall"
    effector: str = "suction_cup"
    pump: str = "diaphragm_12v_370"
    n_pumps: int = 2
    valve: str = "solenoid_12v_mini"
    payload_kg: float = 0.0
    # Gait (paper Sec. II.4): one leg at a time, three cups always attached.
    stride_m: float = 0.04  # body advance per gait cycle
    period_s: float = 4.0  # one cycle = four leg moves
    lift_height_m: float = 0.02
    # At least; the gait waits longer if the vacuum needs it. Pumping down takes 0.17 s, but the
    # cup must also seat (its servos catch up with the sag): at 0.3 s the baseline falls at 90 deg.
    attach_dwell_s: float = 0.5
    release_dwell_s: float = 0.15  # vent before lifting
    cup_press_m: float = 0.001  # cup targets this far into the wall to keep the lip pressed
    foothold_feedback: float = 0.0  # share of the measured body error the moving leg's foothold corrects (0: open loop)
    # Where the gait goes (gait.py): the direction of travel in the wall plane, 0 up-slope, 90 to
    # the right, 180 down-slope; and the body's yaw rate about the wall normal (counter-clockwise
    # seen from outside), 0 for a straight walk. stride_m = 0 with a turn rate turns in place.
    heading_deg: float = 0.0
    turn_deg_s: float = 0.0
    # The wall's obstacle across the path (terrain.py): "none", a "step" up of obstacle_height_m, a
    # "ridge" that high and obstacle_width_m wide along the heading, or a "crack" that wide; its
    # near edge obstacle_at_m along the heading from the body's start.
    obstacle: str = "none"
    obstacle_height_m: float = 0.0
    obstacle_width_m: float = 0.0
    obstacle_at_m: float = 0.25

    @classmethod
    def baseline(cls) -> "Design":
        """Returns the paper's robot as far as the paper tells.

        That is an aluminium structure, hobby servos (TowerPro MG996R, the usual Arduino-driven choice),
        two 12 V diaphragm pumps feeding four cups through solenoid valves, a 3S LiPo. Link lengths and
        body size are read off the proportions of the paper's Fig. 7-8 for a robot of ~0.4 m span; the
        cup is a 40 mm flat cup. The paper gives no dimensions, so these are ours, as is the servos'
        supply: one 6 V, 15 A step-down regulator (the paper names none; 16 servos need ~10-15 A).
        """
        return cls()

    def replace(self, **changes) -> "Design":
        """Returns a copy with `changes` (field -> value) applied, validated."""
        return validate(dataclasses.replace(self, **changes))

    def to_dict(self) -> dict:
        """Returns the design's fields as a dict, field -> value."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: dict, base: "Design | None" = None) -> "Design":
        """Builds a design from a mapping of field -> value over `base` (the baseline by default)."""
        unknown = sorted(set(values) - set(FIELD_TYPES))
        if unknown:
            raise ValueError(f"unknown design field {unknown[0]!r}; known fields: {', '.join(FIELD_TYPES)}")
        base = base or cls.baseline()
        return validate(dataclasses.replace(base, **{k: _coerce(k, v) for k, v in values.items()}))

    def to_toml(self) -> str:
        """Returns the design as a TOML `[design]` table that `from_toml` reads back."""
        lines = ["[design]"]
        for key, value in self.to_dict().items():
            lines.append(f'{key} = "{value}"' if isinstance(value, str) else f"{key} = {value!r}")
        return "\n".join(lines) + "\n"

    @classmethod
    def from_toml(cls, path) -> "Design":
        """Reads a design from a TOML file's `[design]` table (or its top level), over the baseline."""
        with open(path, "rb") as f:
            data = tomllib.load(f)
        if "design" not in data:
            return cls.from_dict(data)
        if not isinstance(data["design"], dict):
            raise ValueError(f"{path}: design must be a table ([design]), got {data['design']!r}")
        outside = sorted(set(data) - {"design"})
        if outside:
            raise ValueError(f"{path}: {', '.join(outside)} outside [design]: put every field inside the table")
        return cls.from_dict(data["design"])


FIELD_TYPES = {f.name: f.type for f in fields(Design)}
CATEGORICAL_FIELDS = tuple(components.CATEGORIES)
NUMERIC_FIELDS = tuple(n for n, t in FIELD_TYPES.items() if t in ("float", "int"))

# (lower, upper) bounds that make a design physically meaningful; open where None.
_BOUNDS = {
    "approach_angle_deg": (0.0, 90.0),
    "reach_fraction": (0.05, 0.99),
    "foothold_feedback": (0.0, 1.0),
    "heading_deg": (-360.0, 360.0),
    "turn_deg_s": (-90.0, 90.0),
    "cup_area_factor": (0.0, 1.0),
    "n_pumps": (1, 8),
}
_MAY_BE_ZERO = {
    "vacuum_kpa",
    "payload_kg",
    "cup_press_m",
    "attach_dwell_s",
    "release_dwell_s",
    "cup_area_factor",
    "approach_angle_deg",
    "stride_m",
    "obstacle_height_m",
    "obstacle_width_m",
    "obstacle_at_m",
}


def _coerce(name: str, value):
    kind = FIELD_TYPES[name]
    if kind == "str":
        if not isinstance(value, str):
            raise ValueError(f"{name}: expected a name, got {value!r}")
        return value
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {value!r}") from None
    if isinstance(value, bool):
        raise ValueError(f"{name}: expected a number, got {value!r}")
    if kind == "int":
        if number != int(number):
            raise ValueError(f"{name}: expected a whole number, got {value!r}")
        return int(number)
    return number


def validate(design: Design) -> Design:
    """Returns `design` or raises ValueError naming the first bad field."""
    for name in CATEGORICAL_FIELDS:
        components.spec(name, getattr(design, name))
    for name in NUMERIC_FIELDS:
        value = getattr(design, name)
        if not math.isfinite(value):
            raise ValueError(f"{name}: must be finite, got {value}")
        low, high = _BOUNDS.get(name, (None, None))
        if low is None:
            if value < 0 or (value == 0 and name not in _MAY_BE_ZERO):
                raise ValueError(f"{name}: must be {'>= 0' if name in _MAY_BE_ZERO else '> 0'}, got {value}")
        elif not low <= value <= high:
            raise ValueError(f"{name}: must be within [{low}, {high}], got {value}")
    pump = components.spec("pump", design.pump)
    if design.vacuum_kpa > pump["max_vacuum_kpa"]:
        raise ValueError(
            f"vacuum_kpa: {design.vacuum_kpa} exceeds the {design.pump} pump's maximum of {pump['max_vacuum_kpa']} kPa"
        )
    if design.obstacle in ("step", "ridge") and not design.obstacle_height_m > 0:
        raise ValueError(f"obstacle_height_m: a {design.obstacle} needs a height > 0")
    if design.obstacle in ("ridge", "crack") and not design.obstacle_width_m > 0:
        raise ValueError(f"obstacle_width_m: a {design.obstacle} needs a width > 0")
    if design.link_wall_m * 2 >= design.link_width_m:
        raise ValueError(f"link_wall_m: {design.link_wall_m} leaves no hollow in a {design.link_width_m} m tube")
    return design


def parse_overrides(pairs: list[str]) -> dict:
    """Parses `--set` key=value pairs into a mapping of field -> text.

    ['a1_m=0.08', 'material=carbon_fibre'] -> {'a1_m': '0.08', 'material': 'carbon_fibre'}; ValueError for
    a pair without '=' or a key given twice.
    """
    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        key = key.strip()
        if not sep:
            raise ValueError(f"--set {pair!r}: expected key=value")
        if key in out:
            raise ValueError(f"--set {key}: given twice ({key}={out[key]} and {pair}); give each field once")
        out[key] = value.strip()
    return out


@dataclass(frozen=True)
class Params:
    """One robot (or a batch, with a leading axis on every leaf) as traced numbers.

    The design's numeric fields keep their names; component choices are resolved into
    the data-file numbers they stand for. Angles are in radians here.
    """

    a1_m: jax.Array
    a2_m: jax.Array
    a3_m: jax.Array
    a4_m: jax.Array
    approach_angle_rad: jax.Array
    standoff_m: jax.Array
    reach_fraction: jax.Array
    body_length_m: jax.Array
    body_width_m: jax.Array
    body_thickness_m: jax.Array
    link_width_m: jax.Array
    link_wall_m: jax.Array
    cup_diameter_m: jax.Array
    cup_height_m: jax.Array
    vacuum_kpa: jax.Array
    cup_area_factor: jax.Array
    payload_kg: jax.Array
    stride_m: jax.Array
    period_s: jax.Array
    lift_height_m: jax.Array
    attach_dwell_s: jax.Array
    release_dwell_s: jax.Array
    cup_press_m: jax.Array
    foothold_feedback: jax.Array
    heading_deg: jax.Array
    turn_deg_s: jax.Array
    obstacle_height_m: jax.Array
    obstacle_width_m: jax.Array
    obstacle_at_m: jax.Array
    obstacle_kind: jax.Array  # the index of the design's obstacle in geometry.OBSTACLE_KINDS
    n_pumps: jax.Array
    density_kg_m3: jax.Array
    servo_stall_torque_nm: jax.Array
    servo_no_load_speed_rad_s: jax.Array
    servo_stall_current_a: jax.Array
    servo_idle_current_a: jax.Array
    servo_voltage_v: jax.Array
    servo_mass_kg: jax.Array
    servo_range_rad: jax.Array
    servo_kp_nm_rad: jax.Array
    servo_armature_kg_m2: jax.Array
    servo_continuous_torque_nm: jax.Array  # what it holds indefinitely without overheating
    battery_energy_j: jax.Array  # usable energy
    battery_mass_kg: jax.Array
    battery_voltage_v: jax.Array
    battery_max_current_a: jax.Array  # max continuous discharge
    regulator_continuous_current_a: jax.Array
    regulator_peak_current_a: jax.Array
    regulator_mass_kg: jax.Array
    pump_power_w: jax.Array
    pump_flow_m3_s: jax.Array  # free flow, at no vacuum
    pump_max_vacuum_kpa: jax.Array  # where the flow falls to zero
    pump_free_power_fraction: jax.Array  # power at free flow / power at maximum vacuum
    pump_mass_kg: jax.Array
    valve_power_w: jax.Array
    valve_mass_kg: jax.Array
    release_tau_s: jax.Array  # the hold's decay once released: the valve's venting, or the effector's
    # The effector on the surface (effectors.py):
    suction: jax.Array  # 1 for the suction cup (pump-down, pumps and valves on board), 0 otherwise
    friction: jax.Array  # the effector's sliding friction on the surface
    lip_gap_um: jax.Array  # the gap the surface's roughness leaves under a cup's lip
    effector_hold_n: jax.Array  # a claw's or magnet's normal holding force (a cup's is its vacuum's)
    effector_mass_kg: jax.Array  # a claw's or magnet's mass (a cup's follows its size)
    engage_time_s: jax.Array  # a claw's or magnet's time from touching to full hold

    @staticmethod
    def from_designs(designs: "Design | list[Design]") -> "Params":
        """Builds the Params of one design (scalar leaves) or of a list (leaves of shape (n,))."""
        import jax.numpy as jnp
        import numpy as np

        _register_pytree()
        single = isinstance(designs, Design)
        rows = [_numbers(d) for d in ([designs] if single else designs)]
        columns = {k: np.array([r[k] for r in rows], np.float32) for k in rows[0]}
        return Params(**{k: jnp.asarray(v[0] if single else v) for k, v in columns.items()})


@functools.cache
def _register_pytree() -> None:
    """Params as a JAX pytree (every field a leaf), done once, before the first Params exists."""
    import jax

    jax.tree_util.register_dataclass(Params, data_fields=[f.name for f in fields(Params)], meta_fields=[])


def _numbers(d: Design) -> dict:
    from wallbot_mjx.robot import effectors, geometry  # numpy, and JAX for geometry's traced functions

    servo = components.spec("servo", d.servo)
    battery = components.spec("battery", d.battery)
    regulator = components.spec("regulator", d.regulator)
    pump = components.spec("pump", d.pump)
    valve = components.spec("valve", d.valve)
    out = {f: float(getattr(d, f)) for f in NUMERIC_FIELDS if f != "approach_angle_deg"}
    out["approach_angle_rad"] = math.radians(d.approach_angle_deg)
    out["obstacle_kind"] = geometry.OBSTACLE_KINDS.index(d.obstacle)
    out.update(
        density_kg_m3=components.spec("material", d.material)["density_kg_m3"],
        servo_stall_torque_nm=servo["stall_torque_nm"],
        servo_no_load_speed_rad_s=servo["no_load_speed_rad_s"],
        servo_stall_current_a=servo["stall_current_a"],
        servo_idle_current_a=servo["idle_current_a"],
        servo_voltage_v=servo["voltage_v"],
        servo_mass_kg=servo["mass_kg"],
        servo_range_rad=math.radians(servo["range_deg"]),
        servo_kp_nm_rad=servo["stall_torque_nm"] / math.radians(servo["full_torque_error_deg"]),
        servo_armature_kg_m2=servo["armature_kg_m2"],
        servo_continuous_torque_nm=servo["stall_torque_nm"] * servo["continuous_torque_fraction"],
        battery_energy_j=battery["energy_wh"] * 3600.0 * battery["usable_fraction"],
        battery_mass_kg=battery["mass_kg"],
        battery_voltage_v=battery["voltage_v"],
        battery_max_current_a=battery["max_continuous_discharge_a"],
        regulator_continuous_current_a=regulator["continuous_current_a"],
        regulator_peak_current_a=regulator["peak_current_a"],
        regulator_mass_kg=regulator["mass_kg"],
        pump_power_w=pump["power_w"],
        pump_flow_m3_s=pump["free_flow_l_min"] * 1e-3 / 60.0,
        pump_max_vacuum_kpa=pump["max_vacuum_kpa"],
        pump_free_power_fraction=pump["free_flow_power_fraction"],
        pump_mass_kg=pump["mass_kg"],
        valve_power_w=valve["power_w"],
        valve_mass_kg=valve["mass_kg"],
        release_tau_s=valve["release_time_constant_s"],
    )
    out.update(
        effectors.numbers(
            components.spec("effector", d.effector),
            components.spec("surface", d.surface),
            components.constant("cups", "lip_gap_over_ra"),
        )
    )
    return out
