"""A mission: the job a design is for, as a sequence of legs on the wall (a sweep file's [[mission]]).

    [[mission]]                    # one table per leg, in order
    name = "up the steel"          # optional
    inclination_deg = 90
    distance_m = 2.0               # a straight leg: this far along the heading ...
    surface = "painted_steel"      # any Design field: set for this leg (surface, heading_deg,
    heading_deg = 0                # payload_kg, obstacle ...), over the design being swept

    [[mission]]
    inclination_deg = 90
    turn_deg = 90                  # ... or a turn in place by this angle (counter-clockwise > 0)
    turn_deg_s = 3.0               # at this yaw rate (required for a turn)

Each leg is one run of the design with the leg's fields set (a turn: stride 0, the turn rate
signed as the turn), measured like any run (its speed or yaw rate over whole gait cycles); the
leg's time is its distance over the speed along the heading (its angle over the yaw rate),
its energy that time by the run's mean power. A leg with an obstacle (its `obstacle` fields)
adds the time the crossing cost over the gait's plan (crossing_delay_s); its run must be long
enough to cross (the sweep's duration_s). The mission's time and energy are their sums, and
the constraints must hold on every leg. A leg the design does not get through (no advance, or
an obstacle not crossed) takes forever (inf): the design cannot do the mission.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from wallbot_mjx.robot.design import FIELD_TYPES, Design

# Per leg (results.csv), per mission (designs.csv): what each column means.
LEG_METRICS = {
    "leg": "the leg's place in the mission, 0 first",
    "leg_time_s": "the leg's distance / speed_m_s, or its turn / yaw_rate_deg_s, plus crossing_delay_s "
    "(inf: it does not get through)",
    "leg_energy_j": "leg_time_s * mean_power_w",
}
MISSION_METRICS = {
    "mission_time_s": "sum of the legs' leg_time_s",
    "mission_energy_j": "sum of the legs' leg_energy_j",
}
OBJECTIVES = {"mission_time_s": "min", "mission_energy_j": "min"}
_LEG_KEYS = ("name", "inclination_deg", "distance_m", "turn_deg")
_SET_BY_A_TURN = ("stride_m", "heading_deg")  # a turn in place has no stride and no heading


@dataclass(frozen=True)
class Leg:
    name: str
    inclination_deg: float
    distance_m: float  # 0 for a turn
    turn_deg: float  # 0 for a straight leg
    fields: dict = field(default_factory=dict)  # Design fields this leg sets

    @property
    def is_turn(self) -> bool:
        """Tells whether the leg turns (turn_deg is not 0)."""
        return self.turn_deg != 0.0

    def design(self, design: Design) -> Design:
        """Returns the design as it runs this leg (ValueError if the leg's fields make it invalid)."""
        fields = dict(self.fields)
        if self.is_turn:
            fields.update(stride_m=0.0, turn_deg_s=math.copysign(abs(fields["turn_deg_s"]), self.turn_deg))
        return design.replace(**fields)


def parse(legs, number, check_field) -> tuple[Leg, ...]:
    """Parses the [[mission]] array of tables as legs.

    `number(where, value, low, high)` and `check_field(where, key, value)` are the sweep file's own
    checks (config.py).
    """
    if not isinstance(legs, list) or not legs or not all(isinstance(leg, dict) for leg in legs):
        raise ValueError("mission: expected one [[mission]] table per leg")
    out = []
    for i, table in enumerate(legs):
        where = f"mission[{i}]"
        unknown = [k for k in table if k not in _LEG_KEYS and k not in FIELD_TYPES]
        if unknown:
            raise ValueError(
                f"{where}.{unknown[0]}: unknown key; a leg has {', '.join(_LEG_KEYS)} and any design field"
            )
        if "inclination_deg" not in table:
            raise ValueError(f"{where}.inclination_deg: required key is missing")
        if ("distance_m" in table) == ("turn_deg" in table):
            raise ValueError(f"{where}: give distance_m (a straight leg) or turn_deg (a turn in place), one of them")
        fields = {k: check_field(f"{where}.{k}", k, v) for k, v in table.items() if k in FIELD_TYPES}
        if "turn_deg" in table:
            if "turn_deg_s" not in fields or fields["turn_deg_s"] == 0:
                raise ValueError(f"{where}.turn_deg_s: a turn needs its yaw rate (deg/s, not 0)")
            clash = [k for k in _SET_BY_A_TURN if k in fields]
            if clash:
                raise ValueError(f"{where}.{clash[0]}: a turn in place sets no {clash[0]}")
        name = table.get("name", f"leg {i}")
        if not isinstance(name, str) or not name:
            raise ValueError(f"{where}.name: expected a non-empty string, got {name!r}")
        out.append(
            Leg(
                name=name,
                inclination_deg=number(f"{where}.inclination_deg", table["inclination_deg"], 0.0, 180.0),
                distance_m=number(f"{where}.distance_m", table["distance_m"], 0.0, None)
                if "distance_m" in table
                else 0.0,
                turn_deg=number(f"{where}.turn_deg", table["turn_deg"], -3600.0, 3600.0)
                if "turn_deg" in table
                else 0.0,
                fields=fields,
            )
        )
        if out[-1].distance_m == 0.0 and out[-1].turn_deg == 0.0:
            raise ValueError(f"{where}: a leg must go somewhere (distance_m > 0 or turn_deg != 0)")
    return tuple(out)


def simulate(designs: list[Design], legs: tuple[Leg, ...], cfg, evaluate) -> dict:
    """Runs every design on every leg: metric -> (n_designs, n_legs).

    The metrics are the run metrics of `evaluate` and LEG_METRICS. The legs at one inclination run
    as one batch.

    Args:
        designs: the designs to run.
        legs: the mission's legs.
        cfg: the run's settings (fold.RunConfig).
        evaluate: an engine's simulate_batch.
    """
    out: dict = {}
    for angle in dict.fromkeys(leg.inclination_deg for leg in legs):
        mine = [j for j, leg in enumerate(legs) if leg.inclination_deg == angle]
        batch = [legs[j].design(d) for d in designs for j in mine]
        metrics, _ = evaluate(batch, [angle], cfg)
        for key, values in metrics.items():
            column = out.setdefault(key, np.empty((len(designs), len(legs)), np.asarray(values).dtype))
            column[:, mine] = np.asarray(values).reshape(len(designs), len(mine))
    out.update(leg_figures(out, legs))
    return out


def leg_figures(metrics: dict, legs: tuple[Leg, ...]) -> dict:
    """Returns LEG_METRICS from the runs' metrics (n_designs, n_legs)."""
    n = metrics["speed_m_s"].shape[0]
    distance = np.array([leg.distance_m for leg in legs])
    turn = np.array([leg.turn_deg for leg in legs])
    is_turn = turn != 0
    rate = np.where(is_turn, metrics["yaw_rate_deg_s"] * np.sign(turn), metrics["speed_m_s"])
    todo = np.where(is_turn, np.abs(turn), distance)
    delay = np.nan_to_num(metrics["crossing_delay_s"], nan=0.0)  # NaN: no obstacle on this leg
    with np.errstate(divide="ignore", invalid="ignore"):
        time = np.where((rate > 0) & metrics["crossed"], todo / np.where(rate > 0, rate, 1.0) + delay, np.inf)
    return {
        "leg": np.broadcast_to(np.arange(len(legs)), (n, len(legs))),
        "leg_time_s": time.astype(np.float32),
        "leg_energy_j": (time * metrics["mean_power_w"]).astype(np.float32),
    }


def totals(rows: list[dict]) -> dict:
    """Returns MISSION_METRICS of one design from its legs' typed rows."""
    return {
        "mission_time_s": float(np.sum([r["leg_time_s"] for r in rows])),
        "mission_energy_j": float(np.sum([r["leg_energy_j"] for r in rows])),
    }
