"""What every search method of `wallbot search --method` shares: the problem it is handed, its
init / ask / tell, the three ways a method reads an evaluated design (its objectives, how
many constraints it breaks, one weighted Chebyshev score), and `handover`: one method, then another.

A method is three functions around a state tuple:

    init(problem) -> state                  the initial sample is already evaluated: told here
    ask(state) -> (state, points)           one generation: field mappings to simulate in one batch
    tell(state, rows) -> state              their designs.csv rows, in order

Each method is deterministic for the problem's seed, and its asks depend only on the rows it
was told: a search replayed from its generation files asks the same points (search.py's resume).

Our own methods' states (es, the scalarised members, sobol, handover) are immutable tuples: any
state can be asked again. Optuna and pymoo keep their state inside the library object, which ask
and tell mutate; their states hold it through a `Live` handle, so that only the newest state of
such a method can be used and an older one raises `StaleState` instead of silently asking from
the library's newer state.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable, NamedTuple

import numpy as np

if TYPE_CHECKING:  # annotations only: this module sits below every study module it serves
    from wallbot_mjx.study.config import SweepConfig


class Problem(NamedTuple):
    config: SweepConfig
    points: list[dict]  # the initial sample (design 0, the baseline, first)
    rows: list[dict]  # its designs.csv rows
    batch: int  # designs per generation
    seed: int


class Method(NamedTuple):
    init: Callable
    ask: Callable
    tell: Callable


class StaleState(RuntimeError):
    """An older state of a method whose library keeps its own, mutable state."""


class Live:
    """A library object that ask and tell mutate, and the step it has reached; a state records
    the step it was made at (`stamp`), and `check` refuses a state of an earlier step."""

    def __init__(self, library):
        self.library = library
        self.step = 0

    def check(self, stamp: int):
        """The library object, if `stamp` is the newest step."""
        if stamp != self.step:
            raise StaleState(f"this state is of step {stamp}, the library's is at {self.step}: a method backed "
                             "by Optuna or pymoo can go on only from its newest state")
        return self.library

    def advance(self, stamp: int) -> int:
        """The next step's stamp, after `check(stamp)`."""
        self.check(stamp)
        self.step += 1
        return self.step


# A design that failed validation was never simulated: it breaks this many constraints, more
# than a simulated design usually does, so methods that count violations rank it last.
UNSIMULATED_VIOLATIONS = 3
# Added to the scalarised score of an infeasible design: above any feasible score, and
# more the more it breaks (ranks only see the order).
INFEASIBLE, PER_VIOLATION = 2.0, 1.0
# Objective values told for a design with none (not simulated, or NaN): worse than any real
# one, and finite, since libraries reject NaN. Its constraint violations rank it anyway.
NO_VALUE = {"max": -1e3, "min": 1e6}


def violations(row: dict) -> int:
    """How many constraints an evaluated design breaks (0: feasible)."""
    if row["feasible"]:
        return 0
    if row["finite"] is None:
        return UNSIMULATED_VIOLATIONS
    return len(row["reason"].split("; "))


def objective_values(row: dict, objectives: dict[str, str]) -> list[float]:
    """The design's objective values in the config's order, finite (NO_VALUE for none)."""
    values = []
    for key, sense in objectives.items():
        value = row[key]
        values.append(float(value) if value is not None and np.isfinite(value) else NO_VALUE[sense])
    return values


class Scalarise:
    """Weighted Chebyshev scalarisation of the two objectives (config.objectives: climb speed up,
    then mean power down or climb height per charge up), each a gap to the best of the initial
    sample, normalised by that sample; lower is better."""

    def __init__(self, table: list[dict], objectives: dict[str, str]):
        self.keys = tuple(objectives)
        self.sign = np.array([-1.0 if sense == "max" else 1.0 for sense in objectives.values()])
        # Scaled by the feasible designs: a fallen robot's "speed" is its slide down the wall
        # (metres per second), whose spread would drown every real difference in speed.
        usable = [d for d in table if d["feasible"]]
        if len(usable) < 2:
            usable = [d for d in table if d["finite"] and not d["fell"]] or [d for d in table if d["finite"]]
        values = np.array([[d[k] for k in self.keys] for d in usable], float).reshape(-1, len(self.keys))
        values = values[np.isfinite(values).all(axis=1)]  # a mission leg not advanced on takes forever
        self.ideal = np.where(self.sign < 0, values.max(0), values.min(0)) if len(values) else np.zeros(2)
        self.scale = np.maximum(np.ptp(values, 0), 1e-9) if len(values) else np.ones(2)

    def __call__(self, d: dict, weight: float) -> float:
        if d[self.keys[0]] is None:  # failed validation: never simulated
            return INFEASIBLE + UNSIMULATED_VIOLATIONS * PER_VIOLATION
        gaps = self.sign * (np.array([d[k] for k in self.keys], float) - self.ideal) / self.scale
        w = np.array([weight, 1.0 - weight])
        score = float(np.max(w * gaps) + 0.05 * np.sum(w * gaps))
        if not np.isfinite(score):
            score = INFEASIBLE
        return score + (INFEASIBLE + PER_VIOLATION * violations(d) if not d["feasible"] else 0.0)


def member_weights(members: int) -> np.ndarray:
    """Each member's weight on climb speed, evenly spread over (0, 1)."""
    return (np.arange(members) + 0.5) / members


def distinct_starts(initial: list[dict], weights: np.ndarray, scalarise: Scalarise) -> list[int]:
    """For each weight, the initial design that scores best for it and no member took before:
    members that start apart trace different stretches of the front."""
    taken: list[int] = []
    for w in weights:
        free = [i for i in range(len(initial)) if i not in taken] or list(range(len(initial)))
        taken.append(min(free, key=lambda i: scalarise(initial[i], w)))
    return taken


class HandoverState(NamedTuple):
    problem: Problem
    first: object  # the first method's state
    second: object  # the second method's state, None until the handover
    points: list[dict]  # every point told so far, the initial sample's first
    rows: list[dict]  # their designs.csv rows
    asked: list[dict]  # the points of the generation asked last


def handover(first: Method, second: Method, after: int) -> Method:
    """`first` until `after` designs are told, then `second`, started on every design told so far
    as its initial sample (a model-based method's quick start, a local method's steady climb)."""

    def init(problem: Problem) -> HandoverState:
        return HandoverState(problem, first.init(problem), None, list(problem.points), list(problem.rows), [])

    def ask(state: HandoverState):
        if state.second is None and len(state.rows) >= after:
            told = state.problem._replace(points=state.points, rows=state.rows)
            state = state._replace(second=second.init(told))
        if state.second is None:
            inner, points = first.ask(state.first)
            return state._replace(first=inner, asked=points), points
        inner, points = second.ask(state.second)
        return state._replace(second=inner, asked=points), points

    def tell(state: HandoverState, rows: list[dict]) -> HandoverState:
        state = state._replace(points=state.points + state.asked, rows=state.rows + rows)
        if state.second is None:
            return state._replace(first=first.tell(state.first, rows))
        return state._replace(second=second.tell(state.second, rows))

    return Method(init, ask, tell)
