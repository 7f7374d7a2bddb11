"""A batched design sweep: every design of a sweep file at every inclination (`wallbot sweep`).

The designs are cut into chunks of one shape (the last one padded by repeating a design,
the padding dropped), so one compiled function serves the whole sweep. Each finished
chunk is written to DIR/chunks/ whole or not at all; started again with the same
command, a killed sweep skips the chunks it finished and ends with the same files.
Designs that fail validation are not simulated: their rows carry the reason, as do rows
that went NaN or broke a constraint; the sweep goes on.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from wallbot_mjx.engines import distributed
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.robot.design import Design
from wallbot_mjx.study import files, mission, pareto, plots, sampling, tables
from wallbot_mjx.study.progress import Progress

if TYPE_CHECKING:  # for annotations: a config is read by field, never built here
    from wallbot_mjx.study.config import SweepConfig


class Candidate(NamedTuple):
    """One design of a sweep on its way to the tables: its fields (the validated design's, or the
    sampled point's when it failed validation) and the design, or why there is none."""

    fields: dict
    design: Design | None
    invalid: str | None


def candidate(point: dict, legs: tuple[mission.Leg, ...] = ()) -> Candidate:
    """A sampled point as a design, or why it is none (invalid, or invalid on a mission leg)."""
    try:
        design = Design.from_dict(point)
    except ValueError as err:
        return Candidate(point, None, str(err))
    for leg in legs:
        try:
            leg.design(design)
        except ValueError as err:
            return Candidate(design.to_dict(), None, f"{leg.name}: {err}")
    return Candidate(design.to_dict(), design, None)


def run_sweep(config: SweepConfig, out_dir, evaluate) -> list[dict] | None:
    """Runs (or resumes) this process's chunks of the sweep into out_dir; returns the rows of
    designs.csv, or None while chunks of other hosts (distributed.my_chunks) are missing.

    evaluate is an engine's simulate_batch: (designs, inclinations_deg, RunConfig) ->
    (dict of metric -> (n_designs, n_inclinations) arrays, trace)."""
    started = time.perf_counter()
    candidates = [candidate(p, config.mission) for p in sampling.points(config)]
    out = Path(out_dir)
    _claim(out, config)
    n = len(candidates)
    chunks = [range(i, min(i + config.chunk_size, n)) for i in range(0, n, config.chunk_size)]
    paths = [out / "chunks" / f"chunk_{k:05d}.csv" for k in range(len(chunks))]
    shape = min(config.chunk_size, n)
    resumed = sum(len(ids) for ids, path in zip(chunks, paths) if path.exists())
    bar = Progress(config.name, n, resumed)
    seconds = 0.0
    for k in distributed.my_chunks(len(chunks)):
        if paths[k].exists():
            continue
        tick = time.perf_counter()
        rows = chunk_rows(chunks[k], candidates, config, evaluate, shape)
        seconds += time.perf_counter() - tick
        files.write_atomic(paths[k], tables.to_csv(rows, tables.columns(config)[0]))
        bar.advance(len(chunks[k]))
    bar.close()
    if not all(path.exists() for path in paths):
        return None
    for leftover in (out / "chunks").glob("*.tmp"):  # of writers killed mid-chunk; none is writing now
        leftover.unlink(missing_ok=True)

    text_rows = [row for path in paths for row in tables.read_csv(path)]
    rows = [tables.typed(r) for r in text_rows]
    table = tables.designs(rows, config)
    tables.write_tables(out, text_rows, table, config)
    plots.write_all(out / "plots", rows, table, config)
    computed = n - resumed
    tables.write_manifest(out, config, {
        "wall_s": round(time.perf_counter() - started, 3),
        "simulate_s": round(seconds, 3),
        "engine": getattr(evaluate, "__module__", None) or type(evaluate).__name__,
        "designs": n,
        "designs_computed": computed,
        "designs_resumed": resumed,
        "chunks": len(chunks),
        "chunk_shape": shape,
        "designs_per_s": _per_s(computed, seconds),
        "design_inclinations_per_s": _per_s(computed * len(config.inclinations_deg), seconds),
    })
    return table


def _per_s(count: int, seconds: float) -> float | None:
    return round(count / seconds, 4) if seconds else None


def _claim(out: Path, config: SweepConfig) -> None:
    """Marks out as this config's folder, or refuses one that holds another sweep."""
    stamp = out / "config.json"
    text = json.dumps(config.to_dict() | tables.calibration_stamp(), indent=2) + "\n"
    if not stamp.exists():
        files.write_atomic(stamp, text)
    elif stamp.read_text() != text:
        raise ValueError(f"{out} holds a sweep of another config ({stamp}); remove it or choose --out")


def chunk_rows(ids: range, candidates: list[Candidate], config: SweepConfig, evaluate, shape: int) -> list[dict]:
    """results.csv rows of candidates `ids`: the valid ones simulated in one batch of `shape`."""
    valid = [i for i in ids if candidates[i].design is not None]
    metrics = {}
    if valid:
        batch = [candidates[i].design for i in valid]
        batch += [batch[0]] * (shape - len(batch))
        cfg = RunConfig(duration_s=config.duration_s)
        if config.mission:
            out = mission.simulate(batch, config.mission, cfg, evaluate)
        else:
            out, _ = evaluate(batch, list(config.inclinations_deg), cfg)
        metrics = {i: {m: np.asarray(v)[j] for m, v in out.items()} for j, i in enumerate(valid)}
    rows = [row for i in ids for row in tables.result_rows(
        i, candidates[i].fields, config.inclinations_deg, metrics.get(i), candidates[i].invalid, config.constraints)]
    if config.mission:
        n_legs = len(config.mission)
        for k, row in enumerate(rows):
            _add_leg(row, metrics.get(ids[k // n_legs]), k % n_legs)
    return rows


def _add_leg(row: dict, metrics: dict | None, leg: int) -> None:
    """A mission's results.csv row gets its leg's figures; a leg the design does not get through
    (no advance, or an obstacle not crossed) breaks it."""
    row.update({m: None if metrics is None else metrics[m][leg] for m in mission.LEG_METRICS}, leg=leg)
    if metrics is not None and not np.isfinite(row["leg_time_s"]):
        row.update(feasible=False, reason="; ".join(filter(None, [row["reason"], "does not get through"])))


SUMMARY_ROWS = 10


def summary(table: list[dict], config: SweepConfig) -> str:
    """The best designs as a text table: the front, best first, and the baseline."""
    best = pareto.front(table, config.objectives)[:SUMMARY_ROWS]
    shown = best + [d for d in table if d["design_id"] == 0 and d not in best]
    figures = [*mission.MISSION_METRICS] if config.mission else ["climb_speed_m_s", "mean_power_w", "energy_per_m_j"]
    columns = ["design_id", *figures, "mass_kg", *config.varied]
    over = (f"{len(config.mission)} mission legs" if config.mission
            else f"{config.aggregate} over {', '.join(f'{a:g}' for a in config.inclinations_deg)} deg")
    heading = (f"{len(table)} designs, {sum(d['feasible'] for d in table)} feasible, {len(best)} shown of the "
               f"Pareto front ({over}); the best and the baseline (design 0):")
    rows = [[d[c] for c in columns] + [d["reason"] if not d["feasible"] else ""] for d in shown]
    return heading + "\n" + tables.text_table(columns + ["infeasible because"], rows)
