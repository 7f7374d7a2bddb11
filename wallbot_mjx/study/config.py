"""A sweep config (sweeps/*.toml): which designs, which climbs, and what makes a design good.

    name = "quick"                 # results go to results/<name>/
    seed = 0
    samples = 32                   # designs in all, the baseline (design 0) included
    sampler = "sobol"              # grid | random | sobol | lhs
    inclinations_deg = [0, 45, 90] # 0 floor, 90 vertical wall, 180 ceiling
    duration_s = 12.0              # simulated time per design and inclination
    chunk_size = 16                # designs per batch (one compiled shape for the sweep)
    aggregate = "mean"             # how objectives and metrics combine over inclinations: mean | worst

    [design]                       # any Design field; the rest keep the baseline's values
    a1_m = [0.05, 0.09]            # numeric field: a [min, max] range
    material = ["aluminium_6061", "carbon_fibre"]   # categorical field: a list of choices
    payload_kg = 0.2               # a single value: fixed for every design, the baseline too

    [objectives]                   # the pair the sweep optimises: climb speed, and power or range
    climb_speed_m_s = "max"
    mean_power_w = "min"           # or: climb_height_per_charge_m = "max" (a battery buys range)

    [constraints]                  # must hold at every inclination for a design to be feasible
    no_fall = true
    no_peel = true
    reachable = true               # every IK target within the servo range
    peak_torque_ratio_below = 1.0  # a servo that reaches its stall torque has stalled
    adhesion_margin_at_least = 1.5 # shear and pull-off at once, most loaded cup
    shear_margin_at_least = 2.0    # mu F / T, Schmalz's safety factor (data/components.toml [safety_factors])
    pull_off_margin_at_least = 2.0 # F / P, the same
    rms_torque_ratio_at_most = 1.0 # RMS servo torque within its continuous rating
    time_above_continuous_at_most_s = 45.0  # and never above it longer than this ([servo_thermal])
    regulator_peak_ratio_at_most = 1.0        # the servos' summed current within the regulator's
    regulator_continuous_ratio_at_most = 1.0  # peak and continuous ratings
    battery_current_ratio_at_most = 1.0       # and the battery's max continuous discharge
    climb_height_per_charge_at_least_m = 0.0  # a mission requirement; 0 = none

    [[mission]]                    # instead of inclinations_deg: the job, leg by leg (study/mission.py)
    inclination_deg = 90           # each leg: its wall, where it goes, any design field it sets;
    distance_m = 2.0               # the objectives are then mission_time_s and mission_energy_j,
    surface = "painted_steel"      # both "min", and the constraints hold on every leg

The defaults of the constraints are these values, each from the data file's source where one
applies (README, "Limits from practice").

Everything is checked before anything runs: an unknown key, a value of the wrong type,
a range with min >= max or an unknown choice is a ValueError whose one line names the key (`parse`),
and so is a duration too short to measure one gait cycle after the warm-up (`check_duration`,
which the sweep and the search run first).
"""

from __future__ import annotations

import dataclasses
import json
import math
import operator
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import NamedTuple

from wallbot_mjx import LONGEST_RUN_S
from wallbot_mjx.robot import components
from wallbot_mjx.robot.design import CATEGORICAL_FIELDS, FIELD_TYPES, Design
from wallbot_mjx.study import mission as missions

SAMPLERS = ("grid", "random", "sobol", "lhs")
# Sizes this tool can hold. Every design's fields and rows stay in memory (~10 kB a design
# with three inclinations), so a million designs is ~10 GB; a batch of 65 536 designs is
# what one GPU holds at 70 kB each in MJX.
MAX_SAMPLES = 1_000_000
MAX_CHUNK = 65_536
AGGREGATES = ("mean", "worst")
OBJECTIVES = {"climb_speed_m_s": "max", "mean_power_w": "min"}  # the default pair
# The second objective, beside climb speed: power, or distance per charge (a battery's mass
# then buys range).
SECOND_OBJECTIVES = {"mean_power_w": "min", "climb_height_per_charge_m": "max"}
_SAFETY = components.catalogue()["safety_factors"]


class Limit(NamedTuple):
    """One numeric constraint: the metric, its comparison with the limit (<, <= or >=), the name a reason uses."""

    metric: str
    sense: str
    limit: float
    name: str

    def holds(self, value: float) -> bool:
        """Tells whether `value` keeps the limit (its comparison `sense` with `limit`)."""
        return {"<": operator.lt, "<=": operator.le, ">=": operator.ge}[self.sense](value, self.limit)

    def headroom(self, value: float) -> float:
        """Returns how far inside the limit `value` is, as a share of the limit (< 0 outside; inf for a limit of 0)."""
        if self.limit == 0:
            return math.inf if self.holds(value) else -math.inf
        share = value / self.limit - 1.0
        return share if self.sense == ">=" else -share


@dataclass(frozen=True)
class Constraints:
    """What a feasible design must do at every inclination."""

    no_fall: bool = True
    no_peel: bool = True
    reachable: bool = True
    peak_torque_ratio_below: float = 1.0
    adhesion_margin_at_least: float = _SAFETY["combined"]
    # Limits from practice (data/components.toml: [safety_factors], [servo_thermal], each servo's
    # continuous_torque_fraction, [regulators], the batteries' max_continuous_discharge_a).
    shear_margin_at_least: float = _SAFETY["shear"]
    pull_off_margin_at_least: float = _SAFETY["pull_off"]
    rms_torque_ratio_at_most: float = 1.0
    time_above_continuous_at_most_s: float = components.constant("servo_thermal", "time_above_continuous_s")
    regulator_peak_ratio_at_most: float = 1.0
    regulator_continuous_ratio_at_most: float = 1.0
    battery_current_ratio_at_most: float = 1.0
    climb_height_per_charge_at_least_m: float = 0.0  # a mission requirement; 0: none

    def limits(self) -> list[Limit]:
        """Returns the numeric limits a feasible row keeps (the flags aside: fall, peel, reach)."""
        out = [
            Limit("peak_torque_ratio", "<", self.peak_torque_ratio_below, "stalled"),
            Limit("min_adhesion_margin", ">=", self.adhesion_margin_at_least, "adhesion margin"),
            Limit("min_shear_margin", ">=", self.shear_margin_at_least, "shear margin"),
            Limit("min_pull_off_margin", ">=", self.pull_off_margin_at_least, "pull-off margin"),
            Limit("rms_torque_ratio", "<=", self.rms_torque_ratio_at_most, "servo rms torque"),
            Limit("time_above_continuous_s", "<=", self.time_above_continuous_at_most_s, "servo time above rating"),
            Limit("regulator_peak_ratio", "<=", self.regulator_peak_ratio_at_most, "regulator peak current"),
            Limit(
                "regulator_continuous_ratio",
                "<=",
                self.regulator_continuous_ratio_at_most,
                "regulator continuous current",
            ),
            Limit("battery_current_ratio", "<=", self.battery_current_ratio_at_most, "battery current"),
        ]
        if self.climb_height_per_charge_at_least_m > 0:
            out.append(
                Limit(
                    "climb_height_per_charge_m",
                    ">=",
                    self.climb_height_per_charge_at_least_m,
                    "climb height per charge",
                )
            )
        return out

    def violations(self, row: dict) -> list[str]:
        """Names the constraints that one simulated row (metric -> value) breaks.

        A run that fell or measured nothing has no rates or margins (None or NaN): its reason says so
        once, not once per undefined limit; elsewhere an undefined value breaks its constraint.
        """
        broken = []
        if not row["finite"]:
            broken.append("not finite")
        if not row["measured_s"] > 0:  # the run ended before the warm-up and one whole gait cycle
            broken.append("not measured")
        if self.no_fall and row["fell"]:
            broken.append("fell")
        explained = bool(broken)
        if self.no_peel and row["peeled"]:
            broken.append("peeled")
        if self.reachable and not row["reachable"]:
            broken.append("unreachable")
        for limit in self.limits():
            value = row[limit.metric]
            if value is None or math.isnan(value):
                if not explained:
                    broken.append(limit.name)
            elif not limit.holds(value):
                broken.append(limit.name)
        return broken


@dataclass(frozen=True)
class SweepConfig:
    name: str
    samples: int
    sampler: str
    inclinations_deg: tuple[float, ...]
    duration_s: float
    ranges: dict[str, tuple[float, float]]  # numeric fields that vary, in Design field order
    choices: dict[str, tuple[str, ...]]  # categorical fields that vary, in Design field order
    fixed: dict[str, object]  # fields set for every design, in Design field order
    seed: int = 0
    chunk_size: int = 16
    aggregate: str = "mean"
    objectives: dict[str, str] = field(default_factory=lambda: dict(OBJECTIVES))
    constraints: Constraints = Constraints()
    mission: tuple[missions.Leg, ...] = ()  # legs; inclinations_deg is then each leg's

    @property
    def varied(self) -> tuple[str, ...]:
        """Returns the fields that vary, in Design field order."""
        return tuple(f for f in FIELD_TYPES if f in self.ranges or f in self.choices)

    def to_dict(self) -> dict:
        """Returns plain data (JSON-ready): what identifies a sweep in its manifest and on resume."""
        data = asdict(self)
        data["inclinations_deg"] = list(self.inclinations_deg)
        data["ranges"] = {k: list(v) for k, v in self.ranges.items()}
        data["choices"] = {k: list(v) for k, v in self.choices.items()}
        data["mission"] = list(data["mission"])
        return data


_TOP_KEYS = (
    "name",
    "seed",
    "samples",
    "sampler",
    "inclinations_deg",
    "duration_s",
    "chunk_size",
    "aggregate",
    "design",
    "objectives",
    "constraints",
    "mission",
)
_REQUIRED = ("name", "samples", "sampler", "duration_s", "design")


def load(path) -> SweepConfig:
    """Reads and validates a sweep file; errors name the file and the key."""
    data = components.read_toml(path)
    try:
        return parse(data)
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None


def parse(data: dict) -> SweepConfig:
    """Builds a SweepConfig from the TOML's mapping, or raises ValueError naming the first bad key."""
    _known_keys("", data, _TOP_KEYS)
    missing = [k for k in _REQUIRED if k not in data]
    if missing:
        raise ValueError(f"{missing[0]}: required key is missing")
    name = _string("name", data["name"])
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", name) or name.startswith("."):
        raise ValueError(f"name: {name!r} must be a folder name (letters, digits, '_', '-', '.')")
    if ("inclinations_deg" in data) == ("mission" in data):
        raise ValueError(
            "inclinations_deg: give the climb angles, or a [[mission]] of legs (each with its "
            "inclination_deg), one of them"
        )
    legs = missions.parse(data["mission"], _limited, _field_value) if "mission" in data else ()
    angles = tuple(leg.inclination_deg for leg in legs) or _inclinations(data["inclinations_deg"])
    ranges, choices, fixed = _design_space(_table("design", data["design"]))
    if not ranges and not choices:
        raise ValueError(
            "design: nothing varies; give a numeric field a [min, max] range or a categorical field a list of choices"
        )
    _check_designs(ranges, fixed, legs)
    default_objectives = missions.OBJECTIVES if legs else OBJECTIVES
    config = SweepConfig(
        name=name,
        samples=int(_number("samples", data["samples"], low=2, high=MAX_SAMPLES, integer=True)),
        sampler=_one_of("sampler", data["sampler"], SAMPLERS),
        inclinations_deg=angles,
        duration_s=_number("duration_s", data["duration_s"], low=0.0, high=LONGEST_RUN_S, open_low=True),
        ranges=ranges,
        choices=choices,
        fixed=fixed,
        seed=int(_number("seed", data.get("seed", 0), low=0, integer=True)),
        chunk_size=int(_number("chunk_size", data.get("chunk_size", 16), low=1, high=MAX_CHUNK, integer=True)),
        aggregate=_one_of("aggregate", data.get("aggregate", "mean"), AGGREGATES),
        objectives=_objectives(_table("objectives", data.get("objectives", dict(default_objectives))), legs),
        constraints=_constraints(_table("constraints", data.get("constraints", {}))),
        mission=legs,
    )
    return config


def of_folder(folder) -> SweepConfig:
    """Reads the config a results folder of `wallbot sweep` or `wallbot search` was made with (config.json)."""
    stamp = Path(folder) / "config.json"
    if not stamp.exists():
        raise ValueError(f"{folder}: no config.json; not a results folder of wallbot sweep or search")
    try:
        data = json.loads(stamp.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"{stamp}: not valid JSON ({err})") from None
    if "search" in data:  # a search's stamp holds its config and its options
        data = data["config"]
    known = {f.name for f in dataclasses.fields(SweepConfig)}
    try:
        return dataclasses.replace(
            SweepConfig(**{k: v for k, v in data.items() if k in known}),
            inclinations_deg=tuple(data["inclinations_deg"]),
            ranges={k: tuple(v) for k, v in data["ranges"].items()},
            choices={k: tuple(v) for k, v in data["choices"].items()},
            constraints=Constraints(**data["constraints"]),
            mission=tuple(missions.Leg(**leg) for leg in data.get("mission", ())),
        )
    except (TypeError, KeyError, AttributeError) as err:
        raise ValueError(f"{stamp}: not the config.json `wallbot sweep` or `search` writes ({err})") from None


def _inclinations(inclinations) -> tuple[float, ...]:
    if not isinstance(inclinations, list) or not inclinations:
        raise ValueError(f"inclinations_deg: expected a non-empty list of angles, got {inclinations!r}")
    angles = tuple(_number(f"inclinations_deg[{i}]", a, low=0.0, high=180.0) for i, a in enumerate(inclinations))
    if len(set(angles)) < len(angles):
        raise ValueError(f"inclinations_deg: angles repeat in {inclinations!r}")
    return angles


def _limited(where: str, value, low, high):
    return _number(where, value, low=low, high=high)


def _field_value(where: str, key: str, value):
    """One design field's single value, checked as the [design] table checks it."""
    if key in CATEGORICAL_FIELDS:
        return _choice(where, key, value)
    return _number(where, value, integer=FIELD_TYPES[key] == "int")


def _design_space(table: dict):
    for key in table:
        if key not in FIELD_TYPES:
            raise ValueError(f"design.{key}: unknown design field; known fields: {', '.join(FIELD_TYPES)}")
    ranges, choices, fixed = {}, {}, {}
    for key in (f for f in FIELD_TYPES if f in table):
        value, where = table[key], f"design.{key}"
        if key in CATEGORICAL_FIELDS:
            if isinstance(value, list):
                choices[key] = _choices(where, key, value)
            else:
                fixed[key] = _choice(where, key, value)
        elif isinstance(value, list):
            ranges[key] = _range(where, value, integer=FIELD_TYPES[key] == "int")
        else:
            fixed[key] = _number(where, value, integer=FIELD_TYPES[key] == "int")
    return ranges, choices, fixed


def _check_designs(ranges: dict, fixed: dict, legs=()) -> None:
    """The fixed values, and each end of each range with them, make valid designs: a range that
    reaches below zero or past a bound would sweep designs that can never be built. So does
    each mission leg's set of fields."""
    try:
        base = Design.from_dict(fixed)
    except ValueError as err:
        raise ValueError(f"design.{str(err).split(':')[0]}: {err}") from None
    for i, leg in enumerate(legs):
        try:
            leg.design(base)
        except ValueError as err:
            raise ValueError(f"mission[{i}]: {err}") from None
    for key, (low, high) in ranges.items():
        for end, value in (("min", low), ("max", high)):
            try:
                base.replace(**{key: value})
            except ValueError as err:
                raise ValueError(f"design.{key}: range {end} {value!r}: {err}") from None


def check_duration(config: SweepConfig) -> None:
    """Raises ValueError unless duration_s measures a whole gait cycle after the warm-up.

    That for the fixed design, for each end of each range and each choice with it, and on each
    mission leg (fold.check_duration: its one line names the shortest duration that does); a sampled
    design slower still gets rows "not measured". Run by run_sweep and run_search before anything is
    simulated, not by `parse`: it starts JAX, which a multi-host sweep must initialise first
    (engines/distributed.py).
    """
    from wallbot_mjx.engines import fold

    base = Design.from_dict(config.fixed)
    designs = [
        base,
        *(base.replace(**{key: end}) for key, ends in config.ranges.items() for end in ends),
        *(base.replace(**{key: name}) for key, names in config.choices.items() for name in names),
        *(leg.design(base) for leg in config.mission),
    ]
    fold.check_duration(designs, fold.RunConfig(duration_s=config.duration_s), "duration_s")


def _range(where: str, value: list, integer: bool) -> tuple:
    if len(value) != 2:
        raise ValueError(f"{where}: a range is [min, max], got {value!r}")
    low, high = (_number(f"{where}[{i}]", v, integer=integer) for i, v in enumerate(value))
    if low >= high:
        raise ValueError(f"{where}: range min {low!r} must be below max {high!r} (a single value fixes the field)")
    return low, high


def _choices(where: str, key: str, value: list) -> tuple[str, ...]:
    names = tuple(_choice(f"{where}[{i}]", key, v) for i, v in enumerate(value))
    if len(names) < 2 or len(set(names)) < len(names):
        raise ValueError(
            f"{where}: expected two or more distinct choices, got {value!r} (a single name fixes the field)"
        )
    return names


def _choice(where: str, key: str, value) -> str:
    name = _string(where, value)
    if name not in components.choices(key):
        raise ValueError(f"{where}: unknown choice {name!r}; choose one of {', '.join(components.choices(key))}")
    return name


def _objectives(table: dict, legs=()) -> dict[str, str]:
    """Climb speed first, then the second objective the table names; a mission's time and energy."""
    if legs:
        if table != missions.OBJECTIVES:
            wanted = ", ".join(f'{k} = "{v}"' for k, v in missions.OBJECTIVES.items())
            raise ValueError(f"objectives: a mission sweep optimises {wanted}; got {table!r}")
        return dict(table)
    first, sense = next(iter(OBJECTIVES.items()))
    seconds = [k for k in table if k != first]
    if (
        table.get(first) != sense
        or len(seconds) != 1
        or seconds[0] not in SECOND_OBJECTIVES
        or table[seconds[0]] != SECOND_OBJECTIVES[seconds[0]]
    ):
        options = " or ".join(f'{k} = "{v}"' for k, v in SECOND_OBJECTIVES.items())
        raise ValueError(f'objectives: the sweep optimises {first} = "{sense}" and one of {options}; got {table!r}')
    return {first: sense, seconds[0]: table[seconds[0]]}


def _constraints(table: dict) -> Constraints:
    defaults = Constraints()
    _known_keys("constraints.", table, tuple(asdict(defaults)))
    values = {}
    for key, default in asdict(defaults).items():
        value = table.get(key, default)
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise ValueError(f"constraints.{key}: expected true or false, got {value!r}")
            values[key] = value
        else:
            values[key] = _number(f"constraints.{key}", value, low=0.0)
    return Constraints(**values)


def _known_keys(prefix: str, table: dict, known: tuple[str, ...]) -> None:
    for key in table:
        if key not in known:
            raise ValueError(f"{prefix}{key}: unknown key; known keys: {', '.join(known)}")


def _table(key: str, value) -> dict:
    if not isinstance(value, dict):
        raise ValueError(f"{key}: expected a table, got {value!r}")
    return value


def _string(key: str, value) -> str:
    if not isinstance(value, str) or not value:
        raise ValueError(f"{key}: expected a non-empty string, got {value!r}")
    return value


def _one_of(key: str, value, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise ValueError(f"{key}: expected one of {', '.join(allowed)}, got {value!r}")
    return value


def _number(key: str, value, low=None, high=None, integer=False, open_low=False):
    """A finite int or float (a bool is not a number), within [low, high]; ints stay ints."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{key}: expected a {'whole ' if integer else ''}number, got {value!r}")
    if integer and value != int(value):
        raise ValueError(f"{key}: expected a whole number, got {value!r}")
    value = int(value) if integer else float(value)
    if low is not None and (value < low or (open_low and value == low)):
        raise ValueError(f"{key}: must be {'>' if open_low else '>='} {low}, got {value!r}")
    if high is not None and value > high:
        raise ValueError(f"{key}: must be <= {high}, got {value!r}")
    return value
