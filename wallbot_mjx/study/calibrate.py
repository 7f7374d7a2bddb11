"""Calibrate the model's estimates against a prototype's measured climbs (`wallbot calibrate`), with
MuJoCo's system-identification toolbox (`mujoco.sysid`, the `calibrate` extra).

A builder measures, per run, the body's travel along the wall and the supply current against time
(and what the cups did); `read_measured` reads that folder (docs/calibration.md). Each estimate to
fit is a `Knob` on a data-file entry of the design (its servo's full-torque error, its surface's
friction, the lip gap its roughness leaves), a `sysid.Parameter` within the data file's range for
it, whose modifier writes it into the run's MjSpec. `calibrate` fits them by Levenberg-Marquardt
(`sysid.optimize`, mujoco.minimize) through the toolbox's hooks: its custom rollout (`Rollouts`)
runs every run of every candidate the optimiser asks for in one engine call, each candidate a
design naming its own copy of the data-file entries (components.extended); its modify_residual
(`Residual`) compares the runs binned in time, whitened by the sensors' stated noise and the
model's own jitter (`jitter`). The 95 % intervals are the toolbox's (`sysid.calculate_intervals`)
on what the runs tell beyond that jitter (`intervals`); the verdict says whether the fit
reproduces every run, which estimates the data cannot separate and what would separate them
(`Calibration.findings`); `front_shift` re-runs a results folder on the calibrated numbers.
export/calibration.py writes calibration.toml (the fitted values as an overlay of the data file,
components.apply_overlay) and the toolbox's HTML report.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import io
import math
from pathlib import Path
from typing import Callable, NamedTuple

import mujoco
import numpy as np
from mujoco import sysid  # without its names where its needs (the `calibrate` extra) are missing
from scipy.stats import qmc

from wallbot_mjx import LONGEST_RUN_S
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.engines.open_loop import open_loop
from wallbot_mjx.robot import components, ik, spec
from wallbot_mjx.robot.design import FIELD_TYPES, Design, Params
from wallbot_mjx.study import files, pareto, sweep, tables
from wallbot_mjx.study.calibration_options import BIN_S, JITTER_REPLICAS, MAX_ITERS, PREDICTED, RESTARTS, RUNS_TOML

COLUMNS = ("time_s", "travel_m", "current_a")  # a run's CSV
CUPS = ("front_right", "front_left", "rear_left", "rear_right")  # the model's legs 0-3
EVENTS = ("slip", "peel")
RUN_NUMERIC = "calibration_run"  # the run's index, carried by its MjSpec (the rollout hook reads it)
SIGNALS = ("travel_m", "current_a")  # a run's two signals, as the measured TimeSeries' columns
START_S = 0.5  # the fit compares the runs from here: the robot is set on the wall and gravity ramped in by then
FD_FRACTION = 0.1  # finite-difference step, of each estimate's range: its signal must stand above the model's jitter
REPRODUCE_RMS = 2.5  # a run whose travel or current residual RMS exceeds this many times the expected noise
# is not reproduced: a fit that explains a run has ~1 (0.4-1.8 in benchmarks/calibration.py's draws)
SCAN = 16  # where the first fit leaves a run unexplained: points tried for its restarts
CORRELATED = 0.9  # |correlation| of two estimates above which the data cannot separate them
# the extra climbs, at those of these angles not measured: predicted, and tried for a suggestion
CANDIDATE_INCLINATIONS_DEG = (0.0, 30.0, 45.0, 60.0, 90.0, 135.0, 180.0)


def require_toolbox() -> None:
    """Raises ValueError unless mujoco.sysid and its needs (the `calibrate` extra) import here."""
    if not hasattr(sysid, "optimize"):
        raise ValueError("calibration needs mujoco's system-identification toolbox: pip install -e '.[calibrate]'")


# --- what a builder measured -----------------------------------------------------------------


class Event(NamedTuple):
    """What a builder saw a cup do while it had to hold."""

    time_s: float
    cup: str  # one of CUPS
    kind: str  # one of EVENTS: "slip" (it slid), "peel" (it let go)


class Run(NamedTuple):
    """One measured climb: samples (n,) from its start (t = 0 when the gait starts)."""

    name: str
    inclination_deg: float
    heading_deg: float
    time_s: np.ndarray
    travel_m: np.ndarray  # the body's travel along the heading since the start
    current_a: np.ndarray  # the supply (battery) current
    events: tuple[Event, ...] = ()


class Measured(NamedTuple):
    """A folder of runs and the sensors' noise (one standard deviation of one sample)."""

    runs: tuple[Run, ...]
    travel_noise_m: float
    current_noise_a: float
    slip_seen_m: float = 0.005  # the smallest cup slide the builder would have seen


def read_measured(folder) -> Measured:
    """Reads MEASURED_DIR/runs.toml and the CSV files it names (docs/calibration.md).

    Bad input raises a ValueError naming the file and the key.
    """
    path = Path(folder) / RUNS_TOML
    if not path.exists():
        raise ValueError(f"{folder}: no {RUNS_TOML} (the measured runs' index; docs/calibration.md)")
    data = components.read_toml(path)
    known = {"travel_noise_m", "current_noise_a", "slip_seen_m", "run"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(f"{path}: unknown key {unknown[0]!r}; known: {', '.join(sorted(known))}")
    noise = {k: _positive(path, k, data.get(k)) for k in ("travel_noise_m", "current_noise_a")}
    runs = data.get("run")
    if not isinstance(runs, list) or not runs:
        raise ValueError(f"{path}: no [[run]] tables")
    read = tuple(_read_run(path, i, table) for i, table in enumerate(runs))
    names = [r.name for r in read]
    if len(set(names)) < len(names):
        raise ValueError(f"{path}: two runs are named {next(n for n in names if names.count(n) > 1)!r}")
    return Measured(read, **noise, slip_seen_m=_positive(path, "slip_seen_m", data.get("slip_seen_m", 0.005)))


def _positive(path: Path, key: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0 or not math.isfinite(value):
        raise ValueError(f"{path}: {key} must be a number > 0 (one standard deviation of one sample), got {value!r}")
    return float(value)


def _read_run(path: Path, i: int, table) -> Run:
    where = f"{path}: run {i + 1}"
    known = {"name", "file", "inclination_deg", "heading_deg", "event"}
    if not isinstance(table, dict) or set(table) - known:
        raise ValueError(f"{where}: expected keys {', '.join(sorted(known))}")
    for key in ("name", "file", "inclination_deg"):
        if key not in table:
            raise ValueError(f"{where}: {key} is missing")
    angle, heading = table["inclination_deg"], table.get("heading_deg", 0.0)
    if (
        not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (angle, heading))
        or not 0 <= angle <= 180
    ):
        raise ValueError(f"{where}: inclination_deg must be within [0, 180] and heading_deg a number")
    csv_path = path.parent / str(table["file"])
    if not csv_path.exists():
        raise ValueError(f"{where}: {csv_path} does not exist")
    rows = tables.read_csv(csv_path)
    if not rows or set(COLUMNS) - set(rows[0]):
        raise ValueError(f"{csv_path}: expected the columns {', '.join(COLUMNS)}")
    try:
        t, travel, current = (np.array([float(r[c]) for r in rows]) for c in COLUMNS)
    except ValueError as err:
        raise ValueError(f"{csv_path}: {err}") from None
    if not (np.isfinite(t).all() and np.isfinite(travel).all() and np.isfinite(current).all()):
        raise ValueError(f"{csv_path}: every cell must be a finite number")
    if len(t) < 2 or not np.all(np.diff(t) > 0) or t[-1] <= START_S + BIN_S:
        raise ValueError(f"{csv_path}: time_s must increase and run past {START_S + BIN_S:g} s")
    if t[-1] > LONGEST_RUN_S:
        raise ValueError(f"{csv_path}: the run lasts {t[-1]:g} s, longer than a run may last ({LONGEST_RUN_S:g} s)")
    return Run(
        str(table["name"]),
        float(angle),
        float(heading),
        t,
        travel,
        current,
        tuple(_event(where, e) for e in table.get("event", [])),
    )


def _event(where: str, table) -> Event:
    if (
        not isinstance(table, dict)
        or table.get("cup") not in CUPS
        or table.get("kind") not in EVENTS
        or not isinstance(table.get("time_s"), (int, float))
    ):
        raise ValueError(
            f"{where}: an event needs time_s, cup (one of {', '.join(CUPS)}) and kind (one of {', '.join(EVENTS)})"
        )
    return Event(float(table["time_s"]), table["cup"], table["kind"])


def write_measured(folder, measured: Measured) -> Path:
    """Writes `measured` in the format read_measured reads (a synthetic bench, an example)."""
    folder = Path(folder)
    lines = [
        f"travel_noise_m = {measured.travel_noise_m!r}",
        f"current_noise_a = {measured.current_noise_a!r}",
        f"slip_seen_m = {measured.slip_seen_m!r}",
    ]
    for run in measured.runs:
        lines += [
            "",
            "[[run]]",
            f'name = "{run.name}"',
            f'file = "{run.name}.csv"',
            f"inclination_deg = {run.inclination_deg!r}",
            f"heading_deg = {run.heading_deg!r}",
        ]
        for e in run.events:
            lines += ["[[run.event]]", f"time_s = {e.time_s!r}", f'cup = "{e.cup}"', f'kind = "{e.kind}"']
        rows = [dict(zip(COLUMNS, values)) for values in zip(run.time_s, run.travel_m, run.current_a)]
        files.write_atomic(folder / f"{run.name}.csv", tables.to_csv(rows, COLUMNS))
    files.write_atomic(folder / RUNS_TOML, "\n".join(lines) + "\n")
    return folder


# --- the estimates a calibration may fit -----------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Knob:
    """An estimate of the data file, resolved through a design: entry getattr(design, field) of
    table components.CATEGORIES[field], key `key`, the fitted value `per` times the entry's (a
    constant of an unnamed section, or 1)."""

    field: str
    key: str
    measure: str  # the bench measurement that pins it down alone
    modifier: Callable[[mujoco.MjSpec, Design, float], None] | None = None  # writes it into a run's MjSpec
    per: tuple[str, str] | None = None

    def scale(self) -> float:
        """Returns the factor from the entry's value to the fitted value: the constant `per` names, or 1."""
        return 1.0 if self.per is None else components.constant(*self.per)

    def entry(self, design: Design) -> str:
        """Returns the data-file entry the estimate replaces for `design`, as 'table.name.key'."""
        return f"{components.CATEGORIES[self.field]}.{getattr(design, self.field)}.{self.key}"

    def nominal(self, design: Design) -> float:
        """Returns the estimate's data-file value for `design`, in fitted units (times scale())."""
        return self.scale() * float(components.spec(self.field, getattr(design, self.field))[self.key])

    def bounds(self, design: Design) -> tuple[float, float]:
        """Returns the range (low, high) the estimate may be fitted within for `design`, in fitted units."""
        low, high = components.bounds(self.field, getattr(design, self.field), self.key)
        return self.scale() * low, self.scale() * high


def _servo_gain(s: mujoco.MjSpec, design: Design, error_deg: float) -> None:
    """Every servo's proportional gain for a full-torque error (as spec.py sets it from Params)."""
    kp = components.spec("servo", design.servo)["stall_torque_nm"] / math.radians(error_deg)
    for leg in range(ik.N_LEGS):
        for joint in spec.JOINTS:
            actuator = s.actuator(spec.name(leg, joint))
            actuator.gainprm[0], actuator.biasprm[1] = kp, -kp


def _friction(s: mujoco.MjSpec, design: Design, mu: float) -> None:
    """The sliding friction of every robot-wall pair: only explicit pairs collide (spec.py)."""
    for pair in s.pairs:
        pair.friction[0] = pair.friction[1] = mu


KNOBS = {
    "full_torque_error_deg": Knob(
        "servo",
        "full_torque_error_deg",
        "hang a known torque on one servo's horn (a weight on a lever) and read "
        "how far it turns off its target: the error at full torque is that angle x stall torque / the torque",
        _servo_gain,
    ),
    "friction": Knob(
        "surface",
        "friction",
        "pull one attached cup along the wall with a spring scale until it slides: "
        "friction = the pull at which it slides / the cup's holding force",
        _friction,
    ),
    # Acts on the engine's vacuum (the lip's leak, adhesion.py), which the MjSpec does not hold.
    "lip_gap_um": Knob(
        "surface",
        "ra_um",
        "a vacuum gauge on one cup held on the wall with the pumps running: the vacuum it "
        "reaches is the pumps' flow against the lip's leak",
        None,
        ("cups", "lip_gap_over_ra"),
    ),
}


def parameters(design: Design, names) -> sysid.ParameterDict:
    """Returns the sysid parameters of the estimates `names` (KNOBS) for `design`.

    They start at their data-file values, bounded by the data file's ranges for them.
    """
    require_toolbox()
    unknown = [n for n in names if n not in KNOBS]
    if unknown or not names:
        raise ValueError(f"--fit: {unknown[0] if unknown else 'nothing'!r}; choose from {', '.join(KNOBS)}")
    out = sysid.ParameterDict()
    for name in dict.fromkeys(names):
        knob = KNOBS[name]
        low, high = knob.bounds(design)
        nominal = knob.nominal(design)
        if not low < nominal < high:
            raise ValueError(f"{knob.entry(design)}: its value {nominal:g} is not inside its range [{low:g}, {high:g}]")
        modify = None if knob.modifier is None else (lambda s, p, k=knob: k.modifier(s, design, float(p.value[0])))
        out.add(sysid.Parameter(name, nominal, low, high, modifier=modify))
    return out


@contextlib.contextmanager
def candidates(design: Design, names: list[str], columns: np.ndarray):
    """Yields designs, one per row of `columns` (C, len(names)) of values of the estimates `names`.

    Each names its own copy of the data-file entries those values replace, while the block runs.
    """
    entries: dict[str, dict[str, dict]] = {}
    chosen = []
    for c, values in enumerate(np.asarray(columns, float)):
        changes: dict[str, dict] = {}
        for name, value in zip(names, values):
            knob = KNOBS[name]
            changes.setdefault(knob.field, {})[knob.key] = float(value) / knob.scale()
        fields = {}
        for field, keys in changes.items():
            base = getattr(design, field)
            fields[field] = f"{base}~calibration{c}"
            entries.setdefault(field, {})[fields[field]] = {**components.spec(field, base), **keys}
        chosen.append(fields)
    with contextlib.ExitStack() as stack:
        for field, table in entries.items():
            stack.enter_context(components.extended(field, table))
        yield [design.replace(**fields) for fields in chosen]


# --- the toolbox's hooks ------------------------------------------------------------------------


class Outcome(NamedTuple):
    """Every run of every candidate: (C candidates, R runs, n steps) traces and (C, R) metrics."""

    travel_m: np.ndarray
    current_a: np.ndarray
    time_s: np.ndarray  # (n,)
    metrics: dict


def simulate(design: Design, names: list[str], columns: np.ndarray, runs, duration_s: float, evaluate) -> Outcome:
    """Simulates every run of every candidate in one engine call, a trace row every step.

    Args:
        design: the prototype's design.
        names: the estimates the columns give, keys of KNOBS.
        columns: the candidates' values of the estimates (C, len(names)).
        runs: the runs to simulate (their inclination and heading).
        duration_s: each run's length, s.
        evaluate: an engine's simulate_batch.

    Returns:
        The Outcome: travel (m) and current (A), (C, R, n) each, the time (n,), and each metric (C, R).
    """
    headings = sorted({r.heading_deg for r in runs})
    angles = sorted({r.inclination_deg for r in runs})
    cfg = RunConfig(duration_s=duration_s, trace_every=1)
    with candidates(design, names, columns) as chosen:
        metrics, trace = evaluate([d.replace(heading_deg=h) for d in chosen for h in headings], angles, cfg)
    cells = [(headings.index(r.heading_deg), angles.index(r.inclination_deg)) for r in runs]
    pick = lambda a: np.stack([np.stack([a[c * len(headings) + h, k] for h, k in cells]) for c in range(len(columns))])
    pos = pick(np.asarray(trace.body_pos, float))
    heading = np.radians([r.heading_deg for r in runs])[None, :, None]
    travel = pos[..., 0] * np.sin(heading) + pos[..., 1] * np.cos(heading)
    volts = float(Params.from_designs(design).battery_voltage_v)
    return Outcome(
        travel,
        pick(np.asarray(trace.power_w, float)) / volts,
        np.asarray(trace.time_s[0, 0], float),
        {k: pick(np.asarray(v)) for k, v in metrics.items()},
    )


def synthesize(
    design: Design,
    truth: dict[str, float],
    runs: list[tuple[str, float, float]],
    duration_s: float,
    noise: tuple[float, float],
    rng: np.random.Generator,
    evaluate,
    sample_hz: float = 50.0,
) -> tuple[Measured, dict]:
    """Measures a synthetic prototype: `design` whose estimates are `truth`, run as `runs`.

    Each run lasts duration_s, sampled at sample_hz with Gaussian noise (travel m, current A: one
    standard deviation a sample).

    Args:
        design: the design as built.
        truth: the hidden values of the estimates (KNOBS name -> value).
        runs: the runs to measure (name, inclination, heading).
        duration_s: each run's length.
        noise: the sensors' noise.
        rng: draws the noise.
        evaluate: the engine.
        sample_hz: the sensors' sample rate.

    Returns:
        (Measured, the runs' metrics (metric -> (R,)) without noise).
    """
    every = max(1, int(round(1.0 / (sample_hz * spec.TIMESTEP_S))))
    placeholder = np.zeros(1)
    asked = [Run(name, float(a), float(h), placeholder, placeholder, placeholder) for name, a, h in runs]
    out = simulate(design, list(truth), np.array([list(truth.values())]), asked, duration_s, evaluate)
    rows = slice(every - 1, None, every)
    measured = tuple(
        run._replace(
            time_s=out.time_s[rows],
            travel_m=out.travel_m[0, k, rows] + rng.normal(0, noise[0], out.time_s[rows].shape),
            current_a=out.current_a[0, k, rows] + rng.normal(0, noise[1], out.time_s[rows].shape),
        )
        for k, run in enumerate(asked)
    )
    return Measured(measured, *noise), {k: v[0] for k, v in out.metrics.items()}


class Rollouts:
    """sysid's custom rollout: the toolbox asks run by run for the candidates of one residual
    call; the first ask simulates every run of them at once, the others read that batch."""

    def __init__(self, design: Design, runs: tuple[Run, ...], names: list[str], evaluate, duration_s: float):
        self.design, self.runs, self.names, self.evaluate, self.duration_s = design, runs, names, evaluate, duration_s
        self.kept: dict[bytes, Outcome] = {}
        self.engine_calls = 0

    def outcome(self, columns: np.ndarray) -> Outcome:
        """Returns the Outcome of the candidates `columns`, simulated once and kept for the next few asks."""
        key = np.asarray(columns, float).tobytes()
        if key not in self.kept:
            if len(self.kept) >= 4:  # the optimiser's current point, its Jacobian and a trial step
                self.kept.pop(next(iter(self.kept)))
            self.kept[key] = simulate(self.design, self.names, columns, self.runs, self.duration_s, self.evaluate)
            self.engine_calls += 1
        return self.kept[key]

    def verdicts(self, columns: np.ndarray) -> np.ndarray:
        """Returns (C, R) whether the robot falls or a cup peels, each run of each candidate."""
        metrics = self.outcome(columns).metrics
        return np.asarray(metrics["fell"], bool) | np.asarray(metrics["peeled"], bool)

    def __call__(self, *, models, datas, control_signal, initial_states, param_dicts, **_):
        run = int(models[0].numeric(RUN_NUMERIC).data[0])
        out = self.outcome(np.stack([p.as_vector() for p in param_dicts]))
        mapping = _mapping()
        return [
            sysid.SystemTrajectory(
                model=m,
                control=control,
                initial_state=state,
                sensordata=sysid.TimeSeries(
                    out.time_s, np.stack([out.travel_m[c, run], out.current_a[c, run]], 1), mapping
                ),
                state=sysid.TimeSeries(out.time_s, out.time_s[:, None]),
            )  # the engines return traces, not MjStates
            for c, (m, control, state) in enumerate(zip(models, control_signal, initial_states))
        ]


def _mapping() -> dict:
    return {name: (sysid.SignalType.MjSensor, np.array([column])) for column, name in enumerate(SIGNALS)}


class Bins(NamedTuple):
    """A run's comparison bins: the measured means and their noise (the mean of each bin's samples)."""

    edges: np.ndarray  # (b + 1,)
    centres: np.ndarray  # (b,)
    measured: np.ndarray  # (b, 2) travel since the first bin, current
    sigma: np.ndarray  # (b, 2) the stated noise of one sample over the root of the bin's samples

    def features(self, means: np.ndarray) -> np.ndarray:
        """Returns the compared numbers of bin means (b, 2): travel since the first bin (b - 1,), then current (b,)."""
        return np.concatenate([means[1:, 0] - means[0, 0], means[:, 1]])

    def split(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Splits features (..., f) into (travel (..., b - 1), current (..., b))."""
        return values[..., : len(self.centres) - 1], values[..., len(self.centres) - 1 :]


def bin_means(edges: np.ndarray, t: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Returns means (b, k) of values (n, k) sampled at t (n,) in bins [edges[i], edges[i+1]), and counts (b,)."""
    where = np.digitize(t, edges) - 1
    inside = (where >= 0) & (where < len(edges) - 1)
    counts = np.bincount(where[inside], minlength=len(edges) - 1)
    sums = np.stack([np.bincount(where[inside], v[inside], minlength=len(edges) - 1) for v in values.T], 1)
    return sums / np.maximum(counts, 1)[:, None], counts


def run_bins(run: Run, measured: Measured, duration_s: float, bin_s: float) -> Bins:
    """Returns the bins of `run` from START_S to its last sample within the simulated duration.

    Args:
        run: the measured run.
        measured: the measured runs (their stated noise).
        duration_s: the simulated duration, s.
        bin_s: a bin's length, s.
    """
    end = min(float(run.time_s[-1]), duration_s)
    edges = START_S + bin_s * np.arange(int(np.floor((end - START_S) / bin_s + 1e-9)) + 1)
    values = np.stack([run.travel_m, run.current_a], 1)
    edges = edges[np.concatenate([bin_means(edges, run.time_s, values)[1] > 0, [True]])]  # an empty bin joins the last
    if len(edges) < 3:  # the travel is compared from the first bin on: one bin compares none
        raise ValueError(
            f"run {run.name}: too few samples from {START_S:g} s to {end:g} s to compare; sample it at least "
            f"every {bin_s:g} s"
        )
    means, counts = bin_means(edges, run.time_s, values)
    sigma = np.array([measured.travel_noise_m, measured.current_noise_a]) / np.sqrt(counts)[:, None]
    means[:, 0] -= means[0, 0]
    return Bins(edges, 0.5 * (edges[1:] + edges[:-1]), means, sigma)


class Jitter(NamedTuple):
    """The model's own scatter in one run: a change of the estimates too small to act (JITTER_STEP of
    their ranges) moves its contacts' events a little, so its travel wanders like a random walk
    (each step shifts every later bin) and its current scatters bin to bin. Per bin, measured
    from JITTER_REPLICAS such runs (jitter)."""

    travel_step_var: float  # m^2 added to the travel's variance each bin
    current_var: float  # A^2

    def covariance(self, bins: Bins) -> np.ndarray:
        """Returns the (f, f) covariance of the run's features (Bins.features)."""
        b = len(bins.centres)
        steps = np.arange(1, b)
        return _blocks(self.travel_step_var * np.minimum.outer(steps, steps), self.current_var * np.eye(b))


def _blocks(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.zeros((len(a) + len(b),) * 2)
    out[: len(a), : len(a)], out[len(a) :, len(a) :] = a, b
    return out


JITTER_STEP = 1e-3  # of each estimate's range: its physics moves the runs < 0.1 mm, the jitter ~0.3 mm


def jitter(
    rollouts: Rollouts,
    x: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    bins: list[Bins],
    replicas: int = JITTER_REPLICAS,
) -> list[Jitter]:
    """Measures each run's Jitter at the estimates x from `replicas` runs a JITTER_STEP apart (one engine call).

    Args:
        rollouts: the engine calls, cached.
        x: the estimates (p,).
        low: their ranges' low ends (p,).
        high: their ranges' high ends (p,).
        bins: each run's bins.
        replicas: runs to measure the jitter from.
    """
    columns = jitter_columns(x, low, high, replicas)
    out = rollouts.outcome(columns)
    return [run_jitter(out, k, b, range(len(columns))) for k, b in enumerate(bins)]


def jitter_columns(x: np.ndarray, low: np.ndarray, high: np.ndarray, replicas: int) -> np.ndarray:
    """Returns (replicas, p) estimates a JITTER_STEP of their ranges about x (seeded).

    Args:
        x: the estimates (p,).
        low: their ranges' low ends (p,).
        high: their ranges' high ends (p,).
        replicas: rows to return.
    """
    return x + JITTER_STEP * (high - low) * np.random.default_rng(0).uniform(-1.0, 1.0, (replicas, len(x)))


def run_jitter(out: Outcome, k: int, b: Bins, rows) -> Jitter:
    """Measures run k's Jitter over the candidates `rows` of `out` (jitter_columns).

    Args:
        out: the Outcome of the jitter candidates.
        k: the run's index.
        b: the run's bins.
        rows: the candidates of `out` to measure over.
    """
    feats = np.stack(
        [
            b.features(bin_means(b.edges, out.time_s, np.stack([out.travel_m[c, k], out.current_a[c, k]], 1))[0])
            for c in rows
        ]
    )
    travel, current = b.split(feats)
    steps = np.diff(np.concatenate([np.zeros((len(feats), 1)), travel], 1), axis=1)
    return Jitter(float(np.var(steps, axis=0, ddof=1).mean()), float(np.var(current, axis=0, ddof=1).mean()))


def whitening(b: Bins, j: Jitter) -> tuple[np.ndarray, np.ndarray]:
    """Returns (L, L^-1 J L^-T): the Cholesky factor L of a run's features' covariance, and J whitened by it.

    The covariance is the stated noise of its bins and twice the jitter J (Residual).
    """
    measured = _blocks(np.diag(b.sigma[1:, 0] ** 2) + b.sigma[0, 0] ** 2, np.diag(b.sigma[:, 1] ** 2))
    chol = np.linalg.cholesky(measured + 2 * j.covariance(b))
    inner = np.linalg.solve(chol, j.covariance(b))
    return chol, np.linalg.solve(chol, inner.T)


class Residual:
    """sysid's modify_residual: a run's prediction binned as its measurement (Bins.features), minus
    it, whitened by their covariance: the sensors' stated noise (travel from the first bin, so the
    sensor's zero does not matter) and the model's jitter, twice (the prediction's, and the
    prototype's own scatter, taken as no smaller). Returns the binned series for the report."""

    def __init__(self, bins: list[Bins], scatter: list[Jitter]):
        self.bins = bins
        self.use(scatter)

    def use(self, scatter: list[Jitter]) -> None:
        """Whitens with the runs' jitter `scatter` (one per run)."""
        self.scatter = scatter
        self.chol, self.whitened_jitter = zip(*(whitening(b, j) for b, j in zip(self.bins, scatter)))

    def __call__(self, params, predicted, measured, model, return_pred_all, state=None):
        k = int(model.numeric(RUN_NUMERIC).data[0])
        b = self.bins[k]
        means, _ = bin_means(b.edges, predicted.times, predicted.data)
        res = np.linalg.solve(self.chol[k], b.features(means) - b.features(b.measured))
        means[:, 0] -= means[0, 0]
        # A run that went NaN (diverged) counts as far off, so the optimiser steps back from it.
        return (
            np.nan_to_num(res, nan=1e3, posinf=1e3, neginf=-1e3),
            sysid.TimeSeries(b.centres, means, predicted.signal_mapping),
            sysid.TimeSeries(b.centres, b.measured, measured.signal_mapping),
        )

    def split(self, run: int, res: np.ndarray) -> tuple[float, float]:
        """Returns the (travel, current) RMS of run `run`'s whitened residual: 1 is the expected noise."""
        travel, current = self.bins[run].split(res)
        return float(np.sqrt(np.mean(travel**2))), float(np.sqrt(np.mean(current**2)))


def sequences(design: Design, measured: Measured, duration_s: float) -> list:
    """Builds one sysid.ModelSequences per run.

    Each holds the run's MjSpec (the MuJoCo C scene at its inclination, its two signals as user
    sensors, its index as a numeric), the gait as its control (the export's gait.csv), the start
    state and the measured samples.
    """
    out = []
    n = int(round(duration_s / spec.TIMESTEP_S))
    for k, run in enumerate(measured.runs):
        walked = design.replace(heading_deg=run.heading_deg)
        s = spec.mujoco_c_spec(walked, run.inclination_deg)
        for name in SIGNALS:
            s.add_sensor(name=name, type=mujoco.mjtSensor.mjSENS_USER, dim=1)
        s.add_numeric(name=RUN_NUMERIC, data=[float(k)])
        m = s.compile()
        gait = open_loop(Params.from_designs(walked), n)
        qpos = m.qpos0.copy()
        qpos[spec.index(m).leg_qpos.reshape(-1)] = gait.servo[0]
        out.append(
            sysid.ModelSequences(
                run.name,
                s,
                run.name,
                sysid.create_initial_state(m, qpos),
                sysid.TimeSeries(gait.time_s, gait.ctrl),
                sysid.TimeSeries(run.time_s, np.stack([run.travel_m, run.current_a], 1), _mapping()),
            )
        )
    return out


# --- the fit and what it can tell ---------------------------------------------------------------


class Estimate(NamedTuple):
    """One fitted estimate: its data-file entry, value, 95 % interval half-width, range."""

    name: str
    entry: str
    nominal: float
    value: float
    half_width: float  # inf where the runs do not pin it down
    low: float
    high: float
    identified: bool  # the runs at least halve its spread over its range (intervals)

    @property
    def interval(self) -> tuple[float, float]:
        """Returns its 95 % interval: value +- half_width, or its whole range where the runs leave it open."""
        if not self.identified:
            return self.low, self.high
        return self.value - self.half_width, self.value + self.half_width

    @property
    def at_bound(self) -> bool:
        """Tells whether the value lies within 0.1 % of its range from a bound."""
        return min(self.value - self.low, self.high - self.value) <= 1e-3 * (self.high - self.low)


class RunFit(NamedTuple):
    """How well the fit reproduces one run: residual RMS in units of the stated noise."""

    name: str
    travel_rms: float
    current_rms: float
    events: tuple[str, ...]  # what the run's cups did that the fitted model does not, and vice versa

    @property
    def worst(self) -> float:
        """Returns the larger of the travel and the current RMS."""
        return max(self.travel_rms, self.current_rms)


class Suggestion(NamedTuple):
    """An extra climb and what the runs with it would pin down (suggest)."""

    inclination_deg: float
    pinned: tuple[str, ...]  # the estimates it would leave pinned down
    max_correlation: float  # the largest |correlation| among them
    half_widths: tuple[float, ...]  # 95 %, of every estimate


class Prediction(NamedTuple):
    """The fitted model's climb at an angle not measured (predict): each PREDICTED metric and its 95 % interval.

    inf half-widths where the robot falls or peels there (at the fit, a step off it or in a jitter
    run): no climb to predict; NaN values and half-widths where the runs are too short to measure
    one (fold.RunConfig)."""

    inclination_deg: float
    value: tuple[float, ...]  # of each PREDICTED metric
    half_width: tuple[float, ...]  # 95 %
    climbs: bool

    @property
    def no_interval(self) -> str | None:
        """Why the prediction has no interval (falls or peels; runs too short), or None."""
        if not self.climbs:
            return "falls or peels"
        if not all(math.isfinite(h) for h in self.half_width):
            return "not measured (the runs are too short for a measured gait cycle)"
        return None


class Calibration(NamedTuple):
    """A calibration's result (the sysid objects kept for the report)."""

    design: Design
    estimates: tuple[Estimate, ...]
    correlation: np.ndarray  # (p, p)
    runs: tuple[RunFit, ...]
    suggestions: tuple[Suggestion, ...]
    # at the CANDIDATE_INCLINATIONS_DEG not measured; () where the fit does not reproduce the runs
    predictions: tuple[Prediction, ...]
    reproduces: bool
    findings: tuple[str, ...]
    toolbox: dict  # sequences, initial and fitted ParameterDicts, opt_result, covariance, predictions

    @property
    def overlay(self) -> dict:
        """Returns the fitted values as a data-file overlay (table -> entry -> key -> value).

        It is {} when the model cannot reproduce the runs.
        """
        out: dict = {}
        if not self.reproduces:
            return out
        for e in self.estimates:
            table, name, key = e.entry.split(".")
            out.setdefault(table, {}).setdefault(name, {})[key] = e.value / KNOBS[e.name].scale()
        return out


class FitOptions(NamedTuple):
    bin_s: float = BIN_S
    max_iters: int = MAX_ITERS
    log: object = None  # where the optimiser's iterations are printed (a file); None: nowhere
    replicas: int = JITTER_REPLICAS  # runs that measure the model's jitter, at the start and at the fit
    restarts: int = RESTARTS  # fits started again where the first leaves a run unexplained


def calibrate(
    design: Design, measured: Measured, names: list[str], evaluate, options: FitOptions = FitOptions()
) -> Calibration:
    """Fits the estimates `names` (KNOBS) of `design` to the measured runs from their data-file values.

    The engine `evaluate` is an engine's simulate_batch that returns trace rows.

    Args:
        design: the prototype's design (as it was built).
        measured: read_measured's runs and noise.
        names: the estimates to fit, keys of KNOBS.
        evaluate: the engine.
        options: bins, iterations, the optimiser's log.
    """
    initial = parameters(design, names)
    names = initial.keys()
    duration = spec.TIMESTEP_S * math.ceil(max(float(r.time_s[-1]) for r in measured.runs) / spec.TIMESTEP_S)
    seqs = sequences(design, measured, duration)
    rollouts = Rollouts(design, measured.runs, names, evaluate, duration)
    bins = [run_bins(r, measured, duration, options.bin_s) for r in measured.runs]
    low, high = initial.get_bounds()
    residual = Residual(bins, jitter(rollouts, initial.as_vector(), low, high, bins, options.replicas))
    residual_fn = sysid.build_residual_fn(
        models_sequences=seqs, custom_rollout=rollouts, modify_residual=residual, resample_true=False, n_threads=1
    )
    fit = functools.partial(_optimize, residual_fn=residual_fn, rollouts=rollouts, options=options)
    fitted, result = fit(initial)
    # A fit that leaves a run unexplained may have stopped on a ridge (near a cliff the objective
    # folds): SCAN spread points of the ranges are tried in one engine call, the fit starts again
    # from the best `options.restarts` of them, and the best fit is kept.
    if options.restarts and not all(
        _reproduced(residual, k, r) for k, r in enumerate(residual_fn(fitted.as_vector(), fitted)[0])
    ):
        spread = low + qmc.Sobol(len(names), seed=0).random(SCAN) * (high - low)
        cost = (np.concatenate(residual_fn(spread.T, initial.copy())[0]) ** 2).sum(axis=0)
        for start in spread[np.argsort(cost)[: options.restarts]]:
            again = initial.copy()
            again.update_from_vector(start)
            tried = fit(again)
            if tried[1].extras["objective"][-1] < result.extras["objective"][-1]:
                fitted, result = tried
    # The intervals and the verdict whiten with the jitter where the fit ended (it grows where the robot sags more).
    x = fitted.as_vector()
    residual.use(jitter(rollouts, x, low, high, bins, options.replicas))
    res_star, pred_star, _ = residual_fn(x, fitted, return_pred_all=True)
    jac, steps = gentler(Jacobian(residual_fn, fitted.copy(), rollouts, low, high), x, np.concatenate(res_star))
    _, pred_nominal, records = residual_fn(initial.as_vector(), initial, return_pred_all=True)
    covariance, half, identified = intervals(res_star, jac, steps, residual, low, high)
    estimates = tuple(
        Estimate(n, KNOBS[n].entry(design), float(x0), float(x), float(h), float(lo), float(hi), bool(i))
        for n, x0, x, h, lo, hi, i in zip(names, initial.as_vector(), fitted.as_vector(), half, low, high, identified)
    )
    correlation = _correlation(covariance)
    metrics = rollouts.outcome(fitted.as_vector()[None]).metrics
    runs = tuple(
        RunFit(r.name, *residual.split(k, res_star[k]), _event_mismatches(r, metrics, k, measured))
        for k, r in enumerate(measured.runs)
    )
    reproduces = all(r.worst <= REPRODUCE_RMS for r in runs)
    suggestions, predictions = (), ()
    if reproduces:
        extra = extra_climbs(design, measured, estimates, evaluate, duration, options.replicas)
        predictions = predict(extra, covariance)
        if _pairs(estimates, correlation) or not all(e.identified for e in estimates):
            suggestions = suggest(extra, measured, estimates, (jac, steps), res_star, residual, duration, options.bin_s)
    toolbox = dict(
        sequences=seqs,
        initial=initial,
        fitted=fitted,
        result=result,
        covariance=covariance,
        predicted=[p[0] for p in pred_star],
        nominal=[p[0] for p in pred_nominal],
        measured=[r[0] for r in records],
        engine_calls=rollouts.engine_calls,
    )
    findings = _findings(estimates, correlation, runs, suggestions, predictions, reproduces)
    return Calibration(design, estimates, correlation, runs, suggestions, predictions, reproduces, findings, toolbox)


def _optimize(initial, *, residual_fn, rollouts: Rollouts, options: FitOptions):
    """sysid.optimize (mujoco.minimize's Levenberg-Marquardt) from `initial`'s values."""
    low, high = initial.get_bounds()
    # The columns scaled to unit norm ('jac'), the regulariser in 1e-3..1e4 by factors of 10
    # (mujoco.minimize's: 1e-6..1e8 by 10^0.1): where the model's jitter roughens the objective,
    # a rejected step is retried a few times, not dozens, each retry one engine call.
    return sysid.optimize(
        initial,
        residual_fn,
        optimizer="mujoco",
        verbose=False,
        max_iters=options.max_iters,
        jacobian=Jacobian(residual_fn, initial.copy(), rollouts, low, high),
        x_scale="jac",
        xtol=1e-4,
        mu_min=1e-3,
        mu_max=1e4,
        mu_factor=10.0,
        output=options.log or io.StringIO(),
    )


def _reproduced(residual: Residual, k: int, res: np.ndarray) -> bool:
    return max(residual.split(k, res)) <= REPRODUCE_RMS


def gentler(jacobian: Jacobian, x: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Returns (J (n, p), steps (p,)) for the intervals: each column the gentler of the two differences.

    The forward and the backward difference: a slope that changes across the fit measures a kink or
    a cliff on one side (the robot slides back, or all but falls); the gentler side bounds what the
    runs tell.
    """
    forward = jacobian(x, r)
    ahead = jacobian.steps
    backward = jacobian(x, r, back=True)
    pick = np.linalg.norm(backward, axis=0) < np.linalg.norm(forward, axis=0)
    return np.where(pick, backward, forward), np.where(pick, jacobian.steps, ahead)


def fd_steps(x: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Returns the finite-difference step of each estimate: FD_FRACTION of its range, away from the nearer bound."""
    return FD_FRACTION * (high - low) * np.where(np.ravel(x) > 0.5 * (low + high), -1.0, 1.0)


def back_steps(x: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Returns fd_steps the other way, toward the nearer bound, as far as it allows.

    A step shorter than a quarter of fd_steps' is taken forward instead.
    """
    ahead = fd_steps(x, low, high)
    room = np.clip(np.ravel(x) - ahead, low, high) - np.ravel(x)
    return np.where(np.abs(room) >= 0.25 * np.abs(ahead), room, ahead)


class Jacobian:
    """mujoco.minimize's jacobian(x, r): forward differences (fd_steps), every column in one
    residual call (one engine call). A step that makes the robot fall or peel in a run where it did
    not (or back) measures that cliff, not the slope: it is taken the other way, then halved."""

    def __init__(self, residual_fn, params, rollouts: Rollouts, low: np.ndarray, high: np.ndarray):
        self.residual_fn, self.params, self.rollouts, self.low, self.high = residual_fn, params, rollouts, low, high
        self.steps = None

    def __call__(self, x: np.ndarray, r: np.ndarray, back: bool = False) -> np.ndarray:
        """Forward differences at x (n,) or (n, 1), residual r; `back`: toward the nearer bound
        instead (as far as it allows: a step shorter than a quarter is taken forward)."""
        x = np.asarray(x, float).reshape(-1, 1)
        steps = (back_steps if back else fd_steps)(x, self.low, self.high)
        base = self.rollouts.verdicts(x.T)
        jac = np.empty((len(np.ravel(r)), len(steps)))
        redo = np.arange(len(steps))
        for retry in range(3):
            columns = x + np.diag(steps)[:, redo]
            shifted = np.concatenate(self.residual_fn(columns, self.params)[0])
            jac[:, redo] = (shifted - np.reshape(r, (-1, 1))) / steps[redo]
            crossed = (self.rollouts.verdicts(columns.T) != base).any(axis=1)
            redo = redo[crossed]
            if not len(redo) or retry == 2:
                break
            steps[redo] *= -1.0 if retry == 0 else 0.5
        self.steps = steps
        return jac


def information(rows: np.ndarray, step: np.ndarray, whitened_jitter) -> np.ndarray:
    """Returns the (p, p) J^T J of whitened finite-difference rows (n, p), less what the jitter adds.

    What the jitter of their two runs each adds: trace(whitened jitter) (1 + d_ij) / (h_i h_j) (intervals).
    """
    c = sum(float(np.trace(w)) for w in whitened_jitter)
    return rows.T @ rows - c * (1.0 + np.eye(len(step))) / np.outer(step, step)


def intervals(
    res_star: list[np.ndarray], jac: np.ndarray, step: np.ndarray, residual: Residual, low: np.ndarray, high: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Returns (covariance (p, p), 95 % half-widths (p,), identified (p,)) of the estimates.

    They are the toolbox's intervals (sysid.calculate_intervals) on what the runs tell beyond the
    model's jitter and the data file's ranges.

    Each finite difference of `jac` (steps `step`) spans two runs' jitter, so J^T J overstates the
    information by c (1 + d_ij) / (h_i h_j), c the trace of the whitened jitter (Residual); the fit's
    stationary point moves with that noise, whose variance adds to the covariance. The ranges are
    what was known before the runs (a uniform prior, variance range^2 / 12, added to the
    information): an estimate the runs leave open keeps about its range, and one correlated with
    it widens with it. An estimate is identified where the runs at least halve its prior spread;
    the others' intervals are their ranges (half-width inf here).

    Args:
        res_star: whitened residuals at the fit, per run.
        jac: whitened Jacobian (n, p) at the fit.
        step: its finite-difference steps (p,).
        residual: the fit's Residual (its whitened jitter).
        low, high: the estimates' ranges (p,).
    """
    g = (1.0 + np.eye(len(step))) / np.outer(step, step)
    s2 = _variance(res_star, len(step))
    moved = sum(float(r @ w @ r) for r, w in zip(res_star, residual.whitened_jitter))
    cov = posterior(information(jac, step, residual.whitened_jitter), s2, low, high, moved * g)
    covariance, half = sysid.calculate_intervals(res_star, np.linalg.cholesky(s2 * np.linalg.inv(cov)).T)
    return covariance, np.where(pinned(cov, low, high), half, np.inf), pinned(cov, low, high)


def pinned(cov: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Tells (p,) whether the runs at least halve each estimate's spread over its range (sd range / sqrt 12)."""
    return np.sqrt(np.diag(cov)) < 0.5 * (high - low) / np.sqrt(12.0)


def _variance(res_star: list[np.ndarray], p: int) -> float:
    """The residuals' variance per degree of freedom (the toolbox's s^2)."""
    final = np.concatenate(res_star)
    return float(final @ final) / max(final.size - p, 1)


def posterior(
    info: np.ndarray, s2: float, low: np.ndarray, high: np.ndarray, moved: np.ndarray | None = None
) -> np.ndarray:
    """Returns the (p, p) covariance of the estimates from the runs' information and the ranges as a prior.

    Args:
        info: the runs' information (p, p); its negative part, noise, is dropped.
        s2: the residual variance.
        low: the ranges' low ends (p,), a uniform prior with `high`.
        high: the ranges' high ends (p,).
        moved: the variance the jitter adds to where the fit stops (intervals), (p, p), through the
            same gain, so that the ranges bound it along what the runs leave open; None for none.
    """
    lam, vec = np.linalg.eigh(info)
    gain = np.linalg.inv(vec @ np.diag(np.clip(lam, 0.0, None)) @ vec.T + s2 * np.diag(12.0 / (high - low) ** 2))
    return s2 * gain + (0.0 if moved is None else gain @ moved @ gain)


def _correlation(covariance: np.ndarray) -> np.ndarray:
    sd = np.sqrt(np.clip(np.diag(covariance), 0, None))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.nan_to_num(covariance / np.outer(sd, sd))


def _pairs(estimates, correlation) -> list[tuple[int, int]]:
    """Estimates the data cannot separate: |correlation| above CORRELATED."""
    p = len(estimates)
    return [(i, j) for i in range(p) for j in range(i + 1, p) if abs(correlation[i, j]) > CORRELATED]


def _event_mismatches(run: Run, metrics: dict, k: int, measured: Measured) -> tuple[str, ...]:
    """What the run's cups did (its events) that the fitted model's run does not do, and back."""
    slip = float(metrics["slip_m"][0, k])
    model = {"slip": slip >= measured.slip_seen_m, "peel": bool(metrics["peeled"][0, k])}
    seen = {e.kind for e in run.events}
    out = ["the fitted model falls off the wall"] if bool(metrics["fell"][0, k]) else []
    for kind in EVENTS:
        if kind in seen and not model[kind]:
            out.append(f"you saw a cup {kind}; the fitted model's cups do not (largest slip {1e3 * slip:.1f} mm)")
        elif model[kind] and kind not in seen:
            out.append(f"the fitted model's cups {kind} (largest slip {1e3 * slip:.1f} mm); you saw none")
    return tuple(out)


class Extra(NamedTuple):
    """The climbs at the CANDIDATE_INCLINATIONS_DEG not measured (up-slope), in one engine call
    (extra_climbs): columns 0 the fit, 1..p a finite-difference step of each estimate ahead
    (fd_steps), p+1..2p back (back_steps), the rest jitter runs (jitter_columns)."""

    runs: tuple[Run, ...]  # sampled as the measured runs are
    ahead: np.ndarray  # (p,)
    back: np.ndarray  # (p,)
    out: Outcome


def extra_climbs(
    design: Design, measured: Measured, estimates, evaluate, duration_s: float, replicas: int = JITTER_REPLICAS
) -> Extra:
    """Simulates the Extra climbs of `design` at the fitted `estimates`, `replicas` jitter runs each."""
    angles = [a for a in CANDIDATE_INCLINATIONS_DEG if a not in {r.inclination_deg for r in measured.runs}]
    x = np.array([e.value for e in estimates])
    low, high = np.array([e.low for e in estimates]), np.array([e.high for e in estimates])
    ahead, back = fd_steps(x, low, high), back_steps(x, low, high)
    rate = min(len(r.time_s) / float(r.time_s[-1] - r.time_s[0]) for r in measured.runs)
    t = np.arange(0.0, duration_s, 1.0 / rate)
    runs = tuple(Run(f"extra_{a:g}", a, 0.0, t, t, t) for a in angles)
    columns = np.vstack([x, x + np.diag(ahead), x + np.diag(back), jitter_columns(x, low, high, replicas)])
    return Extra(runs, ahead, back, simulate(design, [e.name for e in estimates], columns, runs, duration_s, evaluate))


def _off_the_wall(extra: Extra) -> np.ndarray:
    """(R,) whether the robot falls or peels in each extra climb: at the fit, a step off it or in a jitter run."""
    metrics = extra.out.metrics
    return (np.asarray(metrics["fell"], bool) | np.asarray(metrics["peeled"], bool)).any(axis=0)


def predict(extra: Extra, covariance: np.ndarray) -> tuple[Prediction, ...]:
    """What the fitted model predicts for each extra climb, with 95 % intervals.

    Each PREDICTED metric's half-width is 1.96 sd of the estimates' covariance carried through
    its gentler finite difference (the smaller of ahead and back, as `gentler` takes the fit's),
    with the model's own jitter there (its jitter runs' variance) added. Linear: where a metric
    bends within the estimates' intervals (a climb near a stall) it is a first-order answer
    (benchmarks/calibration.py measures how often it holds the truth).

    Args:
        extra: extra_climbs at the fit.
        covariance: the estimates' (p, p) covariance (intervals).
    """
    p, off = len(extra.ahead), _off_the_wall(extra)
    out = []
    for k, run in enumerate(extra.runs):
        values, halves = [], []
        for metric in PREDICTED:
            m = np.asarray(extra.out.metrics[metric], float)[:, k]
            ahead, back = (m[1 : p + 1] - m[0]) / extra.ahead, (m[p + 1 : 2 * p + 1] - m[0]) / extra.back
            slope = np.where(np.abs(back) < np.abs(ahead), back, ahead)
            variance = slope @ covariance @ slope + np.var(m[2 * p + 1 :], ddof=1)
            values.append(float(m[0]))
            halves.append(math.inf if off[k] else float(1.96 * np.sqrt(variance)))
        out.append(Prediction(run.inclination_deg, tuple(values), tuple(halves), not bool(off[k])))
    return tuple(out)


def suggest(
    extra: Extra,
    measured: Measured,
    estimates,
    jac: tuple[np.ndarray, np.ndarray],
    res_star,
    residual: Residual,
    duration_s: float,
    bin_s: float,
) -> tuple[Suggestion, ...]:
    """Suggests extra climbs: what each would leave of the correlations and intervals.

    Each extra climb where the robot stays on the wall, sampled with the measured runs' rate and
    noise: its rows, the gentler difference of each estimate as the intervals take them (gentler),
    whitened by its own jitter, join the fit's.

    Args:
        extra: extra_climbs at the fit.
        measured: the measured runs.
        estimates: the fit.
        jac: the fit's whitened Jacobian (n, p) and its steps (p,) (gentler).
        res_star: the fit's whitened residuals per run.
        residual: the fit's Residual (its jitter).
        duration_s: the runs' length.
        bin_s: the bins' length.
    """
    x = np.array([e.value for e in estimates])
    low, high = np.array([e.low for e in estimates]), np.array([e.high for e in estimates])
    ahead, back, out, p = extra.ahead, extra.back, extra.out, len(x)
    s2 = _variance(res_star, p)
    fit = information(jac[0], jac[1], residual.whitened_jitter)
    off = _off_the_wall(extra)
    suggestions = []
    for k, run in enumerate(extra.runs):
        if off[k]:  # the robot falls or peels there: no run to measure
            continue
        b = run_bins(run, measured, duration_s, bin_s)
        chol, whitened = whitening(b, run_jitter(out, k, b, range(2 * p + 1, len(out.travel_m))))
        feats = np.stack(
            [
                b.features(bin_means(b.edges, out.time_s, np.stack([out.travel_m[c, k], out.current_a[c, k]], 1))[0])
                for c in range(2 * p + 1)
            ]
        )
        forward = np.linalg.solve(chol, (feats[1 : p + 1] - feats[0]).T) / ahead
        backward = np.linalg.solve(chol, (feats[p + 1 :] - feats[0]).T) / back
        pick = np.linalg.norm(backward, axis=0) < np.linalg.norm(forward, axis=0)
        step = np.where(pick, back, ahead)
        cov = posterior(fit + information(np.where(pick, backward, forward), step, [whitened]), s2, low, high)
        keep = pinned(cov, low, high)
        off_diagonal = np.abs(_correlation(cov) - np.eye(len(x)))[np.ix_(keep, keep)]
        suggestions.append(
            Suggestion(
                run.inclination_deg,
                tuple(e.name for e, k in zip(estimates, keep) if k),
                float(off_diagonal.max()) if off_diagonal.size else 0.0,
                tuple(float(w) for w in 1.96 * np.sqrt(np.diag(cov))),
            )
        )
    # Most estimates pinned down, then the least correlated.
    return tuple(sorted(suggestions, key=lambda s: (-len(s.pinned), s.max_correlation)))


def _findings(estimates, correlation, runs, suggestions, predictions, reproduces: bool) -> tuple[str, ...]:
    """The verdict and what the fit can and cannot tell, one sentence each, most important first."""
    worst = max(runs, key=lambda r: r.worst)
    out = (
        []
        if not reproduces
        else [
            f"the fit reproduces every run within {REPRODUCE_RMS:g}x the expected noise, the sensors' and the model's "
            f"own jitter (largest residual RMS {worst.worst:.2f}x, run {worst.name})"
        ]
    )
    for r in runs:
        if r.worst > REPRODUCE_RMS:
            out.append(
                f"the model cannot reproduce run {r.name}: residual RMS {r.worst:.1f}x the expected noise "
                f"(travel {r.travel_rms:.1f}x, current {r.current_rms:.1f}x) at the best fit within the data "
                "file's ranges"
            )
    if not reproduces:
        out.append(
            "no overlay is written: a fit that does not reproduce the runs would move the estimates to "
            "wrong values; check the design file, the runs' inclination and heading, the sensors' noise"
        )
    for r in runs:
        out += [f"run {r.name}: {e}" for e in r.events]
    for e in estimates:
        if e.at_bound and e.identified:  # one the runs leave open ends anywhere, a bound too
            out.append(
                f"{e.name} ended at the edge of its range [{e.low:g}, {e.high:g}]: the data want a value beyond it"
            )
    for i, j in _pairs(estimates, correlation):
        a, b = estimates[i], estimates[j]
        out.append(
            f"the runs cannot separate {a.name} from {b.name} (correlation {correlation[i, j]:+.2f}): "
            f"they move the measured signals the same way"
        )
    for e in estimates:
        if not e.identified:
            out.append(
                f"{e.name} is not pinned down by these runs (they leave it anywhere in its range "
                f"[{e.low:g}, {e.high:g}]): measure it directly: {KNOBS[e.name].measure}"
            )
    if suggestions:
        best = suggestions[0]
        now = {e.name for e in estimates if e.identified}
        gained = [n for n in best.pinned if n not in now]
        widths = ", ".join(f"{e.name} +-{w:.3g}" for e, w in zip(estimates, best.half_widths) if e.name in best.pinned)
        if gained or best.max_correlation < max(
            (abs(correlation[i, j]) for i, j in _pairs(estimates, correlation)), default=0.0
        ):
            out.append(
                f"of the climbs tried at other angles, one at {best.inclination_deg:g} deg would help most, by "
                f"a linear prediction: with it the runs would pin down {', '.join(best.pinned) or 'none'} "
                f"(95 % {widths or '-'}; largest correlation {best.max_correlation:.2f}); a hint, which has "
                "promised more than the fit then gave (docs/calibration.md): the bench tests are sure"
            )
        else:
            out.append(
                "no climb at the other angles tried ("
                + ", ".join(f"{a:g}" for a in CANDIDATE_INCLINATIONS_DEG)
                + " deg) would pin down more: the bench tests above would"
            )
    if predictions:
        out.append(
            "at the angles not measured the fitted model climbs (95 %, linear in the estimates, the model's jitter "
            "included): " + "; ".join(map(_predicted, predictions))
        )
    return tuple(out)


def _predicted(p: Prediction) -> str:
    if p.no_interval:
        return f"{p.inclination_deg:g} deg: {p.no_interval}"
    (speed, power), (speed_half, power_half) = p.value, p.half_width  # PREDICTED's order
    speed_mm_s = f"{1e3 * speed:.3g} +- {1e3 * speed_half:.2g} mm/s"
    return f"{p.inclination_deg:g} deg: {speed_mm_s}, {power:.3g} +- {power_half:.2g} W"


# --- what the calibration moves ----------------------------------------------------------------


class FrontShift(NamedTuple):
    """A results folder's designs re-run on the calibrated numbers: which front designs stay on
    the front, which leave it, which join it (design ids of its designs.csv)."""

    folder: str
    stay: list[int]
    leave: list[int]
    join: list[int]
    table: list[dict]  # designs.csv rows on the calibrated numbers

    def sentence(self) -> str:
        """Says in a sentence which front designs stay on the front, which leave it and which join it."""
        return (
            f"on the calibrated numbers {len(self.stay)} of the {len(self.stay) + len(self.leave)} front designs "
            f"of {self.folder} stay on the front ({_ids(self.stay)}), {len(self.leave)} leave it "
            f"({_ids(self.leave)}) and {len(self.join)} join it ({_ids(self.join)})"
        )


def _ids(ids: list[int]) -> str:
    return ", ".join(map(str, ids)) or "none"


def front_shift(folder, config, evaluate) -> FrontShift:
    """Re-runs every design of a results folder on the numbers in force and compares the front with the folder's.

    The folder's designs.csv, with `config` its config.json (config.of_folder); apply the overlay first.
    """
    folder = Path(folder)
    before = [tables.typed(r) for r in tables.read_csv(folder / "designs.csv")]
    candidates = [sweep.candidate({f: d[f] for f in FIELD_TYPES}, config.mission) for d in before]
    shape = min(config.chunk_size, len(candidates))
    rows = [
        r
        for start in range(0, len(candidates), shape)
        for r in sweep.chunk_rows(
            range(start, min(start + shape, len(candidates))), candidates, config, evaluate, shape
        )
    ]
    rows = [tables.typed({k: tables.csv_cell(v) for k, v in r.items()}) for r in rows]  # as the folder's were read
    for r in rows:
        r["design_id"] = before[r["design_id"]]["design_id"]
    table = tables.designs(rows, config)
    old = {d["design_id"] for d in before if d["pareto_rank"] == 0}
    new = {d["design_id"] for d in pareto.front(table, config.objectives)}
    return FrontShift(str(folder), sorted(old & new), sorted(old - new), sorted(new - old), table)


def write_front(out_dir, shift: FrontShift, config) -> None:
    """Writes the re-run folder's designs.csv beside calibration.toml."""
    files.write_atomic(Path(out_dir) / "designs.csv", tables.to_csv(shift.table, tables.columns(config)[1]))
