"""A sweep's tables (results/<name>/): rows per design x inclination, per design, the front, the manifest.

results.csv  design_id, inclination_deg, every Design field, every metric, feasible, reason
designs.csv  design_id, every Design field, each metric aggregated over the inclinations
             (config.aggregate; margins, limits and peaks at their worst angle: WORST_ALWAYS),
             feasible, pareto_rank (0 = the front; empty if infeasible), reason
pareto.csv   the rows of designs.csv with pareto_rank 0, fastest first
manifest.json config, seed, package versions, git commit, device, timings

Cells: booleans True/False; numbers in their shortest exact form; empty = not simulated (a
design that failed validation). The tables are a pure function of the chunk files, which
is what makes a resumed sweep end with the files of an uninterrupted one.
"""

from __future__ import annotations

import csv
import gzip
import io
import json
import subprocess
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from wallbot_mjx.engines import fold
from wallbot_mjx.engines.fold import METRICS
from wallbot_mjx.robot import components
from wallbot_mjx.robot.design import FIELD_TYPES, Design
from wallbot_mjx.study import files, mission, pareto
from wallbot_mjx.study.rows import is_simulated  # noqa: F401  (tables.is_simulated for the readers of tables)

if TYPE_CHECKING:  # for annotations: a config is read by field, never built here
    from wallbot_mjx.study.config import Constraints, SweepConfig

# How each metric combines over inclinations. With aggregate = "worst", a metric where
# "higher" is worse takes its maximum and one where "lower" is worse its minimum; "first" is a
# time, the earliest whatever the aggregate; flags are flags whatever the aggregate ("true": set
# if set at any angle, "false": set only if set at every angle, None where none is set or unset);
# None: a property of the design, equal at every angle, averaged.
WORSE = {
    "climb_speed_m_s": "lower",
    "speed_m_s": "lower",
    "lateral_drift_m_s": None,
    "heading_error_deg": None,
    "yaw_rate_deg_s": None,
    "mean_power_w": "higher",
    "servo_power_w": "higher",
    "pump_power_w": "higher",
    "valve_power_w": "higher",
    "electronics_power_w": "higher",
    "energy_per_m_j": "higher",
    "cost_of_transport": "higher",
    "slip_m": "higher",
    "fell": "true",
    "fell_at_s": "first",
    "peeled": "true",
    "min_attached_cups": "lower",
    "peak_torque_ratio": "higher",
    "min_adhesion_margin": "lower",
    "min_shear_margin": "lower",
    "min_pull_off_margin": "lower",
    "rms_torque_ratio": "higher",
    "time_above_continuous_s": "higher",
    "servo_current_peak_a": "higher",
    "servo_current_rms_a": "higher",
    "regulator_peak_ratio": "higher",
    "regulator_continuous_ratio": "higher",
    "battery_current_peak_a": "higher",
    "battery_current_ratio": "higher",
    "endurance_s": "lower",
    "climb_height_per_charge_m": "lower",
    "mass_kg": None,
    "cup_force_n": None,
    "max_payload_kg": "lower",
    "cycle_period_s": None,
    "measured_s": None,
    "reachable": "false",
    "finite": "false",
    "crossed": "false",
    "obstacle_reached_s": "higher",
    "crossing_time_s": "higher",
    "crossing_delay_s": "higher",
}
FLAGS = tuple(m for m, worse in WORSE.items() if worse in ("true", "false"))
# Margins, limits and peaks: over the angles, the worst angle's, whatever the aggregate. A mean of
# minimum margins is a margin no angle has (the baseline's payload would read 1.71 kg where 90 deg
# allows 0.25 kg).
WORST_ALWAYS = (
    "slip_m",
    "min_attached_cups",
    "peak_torque_ratio",
    "min_adhesion_margin",
    "min_shear_margin",
    "min_pull_off_margin",
    "rms_torque_ratio",
    "time_above_continuous_s",
    "servo_current_peak_a",
    "regulator_peak_ratio",
    "regulator_continuous_ratio",
    "battery_current_peak_a",
    "battery_current_ratio",
    "max_payload_kg",
    "crossing_time_s",
    "crossing_delay_s",
)

RESULT_COLUMNS = ("design_id", "inclination_deg", *FIELD_TYPES, *METRICS, "feasible", "reason")
DESIGN_COLUMNS = ("design_id", *FIELD_TYPES, *METRICS, "feasible", "pareto_rank", "reason")


def columns(config: SweepConfig) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Returns the (results.csv, designs.csv) columns: a mission's add each leg's and the mission's figures."""
    if not config.mission:
        return RESULT_COLUMNS, DESIGN_COLUMNS
    at = RESULT_COLUMNS.index("feasible")
    results = RESULT_COLUMNS[:at] + tuple(mission.LEG_METRICS) + RESULT_COLUMNS[at:]
    at = DESIGN_COLUMNS.index("feasible")
    return results, DESIGN_COLUMNS[:at] + tuple(mission.MISSION_METRICS) + DESIGN_COLUMNS[at:]


INVALID = "invalid design: "


def result_rows(
    design_id: int, point: dict, inclinations, metrics: dict | None, invalid: str | None, constraints: Constraints
) -> list[dict]:
    """Returns one design's rows of results.csv, one per inclination, each with its feasibility and reason.

    Args:
        design_id: the design's id.
        point: its design fields (name -> value).
        inclinations: the climb angles, degrees (n_inclinations,).
        metrics: each metric's (n_inclinations,) values, or None for a design that failed validation.
        invalid: the validation's message where metrics is None.
        constraints: what a feasible row keeps.
    """
    rows = []
    for i, angle in enumerate(inclinations):
        row = {"design_id": design_id, "inclination_deg": angle, **point}
        if metrics is None:
            row.update({m: None for m in METRICS}, feasible=False, reason=INVALID + invalid)
        else:
            row.update({m: metrics[m][i] for m in METRICS})
            row["crossed"] = fold.crossed_state(row["crossed"], row["obstacle_reached_s"], point["obstacle"])
            broken = constraints.violations(row)
            row.update(feasible=not broken, reason="; ".join(broken))
        rows.append(row)
    return rows


def typed(row: dict) -> dict:
    """Converts a row read back from CSV (all strings): its cells become numbers, booleans or None."""
    out = {}
    for key, text in row.items():
        if key == "reason":
            out[key] = text
        elif text == "":
            out[key] = None
        elif key in FLAGS or key == "feasible":
            out[key] = text == "True"
        elif FIELD_TYPES.get(key) == "str":
            out[key] = text
        elif FIELD_TYPES.get(key) == "int" or key in ("design_id", "pareto_rank", "leg"):
            out[key] = int(text)
        else:
            out[key] = float(text)
    return out


def designs(rows: list[dict], config: SweepConfig) -> list[dict]:
    """Builds designs.csv from the typed rows of results.csv, with Pareto ranks among feasible designs."""
    by_design: dict[int, list[dict]] = {}
    for row in rows:
        by_design.setdefault(row["design_id"], []).append(row)
    table = [_design(design_id, group, config.aggregate) for design_id, group in by_design.items()]
    if config.mission:
        for d, group in zip(table, by_design.values()):
            simulated = is_simulated(group[0])
            d.update(mission.totals(group) if simulated else dict.fromkeys(mission.MISSION_METRICS))
    return rank(table, config)


def rank(table: list[dict], config: SweepConfig) -> list[dict]:
    """Ranks the table: each feasible design's Pareto rank over config.objectives (None if infeasible)."""
    for d in table:
        d["pareto_rank"] = None
    feasible = [d for d in table if d["feasible"]]
    if feasible:
        values = np.array([[d[k] for k in config.objectives] for d in feasible])
        for d, level in zip(feasible, pareto.ranks(values, [s == "max" for s in config.objectives.values()])):
            d["pareto_rank"] = int(level)
    return table


def _design(design_id: int, rows: list[dict], how: str) -> dict:
    out = {"design_id": design_id, **{f: rows[0][f] for f in FIELD_TYPES}}
    simulated = is_simulated(rows[0])
    for metric, worse in WORSE.items():
        values = [r[metric] for r in rows]
        out[metric] = aggregate(values, worse, "worst" if metric in WORST_ALWAYS else how) if simulated else None
    out["feasible"] = all(r["feasible"] for r in rows)
    out["pareto_rank"] = None
    out["reason"] = _reason(rows) if simulated else rows[0]["reason"]
    return out


def aggregate(values: list, worse: str | None, how: str):
    """Combines one metric's values as WORSE[metric] (`worse`) and the aggregate `how` say."""
    if worse in ("true", "false"):
        known = [v for v in values if v is not None]  # None: `crossed` where the obstacle was not reached
        return (any(known) if worse == "true" else all(known)) if known else None
    if worse == "first":
        return np.float32(np.min(values))
    if how == "worst" and worse is not None:
        return np.float32(np.max(values) if worse == "higher" else np.min(values))
    return np.float32(np.mean(values))


def _reason(rows: list[dict]) -> str:
    """'fell at 45, 90 deg; adhesion margin at 90 deg' from the rows' broken constraints (a
    mission's: 'stalled on legs 0, 2')."""
    where: dict[str, list[str]] = {}
    for row in rows:
        for broken in filter(None, row["reason"].split("; ")):
            where.setdefault(broken, []).append(f"{row['leg']}" if "leg" in row else f"{row['inclination_deg']:g}")
    on = ("on legs {}" if "leg" in rows[0] else "at {} deg").format
    return "; ".join(f"{broken} {on(', '.join(w))}" for broken, w in where.items())


def to_csv(rows: list[dict], columns) -> str:
    """Writes rows as CSV text with a header of `columns`, each cell csv_cell's."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    writer.writerows([csv_cell(row[c]) for c in columns] for row in rows)
    return buffer.getvalue()


def read_csv(path) -> list[dict]:
    """Reads the rows of a CSV file, or of a gzipped one (name ending .gz).

    A row with more or fewer cells than the header (a line cut short by a logger stopped mid-write)
    is a ValueError naming its line."""
    with (gzip.open if str(path).endswith(".gz") else open)(path, "rt", newline="") as f:
        reader, rows = csv.DictReader(f), []
        for row in reader:
            if None in row or None in row.values():  # DictReader's key of extra cells, value of missing ones
                cells = sum(v is not None for k, v in row.items() if k is not None) + len(row.get(None, ()))
                header = len(reader.fieldnames)
                raise ValueError(f"{path}: line {reader.line_num} has {cells} cells, the header {header}")
            rows.append(row)
    return rows


def csv_cell(value) -> str:
    """Formats a CSV cell: exact, so that a table read back gives the values written."""
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    return str(value)  # shortest exact form of Python and numpy numbers alike


def display(value) -> str:
    """Formats a cell for a person (terminal tables, Markdown reports): 4 significant digits.

    "–" for no value (not simulated, undefined after a fall: None or NaN; infinite, as metrics.json
    writes it).
    """
    if value is None or (isinstance(value, (float, np.floating)) and not np.isfinite(value)):
        return "–"
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return f"{value:.4g}"
    return str(value)


def text_table(header: list[str], rows: list[list]) -> str:
    """Lays out display() cells in right-aligned columns, for the terminal."""
    cells = [[display(c) for c in row] for row in rows]
    widths = [max([len(h)] + [len(r[j]) for r in cells]) for j, h in enumerate(header)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(header, widths))]
    return "\n".join(lines + ["  ".join(c.rjust(w) for c, w in zip(row, widths)) for row in cells])


def design_from_row(row: dict) -> Design:
    """Builds a design from a CSV row of a results folder (extra columns are metrics, ignored)."""
    return Design.from_dict({k: v for k, v in row.items() if k in FIELD_TYPES})


def write_tables(out: Path, result_text_rows: list[dict], table: list[dict], config: SweepConfig) -> None:
    """Writes results.csv (rows as read from the chunks), designs.csv and pareto.csv.

    Args:
        out: the results folder.
        result_text_rows: results.csv's rows as read from the chunks (CSV text).
        table: designs.csv's rows (typed, ranked).
        config: the sweep (its columns and objectives).
    """
    results, design_columns = columns(config)
    files.write_atomic(out / "results.csv", to_csv(result_text_rows, results))
    files.write_atomic(out / "designs.csv", to_csv(table, design_columns))
    files.write_atomic(out / "pareto.csv", to_csv(pareto.front(table, config.objectives), design_columns))


PACKAGES = ("wallbot_mjx", "jax", "jaxlib", "mujoco", "mujoco-mjx", "numpy", "scipy", "matplotlib")


def write_manifest(out: Path, config: SweepConfig, timings: dict, **sections) -> None:
    """Writes manifest.json: what made the folder (config, versions, commit, device) and its timings.

    Args:
        out: the results folder.
        config: the sweep.
        timings: the run's timings and counts (wall_s, the engine, designs or simulations computed).
        **sections: further manifest entries (a sweep's: every chunk's record).
    """
    import jax

    device = jax.devices()[0]
    manifest = {
        "config": config.to_dict(),
        "seed": config.seed,
        "packages": {name: _version(name) for name in PACKAGES},
        "git_commit": _git_commit(),
        "device": f"{device.platform}: {device.device_kind} (x{jax.device_count()})",
        "timings": timings,
        **sections,
        **calibration_stamp(),
    }
    files.write_atomic(out / "manifest.json", json.dumps(manifest, indent=2) + "\n")


def engine_stamp(engine: str | None) -> dict:
    """Returns {"engine": engine} (a name of engines.ENGINES) where the command named one, else {}:
    a results folder's config.json carries it, so that no folder mixes rows of two engines."""
    return {"engine": engine} if engine else {}


def refuse_other_stamp(stamp: Path, text: str, what: str) -> None:
    """Raises a one-line ValueError where the results folder's config.json `stamp` is not `text`,
    naming the engine where that alone differs."""
    before = stamp.read_text()
    if before == text:
        return
    try:
        old, new = json.loads(before), json.loads(text)
    except ValueError:
        old, new = None, {}
    if isinstance(old, dict) and old.get("engine") != new.get("engine"):
        if {k: v for k, v in old.items() if k != "engine"} == {k: v for k, v in new.items() if k != "engine"}:
            raise ValueError(
                f"{stamp.parent} holds this {what} run on {old.get('engine')}: resume it on that engine "
                f"(--engine), or choose --out for one on {new.get('engine')}"
            )
    raise ValueError(f"{stamp.parent} holds a {what} of another config ({stamp}); remove it or choose --out")


def calibration_stamp() -> dict:
    """Returns {"calibration": the overlays over the data file (components.overlay_record)} where any is applied.

    Else {}: a results folder's manifest and config.json carry it, so a run on calibrated numbers
    never resumes, or is resumed by, one on others.
    """
    record = components.overlay_record()
    return {"calibration": record} if record else {}


def _version(name: str) -> str | None:
    """The installed version of a package; None where it runs from a source tree (PYTHONPATH), not
    installed: the manifest must not cost a finished sweep its tables."""
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def _git_commit() -> str | None:
    """HEAD of the package's checkout, '+dirty' if it has changes; None outside git."""

    def git(*args) -> str:
        command = ["git", "-C", str(Path(__file__).parent), *args]
        return subprocess.run(command, capture_output=True, text=True, check=True).stdout.strip()

    try:
        return git("rev-parse", "HEAD") + ("+dirty" if git("status", "--porcelain") else "")
    except (OSError, subprocess.CalledProcessError):
        return None
