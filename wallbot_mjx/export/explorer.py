"""The explorer of a results folder (`wallbot explore results/<name>`): one self-contained HTML page.

explorer.html embeds plotly.js and the folder's data, so it opens offline and can be mailed.
Its views are linked (explorer_page.html holds the page and the small script that links them):
the front (any two metrics, coloured by any field, infeasible designs marked by their binding
constraint), parallel coordinates over the varied fields and the objectives (brushing filters
every view), per-angle curves of the picked designs, a design card (fields, metrics per angle,
each constraint against its limit, the `wallbot export` command), a comparison of up to three
designs and, for a search, the hypervolume against simulations and the front by generation.

The folder is read as `wallbot sweep` and `wallbot search` leave it: the tables (designs.csv,
results.csv, pareto.csv, history.csv) once the run is done; while it runs, its chunk or
generation files, turned into the same tables by the study's own functions. Numbers go to the
page in display units (mm, mm/s, kg, W) as base64 float32 columns. Per-angle rows (the card, the
curves, the constraint bars) are embedded for at most DETAIL_LIMIT designs, the parallel
coordinates draw at most PARCOORDS_LINES lines and the front FRONT_POINTS points, all taken in one
order: the feasible designs by Pareto rank, the baseline, then a seeded random draw of the rest.
The brushes and the counts cover every design, drawn or not.
"""

from __future__ import annotations

import base64
import csv
import dataclasses
import functools
import hashlib
import html
import io
import json
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from pathlib import Path
from typing import NamedTuple

import numpy as np

from wallbot_mjx.engines.fold import METRICS
from wallbot_mjx.robot.design import CATEGORICAL_FIELDS, Design
from wallbot_mjx.study import files, mission, pareto, robust, tables

EXPLORER_HTML = "explorer.html"
RENDERS = "renders"  # <folder>/renders/<design_id>.gif|png|mp4|webm: `wallbot render` output the card shows
RENDER_TYPES = {".gif": "image/gif", ".png": "image/png", ".mp4": "video/mp4", ".webm": "video/webm"}
EMBED_RENDER_BYTES = 3_000_000  # a larger render is linked beside the page, not embedded
DETAIL_LIMIT = 20_000  # designs whose per-angle rows the page embeds
# Lines the parallel coordinates draw. Without a GPU (headless Chromium's software WebGL) their first
# drawing took 9 s at 500 lines and 32 s at 4 096, and a brush over 2 000 lines of 23 axes 41 s
# (benchmarks/explorer_load.py, 2 loaded cores); the brushes filter every design, drawn or not.
PARCOORDS_LINES = 1_000
# Points the front draws: each redraw of 100 000 took seconds there (the same benchmark).
FRONT_POINTS = 20_000
GENERATION_FRONTS = 8  # fronts drawn in the by-generation view, spread over the search
SAMPLE_SEED = 0

# Per-angle metrics the card lists and the curves draw from (those the folder has).
DETAIL_METRICS = (
    "climb_speed_m_s",
    "speed_m_s",
    "yaw_rate_deg_s",
    "leg_time_s",
    "leg_energy_j",
    "mean_power_w",
    "energy_per_m_j",
    "slip_m",
    "min_attached_cups",
    "peak_torque_ratio",
    "min_adhesion_margin",
    "min_shear_margin",
    "min_pull_off_margin",
    "rms_torque_ratio",
    "time_above_continuous_s",
    "regulator_peak_ratio",
    "regulator_continuous_ratio",
    "battery_current_ratio",
    "climb_height_per_charge_m",
    "max_payload_kg",
    "cycle_period_s",
    "fell",
    "peeled",
    "reachable",
)

# (name ending, unit, factor to the unit): the first that matches; names in UNIT_OF are exceptions.
UNITS = (
    ("_m_s", "mm/s", 1e3),
    ("_deg_s", "°/s", 1.0),
    ("_m", "mm", 1e3),
    ("_kg", "kg", 1.0),
    ("_w", "W", 1.0),
    ("_j", "J", 1.0),
    ("_deg", "°", 1.0),
    ("_kpa", "kPa", 1.0),
    ("_s", "s", 1.0),
    ("_n", "N", 1.0),
    ("_a", "A", 1.0),
)
UNIT_OF = {"climb_height_per_charge_m": ("_m", "m", 1.0), "energy_per_m_j": ("_j", "J/m", 1.0)}


class Unit(NamedTuple):
    """How a column is shown: its label with the unit, and the factor from the CSV's SI value."""

    label: str
    unit: str
    factor: float


def unit(name: str) -> Unit:
    """Returns the display label and unit of a field or metric.

    Lengths are in mm, speeds in mm/s, masses in kg, power in W.
    """
    match = UNIT_OF.get(name) or next((u for u in UNITS if name.endswith(u[0])), None)
    if match is None:
        return Unit(name.replace("_", " "), "", 1.0)
    stem = name[: -len(match[0])].replace("_", " ")
    return Unit(f"{stem} ({match[1]})", match[1], match[2])


class Constraint(NamedTuple):
    """One constraint of a sweep file as the explorer draws it: the name Constraints.violations
    gives it, the metric it reads and how (`sense`): "min" value >= limit, "max" value <= limit,
    "below" value < limit, "true"/"false" a flag that must be set / clear, "positive" value > 0,
    "finite" a finite value."""

    name: str
    metric: str
    sense: str
    limit: float | None


def constraints_of(config) -> list[Constraint]:
    """Returns the constraints config.constraints applies (Constraints.violations' order).

    A mission's "does not get through" comes with them.
    """
    c = config.constraints
    out = [Constraint("not finite", "finite", "true", None), Constraint("not measured", "measured_s", "positive", None)]
    out += [
        Constraint(name, metric, sense, None)
        for on, name, metric, sense in (
            (c.no_fall, "fell", "fell", "false"),
            (c.no_peel, "peeled", "peeled", "false"),
            (c.reachable, "unreachable", "reachable", "true"),
        )
        if on
    ]
    out += [
        Constraint(name, metric, sense, float(limit))
        for name, metric, sense, limit in (
            ("stalled", "peak_torque_ratio", "below", c.peak_torque_ratio_below),
            ("adhesion margin", "min_adhesion_margin", "min", c.adhesion_margin_at_least),
            ("shear margin", "min_shear_margin", "min", c.shear_margin_at_least),
            ("pull-off margin", "min_pull_off_margin", "min", c.pull_off_margin_at_least),
            ("servo rms torque", "rms_torque_ratio", "max", c.rms_torque_ratio_at_most),
            ("servo time above rating", "time_above_continuous_s", "max", c.time_above_continuous_at_most_s),
            ("regulator peak current", "regulator_peak_ratio", "max", c.regulator_peak_ratio_at_most),
            ("regulator continuous current", "regulator_continuous_ratio", "max", c.regulator_continuous_ratio_at_most),
            ("battery current", "battery_current_ratio", "max", c.battery_current_ratio_at_most),
        )
    ]
    if c.climb_height_per_charge_at_least_m > 0:
        out.append(
            Constraint(
                "climb height per charge",
                "climb_height_per_charge_m",
                "min",
                float(c.climb_height_per_charge_at_least_m),
            )
        )
    if config.mission:
        out.append(Constraint("does not get through", "leg_time_s", "finite", None))
    return out


def margin(constraint: Constraint, values: np.ndarray) -> np.ndarray:
    """Measures how far values sit inside the limit, as a ratio: >= 1 within it ("below": > 1), < 1 beyond.

    The ratio is the limit over the value for an upper limit, the value over the limit for a lower one;
    a flag or a finite/positive check gives inf (holds) or 0 (broken); NaN (not simulated) gives NaN.
    """
    v = np.asarray(values, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        if constraint.sense == "min":
            out = v / constraint.limit
        elif constraint.sense in ("max", "below"):
            out = np.where(v > 0, constraint.limit / v, np.inf)
        else:
            holds = {"true": v == 1, "false": v == 0, "positive": v > 0, "finite": np.isfinite(v)}[constraint.sense]
            out = np.where(holds, np.inf, 0.0)
    return np.where(np.isnan(v) & (constraint.sense != "finite"), np.nan, out)


def broken(constraint: Constraint, values: np.ndarray) -> np.ndarray:
    """Returns where values break the constraint (bool, values' shape), as Constraints.violations judges them."""
    m = margin(constraint, values)
    return ~(m > 1) if constraint.sense == "below" else ~(m >= 1)


class Study(NamedTuple):
    """What reading a folder takes from study/search.py, handed in by the command (cli/explore.py):
    importing it here would put the explorer's commands past the longest import chain allowed
    (tests/test_layout.py)."""

    config_of: Callable  # (folder) -> the SweepConfig its config.json holds
    worst_case: Callable  # (typed result rows with their variants, variants, config) -> designs.csv rows


class Folder(NamedTuple):
    """A results folder read as columns of CSV text (object arrays of str), whole or in progress."""

    config: object  # SweepConfig
    kind: str  # "sweep", "search" or "mission"
    designs: Mapping  # designs.csv column -> (n_designs,) text
    results: Mapping  # results.csv column -> (n_rows,) text
    ends: list[int]  # a search: designs simulated by the end of each generation (cumulative)
    history: dict | None  # a search: history.csv's columns (floats), or the same computed from the generations
    complete: bool  # the tables are the run's final ones (False: built from its chunks / generations)
    signature: str  # of the files read: changes when the run writes more


def read(folder, study: Study) -> Folder:
    """Reads the folder's tables, from the finished run's CSV files or, while it runs, its partial files."""
    folder = Path(folder)
    config = study.config_of(folder)
    # config.json holds a mission's legs as plain tables
    config = dataclasses.replace(
        config, mission=tuple(mission.Leg(**leg) if isinstance(leg, dict) else leg for leg in config.mission)
    )
    stamp = json.loads((folder / "config.json").read_text())
    options = stamp.get("search")  # a search's stamp holds its options
    partial = sorted((folder / ("generations" if options is not None else "chunks")).glob("*.csv"))
    final = folder / "designs.csv"
    signature = _signature(folder)
    complete = (
        final.exists()
        and (folder / "results.csv").exists()
        and all(p.stat().st_mtime_ns <= final.stat().st_mtime_ns for p in partial)
    )
    kind = "search" if options is not None else "mission" if config.mission else "sweep"
    if complete:
        designs = _table(final, ("design_id", "feasible", "pareto_rank", "reason", *config.varied))
        results = _table(folder / "results.csv", ("design_id",))
        history = None
        if options is not None and (folder / "history.csv").exists():
            history = {k: _floats(v) for k, v in _columns(folder / "history.csv").items()}
        ends = [int(x) for x in history["designs"]] if history else []
        return Folder(config, kind, designs, results, ends, history, True, signature)
    text_rows, ends = [], []
    for path in partial:
        rows = tables.read_csv(path)
        text_rows += rows
        ends.append((ends[-1] if ends else 0) + len({r["design_id"] for r in rows}))
    typed = [tables.typed(r) for r in text_rows]
    result_columns, design_columns = tables.columns(config)
    if options is not None:
        variants = 1 + (robust.PERTURBED_VARIANTS if options.get("robust") else 0)
        table = study.worst_case(typed, variants, config)
        text_rows = [r for r in text_rows if r["variant"] == "0"]
    else:
        table = tables.designs(typed, config)
    designs = _columns(tables.to_csv(table, design_columns))
    results = _columns(tables.to_csv(text_rows, result_columns))
    history = _history(table, ends, config.objectives) if options is not None else None
    return Folder(config, kind, designs, results, ends, history, False, signature)


def _history(table: list[dict], ends: list[int], objectives: dict) -> dict:
    """history.csv's simulations (nominal: one a design) and hypervolume columns of a search in progress."""
    reference = pareto.reference_point(table, objectives)
    volume = [pareto.table_hypervolume(table[:end], objectives, reference) for end in ends]
    return {"simulations": np.array(ends, float), "designs": np.array(ends, float), "hypervolume": np.array(volume)}


def _signature(folder: Path) -> str:
    """A digest of the names, sizes and times of the files a run writes: it changes as the run goes on."""
    paths = [folder / n for n in ("config.json", "designs.csv", "results.csv", "pareto.csv", "history.csv")]
    paths += [*folder.glob("chunks/*.csv"), *folder.glob("generations/*.csv"), *folder.glob(f"{RENDERS}/*")]
    stats = [(p.name, p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(paths) if p.exists()]
    return hashlib.sha1(repr(stats).encode()).hexdigest()[:16]


class _Columns(Mapping):
    """A CSV table's columns by name, each made an array of its cells' text (str objects) when first
    read: a 100 000-design folder's results.csv has 80 columns, of which the page needs 30."""

    def __init__(self, header: list[str], rows: list[list[str]]):
        self._at = {name: j for j, name in enumerate(header)}
        self._rows = rows
        self._made: dict[str, np.ndarray] = {}

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._made:
            j = self._at[name]
            self._made[name] = np.array([row[j] for row in self._rows], dtype=object)
        return self._made[name]

    def __contains__(self, name) -> bool:  # without making the column
        return name in self._at

    def __iter__(self):
        return iter(self._at)

    def __len__(self) -> int:
        return len(self._at)


def _columns(source) -> _Columns:
    """A CSV file's (or CSV text's) columns."""
    with open(source, newline="") if isinstance(source, Path) else io.StringIO(source) as f:
        reader = csv.reader(f)
        header = next(reader, [])
        return _Columns(header, list(reader))


def _table(path: Path, needed) -> _Columns:
    """A finished run's table; a ValueError, one line, where it lacks a column the page reads or a
    row has more or fewer cells than the header (a file edited or cut short)."""
    table = _columns(path)
    missing = [name for name in needed if name not in table]
    if missing:
        raise ValueError(f"{path}: no column {', '.join(missing)}: not a table as wallbot sweep or search writes it")
    cut = next((i for i, row in enumerate(table._rows) if len(row) != len(table)), None)
    if cut is not None:
        raise ValueError(f"{path}: row {cut + 1} has {len(table._rows[cut])} cells, the header {len(table)}")
    return table


_CELLS = {"": "nan", "True": "1", "False": "0"}  # not simulated; flags


def _floats(text) -> np.ndarray:
    """Cells as float64: '' (not simulated) as NaN, 'True'/'False' as 1/0."""
    cells = np.array(text, dtype=object)
    for word, number in _CELLS.items():
        cells[cells == word] = number
    return cells.astype(float)


def _encode(values: np.ndarray, dtype: str = "f4") -> dict:
    """A column as plotly.js's typed-array JSON ({dtype, bdata: base64}); non-finite floats as NaN."""
    array = np.asarray(values, dtype=dtype)
    if array.dtype.kind == "f":
        array = np.where(np.isfinite(array), array, np.nan).astype(dtype)
    return {"dtype": dtype, "bdata": base64.b64encode(np.ascontiguousarray(array).tobytes()).decode()}


def _categories(text: np.ndarray) -> dict:
    """A text column as codes (uint16) into its sorted labels."""
    labels, codes = np.unique(text, return_inverse=True)
    return {"codes": _encode(codes, "u2" if len(labels) < 2**16 else "u4"), "labels": labels.tolist()}


@dataclass(frozen=True)
class Detail:
    """Per-angle rows of the designs that carry them: metrics (n_detail, n_angles, n_metrics) in
    display units and each constraint's worst margin (n_detail, n_constraints) and angle."""

    rows: np.ndarray  # (n_designs,) int: each design's detail row, -1 for none
    chosen: np.ndarray  # (n_detail,) int: the designs of the detail rows
    metrics: tuple[str, ...]
    values: np.ndarray
    worst: np.ndarray
    worst_at: np.ndarray


def _per_design(folder: Folder) -> tuple[np.ndarray, int]:
    """results.csv's rows ordered by design (designs.csv's order), then as written; and rows per design."""
    ids = folder.designs["design_id"].astype(int)
    place = {i: k for k, i in enumerate(ids)}
    result_ids = folder.results["design_id"].astype(int)
    order = np.argsort([place[i] for i in result_ids], kind="stable")
    per = len(result_ids) // max(len(ids), 1)
    if per * len(ids) != len(result_ids):
        raise ValueError(f"results.csv has {len(result_ids)} rows for {len(ids)} designs: not a whole number a design")
    return order, per


def constraint_margins(folder: Folder) -> tuple[list[Constraint], np.ndarray, np.ndarray]:
    """Returns the constraints, each design's worst margin over its angles and the angle where it is worst.

    The margins are (n_designs, n_constraints).
    """
    order, per = _per_design(folder)
    checks = constraints_of(folder.config)
    n = len(folder.designs["design_id"])
    worst = np.full((n, len(checks)), np.nan)
    at = np.zeros((n, len(checks)), int)
    for j, check in enumerate(checks):
        m = margin(check, _floats(folder.results[check.metric])[order].reshape(n, per))
        filled = np.where(np.isnan(m), np.inf, m)
        at[:, j] = np.argmin(filled, axis=1) if per else 0
        worst[:, j] = np.take_along_axis(m, at[:, [j]], axis=1)[:, 0] if per else np.nan
    return checks, worst, at


def binding(folder: Folder, checks: list[Constraint], worst: np.ndarray) -> np.ndarray:
    """Returns each design's binding constraint.

    That is an infeasible design's hard failure (not finite, fell, ...) or else the limit it breaks by
    most; a feasible design's nearest limit; the first reason's name where the nominal rows break
    nothing (a robust search's perturbed variants) or the design is invalid.
    """
    names = np.array([c.name for c in checks] or [""])
    hard = np.array([c.limit is None for c in checks], bool)
    below = np.array([c.sense == "below" for c in checks], bool)
    is_break = np.where(below, ~(worst > 1), ~(worst >= 1)) & ~np.isnan(worst)
    hard_break = is_break & hard
    soft = np.where(hard | np.isnan(worst), np.inf, worst)
    nearest = names[np.argmin(soft, axis=1)] if checks else names[:0]
    first_hard = names[np.argmax(hard_break, axis=1)] if checks else names[:0]
    reasons = folder.designs["reason"]
    stated = np.array([r.split("; ")[0].split(" at ")[0].split(" on legs ")[0] for r in reasons], dtype=str)
    feasible = folder.designs["feasible"] == "True"
    out = np.where(
        hard_break.any(axis=1),
        first_hard,
        np.where((is_break.any(axis=1) | feasible) & np.isfinite(soft).any(axis=1), nearest, stated),
    )
    return np.where(np.char.startswith(reasons.astype(str), tables.INVALID), "invalid design", out).astype(str)


def _detail_order(folder: Folder) -> np.ndarray:
    """Designs in the order they get per-angle detail: feasible by Pareto rank, the baseline, then a seeded draw."""
    n = len(folder.designs["design_id"])
    rank = _floats(folder.designs["pareto_rank"])
    draw = np.random.default_rng(SAMPLE_SEED).permutation(n).astype(float)
    baseline = folder.designs["design_id"] == "0"
    key = np.where(np.isnan(rank), np.where(baseline, -0.5, n + draw), rank - n)  # ranks first, then baseline
    return np.argsort(key, kind="stable")


def detail(folder: Folder, worst: np.ndarray, at: np.ndarray, limit: int = DETAIL_LIMIT) -> Detail:
    """Returns the per-angle detail of the first `limit` designs of _detail_order.

    Args:
        folder: the results folder, read.
        worst: each design's worst margin per constraint (n_designs, n_constraints).
        at: the angle index where each is worst (n_designs, n_constraints).
        limit: how many designs get detail.
    """
    order, per = _per_design(folder)
    n = len(folder.designs["design_id"])
    chosen = np.sort(_detail_order(folder)[:limit])
    rows = np.full(n, -1)
    rows[chosen] = np.arange(len(chosen))
    names = tuple(m for m in DETAIL_METRICS if m in folder.results)
    values = (
        np.stack([_floats(folder.results[m])[order].reshape(n, per)[chosen] * unit(m).factor for m in names], axis=-1)
        if names and per
        else np.zeros((len(chosen), per, 0))
    )
    return Detail(rows, chosen, names, values, worst[chosen], at[chosen])


def page_data(folder_path, folder: Folder) -> dict:
    """Gathers everything the page shows, JSON-ready.

    That is the designs' columns, the per-angle detail and the search's figures.
    """
    config, designs = folder.config, folder.designs
    n = len(designs["design_id"])
    checks, worst, at = constraint_margins(folder)
    bind = binding(folder, checks, worst)
    varied = list(config.varied)
    metric_names = [m for m in (*METRICS, *mission.MISSION_METRICS) if m in designs and m not in tables.FLAGS]
    columns, info = {}, {}
    for name in varied:
        if name in CATEGORICAL_FIELDS or tables.FIELD_TYPES[name] == "str":
            columns[name] = _categories(designs[name])
            info[name] = {"label": name.replace("_", " "), "unit": "", "categorical": True, "kind": "field"}
        else:
            columns[name] = _encode(_floats(designs[name]) * unit(name).factor)
            info[name] = {**unit(name)._asdict(), "categorical": False, "kind": "field"}
    shown_metrics = []
    for name in metric_names:
        values = _floats(designs[name]) * unit(name).factor
        finite = values[np.isfinite(values)]
        if name in config.objectives or (finite.size and finite.min() != finite.max()):
            columns[name] = _encode(values)
            info[name] = {
                **unit(name)._asdict(),
                "categorical": False,
                "kind": "objective" if name in config.objectives else "metric",
            }
            shown_metrics.append(name)
    rank = _floats(designs["pareto_rank"])
    columns.update(
        design_id=_encode(designs["design_id"].astype(int), "i4"),
        feasible=_encode(designs["feasible"] == "True", "u1"),
        fell=_encode(designs["fell"] == "True", "u1"),
        pareto_rank=_encode(np.where(np.isnan(rank), -1, rank), "i4"),
        reason=_categories(designs["reason"]),
        binding=_categories(bind),
    )
    info["pareto_rank"] = {"label": "Pareto rank", "unit": "", "categorical": False, "kind": "metric"}
    more = detail(folder, worst, at)
    folder_arg = Path(folder_path).as_posix()
    return {
        "meta": {
            "name": config.name,
            "kind": folder.kind,
            "folder": folder_arg,
            "complete": folder.complete,
            "designs": n,
            "feasible": int((designs["feasible"] == "True").sum()),
            "version": folder.signature,
            "objectives": [[k, v] for k, v in config.objectives.items()],
            "varied": varied,
            "metrics": shown_metrics,
            "aggregate": config.aggregate,
            "angles": [leg.name for leg in config.mission] if config.mission else list(config.inclinations_deg),
            "angle_label": "mission leg" if config.mission else "inclination (°)",
            "fixed": {k: tables.display(v) for k, v in config.fixed.items()},
            "baseline": _baseline(designs),
            "detail_limit": DETAIL_LIMIT,
            "generated": time.strftime("%Y-%m-%d %H:%M:%S"),
        },
        "columns": columns,
        "info": info,
        "detail": {
            "rows": _encode(more.rows, "i4"),
            "metrics": list(more.metrics),
            "info": {m: unit(m)._asdict() for m in more.metrics},
            # a flag's margin is inf where it holds: kept finite, as non-finite values go as NaN (not simulated)
            "values": _encode(more.values.ravel()),
            "worst": _encode(np.minimum(more.worst, 1e30).ravel()),
            "worst_at": _encode(more.worst_at.ravel(), "u1"),
            "constraints": [c._asdict() for c in checks],
            # a run in progress has no table to name a row of: the card's export command sets the fields
            "fields_text": None if folder.complete else [[designs[f][k] for f in varied] for k in more.chosen],
        },
        # the order in which designs are drawn: the parallel coordinates its first PARCOORDS_LINES,
        # the front its first FRONT_POINTS
        "order": _encode(_detail_order(folder), "i4"),
        "limits": {"lines": PARCOORDS_LINES, "points": FRONT_POINTS},
        "export": _export(folder_path, folder),
        "renders": _renders(Path(folder_path)),
        "search": _search_figures(folder) if folder.kind == "search" else None,
    }


def _baseline(designs: dict) -> int | None:
    found = np.flatnonzero(designs["design_id"] == "0")
    return int(found[0]) if found.size else None


def _export(folder_path, folder: Folder) -> dict:
    """How the card's `wallbot export` command names each design: its row of pareto.csv (the front)
    or of designs.csv (any other) in a finished folder; its fields (--set) while the run goes on."""
    rows = np.full(len(folder.designs["design_id"]), -1)
    pareto_csv = Path(folder_path) / "pareto.csv"
    if folder.complete and pareto_csv.exists():
        place = {d: k for k, d in enumerate(folder.designs["design_id"])}
        for k, d in enumerate(_columns(pareto_csv).get("design_id", [])):
            rows[place[d]] = k
    base = Design.baseline().to_dict()
    fields = {f: v for f, v in {**base, **folder.config.fixed}.items() if v != base[f]}
    return {
        "pareto_rows": _encode(rows, "i4"),
        "by_row": folder.complete,
        "fixed_set": [f"{k}={tables.csv_cell(v)}" for k, v in fields.items()],
    }


def _renders(folder: Path) -> dict:
    """design_id -> {type, src} of each `wallbot render` output in <folder>/renders/: embedded as
    a data URI up to EMBED_RENDER_BYTES, else linked beside the page."""
    out = {}
    for path in sorted((folder / RENDERS).glob("*")):
        kind = RENDER_TYPES.get(path.suffix.lower())
        if kind is None or not path.stem.isdigit():
            continue
        if path.stat().st_size <= EMBED_RENDER_BYTES:
            src = f"data:{kind};base64,{base64.b64encode(path.read_bytes()).decode()}"
        else:
            src = f"{RENDERS}/{path.name}"
        out[path.stem] = {"type": kind.split("/")[0], "src": src}
    return out


def _search_figures(folder: Folder) -> dict | None:
    """Plotly figures (JSON) of a search: hypervolume against simulations, and the front of the
    designs simulated by the end of GENERATION_FRONTS generations spread over the search."""
    import plotly.graph_objects as go
    from plotly.colors import sample_colorscale

    if not folder.history or not folder.ends:
        return None
    hist = folder.history
    volume = go.Figure(
        go.Scatter(
            x=hist["simulations"],
            y=hist["hypervolume"],
            mode="lines+markers",
            hovertemplate="%{x} simulations<br>hypervolume %{y:.4g}<extra></extra>",
        )
    )
    volume.update_layout(
        title="Hypervolume of the feasible designs so far",
        xaxis_title="simulations",
        yaxis_title="hypervolume",
        template="plotly_white",
        margin={"l": 60, "r": 20, "t": 40, "b": 50},
    )
    (x_name, x_sense), (y_name, y_sense) = folder.config.objectives.items()
    x_unit, y_unit = unit(x_name), unit(y_name)
    x = _floats(folder.designs[x_name]) * x_unit.factor
    y = _floats(folder.designs[y_name]) * y_unit.factor
    feasible = folder.designs["feasible"] == "True"
    ids = folder.designs["design_id"].astype(int)
    picks = np.unique(np.linspace(0, len(folder.ends) - 1, min(GENERATION_FRONTS, len(folder.ends))).astype(int))
    fronts = go.Figure()
    for g in picks:
        end = folder.ends[g]
        mine = np.flatnonzero(feasible[:end])
        if not mine.size:
            continue
        on = mine[pareto.ranks(np.column_stack([x[mine], y[mine]]), [x_sense == "max", y_sense == "max"]) == 0]
        on = on[np.argsort(x[on])]
        colour = sample_colorscale("Viridis", [g / max(picks[-1], 1)])[0]
        fronts.add_trace(
            go.Scatter(
                x=x[on],
                y=y[on],
                mode="lines+markers",
                line_shape="hv" if x_sense == y_sense else "vh",
                name=f"generation {g} ({end} designs)",
                customdata=ids[on],
                marker={"color": colour},
                line={"color": colour},
                hovertemplate=f"design %{{customdata}}<br>{x_unit.label} %{{x:.4g}}<br>{y_unit.label} %{{y:.4g}}"
                f"<extra>generation {g}</extra>",
            )
        )
    fronts.update_layout(
        title="The front by generation",
        xaxis_title=x_unit.label,
        yaxis_title=y_unit.label,
        template="plotly_white",
        margin={"l": 60, "r": 20, "t": 40, "b": 50},
    )
    return {"history": volume.to_plotly_json(), "generations": fronts.to_plotly_json()}


def render_page(folder_path, folder: Folder) -> str:
    """Returns the explorer's HTML: the page template with plotly.js and the folder's data inlined."""
    try:  # an optional extra: say how to get it
        from plotly.io import json as plotly_json
        from plotly.offline import get_plotlyjs
    except ImportError:
        raise ValueError("the explorer embeds plotly.js: pip install -e '.[explore]'") from None

    data = plotly_json.to_json_plotly(page_data(folder_path, folder))
    page = resources.files("wallbot_mjx.export").joinpath("explorer_page.html").read_text()
    title = html.escape(f"{folder.config.name}: wallbot explorer")
    return (
        page.replace("__TITLE__", title)
        .replace("/*__PLOTLY_JS__*/", get_plotlyjs().replace("</script", "<\\/script"))
        .replace("__DATA_JSON__", data.replace("</", "<\\/"))
    )


def write(folder, study: Study, out=None) -> Path:
    """Writes the folder's explorer (default <folder>/explorer.html); returns its path."""
    folder = Path(folder)
    out = Path(out) if out else folder / EXPLORER_HTML
    files.write_atomic(out, render_page(folder, read(folder, study)))
    return out


class _Handler(SimpleHTTPRequestHandler):
    """The folder's files, and /version: the signature of the explorer now written."""

    version = ""

    def do_GET(self):
        if self.path.split("?")[0] == "/version":
            body = json.dumps({"version": type(self).version}).encode()
            self.send_response(200)
            self.send_header("Content-Type", "application/json")
            self.send_header("Cache-Control", "no-store")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)
        else:
            super().do_GET()

    def log_message(self, *args):  # a request a second while the page polls: keep the terminal quiet
        pass


class Server(NamedTuple):
    """A running `--serve`: its address and the means to stop it."""

    url: str
    stop: threading.Event
    thread: threading.Thread


def serve(folder, study: Study, port: int = 8765, interval_s: float = 2.0) -> Server:
    """Serves the folder on 127.0.0.1 in a background thread, rewriting explorer.html as the run writes more.

    The page polls /version and reloads.

    Args:
        folder: the results folder.
        study: the study's readers of a folder (see Study).
        port: the port (0: any free one).
        interval_s: how often the folder is checked for new results, s.
    """
    folder = Path(folder)
    handler = type("Handler", (_Handler,), {})
    httpd = ThreadingHTTPServer(("127.0.0.1", port), functools.partial(handler, directory=str(folder)))
    stop = threading.Event()

    def watch():
        while not stop.wait(interval_s):
            now = _signature(folder)
            if now != handler.version:
                write(folder, study)
                handler.version = now
        httpd.shutdown()

    handler.version = _signature(folder)
    write(folder, study)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    return Server(f"http://127.0.0.1:{httpd.server_address[1]}/{EXPLORER_HTML}", stop, watcher)
