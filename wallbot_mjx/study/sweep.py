"""A batched design sweep: every design of a sweep file at every inclination (`wallbot sweep`).

The designs are cut into chunks of one shape (the last one padded by repeating a design,
the padding dropped), so one compiled function serves the whole sweep. Each finished
chunk is written to DIR/chunks/ whole or not at all, after its record (chunk_NNNNN.json: its
rows, its SHA-256, the node that ran it and every node that started it); started again with
the same command, a killed sweep checks the chunks it finished against their records, skips
them and ends with the same files. A chunk file damaged on disk (cut short, edited, other
columns) is simulated again, with a DamagedChunkWarning naming it. Designs that fail
validation are not simulated: their rows carry the reason, as do rows that went NaN or broke
a constraint; the sweep goes on.

The chunks run through a runner (run_local: one after the other in this process; cluster.py's
Cluster: as tasks on a Ray cluster), which hands them back as they finish; this process
writes every file either way, so a folder, its resume and its tables do not depend on where
the chunks ran.
"""

from __future__ import annotations

import collections
import csv
import hashlib
import io
import itertools
import json
import socket
import time
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from wallbot_mjx.engines import distributed
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.robot.design import Design
from wallbot_mjx.study import config as sweep_config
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
    """Validates a sampled point as a design, or says why it is none (invalid, or invalid on a mission leg)."""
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


class ChunkJob(NamedTuple):
    """One batch of a sweep or a search, everything a node needs to simulate it: the candidates
    `ids` (only theirs, by id) in a batch of `shape` designs."""

    ids: range
    candidates: dict[int, Candidate]
    config: SweepConfig
    shape: int

    def rows(self, evaluate) -> list[dict]:
        """Simulates the job's results.csv rows (chunk_rows) with the engine `evaluate`."""
        return chunk_rows(self.ids, self.candidates, self.config, evaluate, self.shape)


class ChunkDone(NamedTuple):
    """A finished job as a runner hands it back: its index among the jobs, its rows, the node that
    ran it to the end, every node that started it (more than one: it was retried) and its seconds."""

    index: int
    rows: list[dict]
    node: str
    attempts: tuple[str, ...]
    seconds: float


Runner = Callable[[list[ChunkJob], Callable], Iterator[ChunkDone]]


def run_local(jobs: list[ChunkJob], evaluate) -> Iterator[ChunkDone]:
    """Runs the jobs one after the other in this process, in order."""
    host = socket.gethostname()
    for k, job in enumerate(jobs):
        tick = time.perf_counter()
        rows = job.rows(evaluate)
        yield ChunkDone(k, rows, host, (host,), time.perf_counter() - tick)


class DamagedChunkWarning(UserWarning):
    """A chunk file that does not match its record or the sweep's shape; it is simulated again."""


def run_sweep(
    config: SweepConfig, out_dir, evaluate, runner: Runner = run_local, engine: str | None = None
) -> list[dict] | None:
    """Runs (or resumes) this process's chunks of the sweep into out_dir.

    Args:
        config: the sweep.
        out_dir: the results folder, shared by every host.
        evaluate: an engine's simulate_batch: (designs, inclinations_deg, RunConfig) ->
            (dict of metric -> (n_designs, n_inclinations) arrays, trace).
        runner: runs the chunks (run_local, or a cluster.Cluster).
        engine: the engine's name (engines.ENGINES), which the folder then keeps: a folder
            begun on one engine resumes on it alone.

    Returns:
        The rows of designs.csv, or None while chunks of other hosts (distributed.my_chunks) are missing.
    """
    started = time.perf_counter()
    sweep_config.check_duration(config)
    candidates = [candidate(p, config.mission) for p in sampling.points(config)]
    out = Path(out_dir)
    _claim(out, config, engine)
    n = len(candidates)
    chunks = [range(i, min(i + config.chunk_size, n)) for i in range(0, n, config.chunk_size)]
    paths = [out / "chunks" / f"chunk_{k:05d}.csv" for k in range(len(chunks))]
    shape = min(config.chunk_size, n)
    damaged = [path.name for ids, path in zip(chunks, paths) if path.exists() and not _trusted(path, ids, config)]
    resumed = sum(len(ids) for ids, path in zip(chunks, paths) if path.exists())
    todo = [k for k in distributed.my_chunks(len(chunks)) if not paths[k].exists()]
    bar = Progress(config.name, n, resumed)
    jobs = [ChunkJob(chunks[k], {i: candidates[i] for i in chunks[k]}, config, shape) for k in todo]
    tick = time.perf_counter()
    for finished, done in enumerate(runner(jobs, evaluate), 1):
        k = todo[done.index]
        text = tables.to_csv(done.rows, tables.columns(config)[0])
        record = ChunkRecord(len(done.rows), _sha256(text.encode()), done.node, done.attempts, round(done.seconds, 3))
        files.write_atomic(record_path(paths[k]), json.dumps(record._asdict()) + "\n")
        files.write_atomic(paths[k], text)
        bar.advance(len(chunks[k]), f"{finished}/{len(jobs)} chunks")
    seconds = time.perf_counter() - tick if jobs else 0.0
    bar.close()
    if not all(path.exists() for path in paths):
        return None
    for leftover in (out / "chunks").glob("*.tmp"):  # of writers killed mid-chunk; none is writing now
        leftover.unlink(missing_ok=True)

    text_rows = [row for path in paths for row in tables.read_csv(path)]
    rows = [tables.typed(r) for r in text_rows]
    table = tables.designs(rows, config)
    tables.write_tables(out, text_rows, table, config)
    plots.write_all(
        out / "plots", [r for r in rows if tables.is_simulated(r)], [d for d in table if tables.is_simulated(d)], config
    )
    computed = n - resumed
    records = [_record(path) for path in paths]
    tables.write_manifest(
        out,
        config,
        {
            "wall_s": round(time.perf_counter() - started, 3),
            "simulate_s": round(seconds, 3),
            "engine": engine or getattr(evaluate, "__module__", None) or type(evaluate).__name__,
            "designs": n,
            "designs_computed": computed,
            "designs_resumed": resumed,
            "chunks": len(chunks),
            "chunk_shape": shape,
            "chunks_damaged": damaged,
            "retries": sum(len(r.attempts) - 1 for r in records if r and r.attempts),
            "chunks_by_node": dict(collections.Counter(r.node for r in records if r and r.node)),
            "designs_per_s": _per_s(computed, seconds),
            "design_inclinations_per_s": _per_s(computed * len(config.inclinations_deg), seconds),
        },
        chunks={path.name: r._asdict() if r else None for path, r in zip(paths, records)},
    )
    return table


class ChunkRecord(NamedTuple):
    """What chunks/chunk_NNNNN.json holds of its chunk file (and manifest.json of every chunk):
    its rows and SHA-256 (what a resume checks), the node that ran it, every node that started
    it and its seconds there (None where unknown: a chunk file found without a record, checked by
    shape and adopted)."""

    rows: int
    sha256: str
    node: str | None = None
    attempts: tuple[str, ...] | None = None
    seconds: float | None = None


def record_path(path: Path) -> Path:
    """Returns the record of chunk file `path`: chunk_NNNNN.json beside chunk_NNNNN.csv."""
    return path.with_suffix(".json")


def _record(path: Path) -> ChunkRecord | None:
    """The record of chunk file `path`, or None where it is missing or unreadable."""
    try:
        data = json.loads(record_path(path).read_text())
        return ChunkRecord(**{**data, "attempts": data["attempts"] and tuple(data["attempts"])})
    except (OSError, ValueError, TypeError, KeyError):
        return None


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _trusted(path: Path, ids: range, config: SweepConfig) -> bool:
    """Whether chunk file `path` of candidates `ids` holds what was written; one that does not is
    removed (it is simulated again) with a DamagedChunkWarning saying why. A chunk without a
    record is checked by shape and given one."""
    why = chunk_damage(path, ids, config)
    if why:
        warnings.warn(f"{path}: {why}; simulating it again", DamagedChunkWarning, stacklevel=2)
        path.unlink(missing_ok=True)
        record_path(path).unlink(missing_ok=True)
        return False
    if _record(path) is None:
        rows = sum(1 for _ in tables.read_csv(path))
        files.write_atomic(
            record_path(path), json.dumps(ChunkRecord(rows, _sha256(path.read_bytes()))._asdict()) + "\n"
        )
    return True


def chunk_damage(path: Path, ids: range, config: SweepConfig) -> str | None:
    """Says why chunk file `path` of candidates `ids` is not what the sweep wrote, or None where it is sound.

    The reasons: its columns, its rows, its design ids, a cell that is no number, or bytes that
    differ from its record's SHA-256.
    """
    data = path.read_bytes()
    record = _record(path)
    if record is not None and record.sha256 == _sha256(data):
        return None
    columns = tables.columns(config)[0]
    try:
        header, *rows = list(csv.reader(io.StringIO(data.decode(), newline="")))
    except (UnicodeDecodeError, ValueError, csv.Error):
        return "not a CSV file"
    if tuple(header) != columns:
        k = next(k for k, (got, due) in enumerate(itertools.zip_longest(header, columns)) if got != due)
        return (
            f"its columns are not this sweep's (column {k + 1} is {(header + [None])[k]!r}, "
            f"where {(columns + (None,))[k]!r} is due)"
        )
    due = len(ids) * len(config.inclinations_deg)
    if len(rows) != due or any(len(r) != len(columns) for r in rows):
        whole = sum(len(r) == len(columns) for r in rows)
        return f"{whole} whole rows of {due} (cut short?)"
    at = columns.index("design_id")
    if [r[at] for r in rows] != [str(i) for i in ids for _ in config.inclinations_deg]:
        return "its design ids are not the chunk's"
    if record is not None:
        return "its bytes differ from its record's SHA-256 (edited?)"
    try:
        for r in rows:
            tables.typed(dict(zip(columns, r)))
    except ValueError as err:
        return f"a cell is not a number ({err})"
    return None


def _per_s(count: int, seconds: float) -> float | None:
    return round(count / seconds, 4) if seconds else None


def _claim(out: Path, config: SweepConfig, engine: str | None) -> None:
    """Marks out as this config's folder on this engine, or refuses one that holds another sweep."""
    stamp = out / "config.json"
    text = json.dumps(config.to_dict() | tables.calibration_stamp() | tables.engine_stamp(engine), indent=2) + "\n"
    if not stamp.exists():
        files.write_atomic(stamp, text)
    else:
        tables.refuse_other_stamp(stamp, text, "sweep")


def chunk_rows(ids: range, candidates: list[Candidate], config: SweepConfig, evaluate, shape: int) -> list[dict]:
    """Returns results.csv rows of candidates `ids`: the valid ones simulated in one batch of `shape`.

    Args:
        ids: the candidates' ids (indices into `candidates`).
        candidates: the sweep's candidates, by id.
        config: the sweep (duration, inclinations, constraints, mission).
        evaluate: an engine's simulate_batch.
        shape: the batch's size in designs, padded with the first valid one.
    """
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
    rows = [
        row
        for i in ids
        for row in tables.result_rows(
            i, candidates[i].fields, config.inclinations_deg, metrics.get(i), candidates[i].invalid, config.constraints
        )
    ]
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
    """Formats the best designs as a text table: the front, best first, and the baseline."""
    best = pareto.front(table, config.objectives)[:SUMMARY_ROWS]
    shown = best + [d for d in table if d["design_id"] == 0 and d not in best]
    figures = (
        [*mission.MISSION_METRICS]
        if config.mission
        else list(dict.fromkeys([*config.objectives, "climb_speed_m_s", "mean_power_w", "energy_per_m_j"]))
    )
    columns = ["design_id", *figures, "mass_kg", *config.varied]
    over = (
        f"{len(config.mission)} mission legs"
        if config.mission
        else f"{config.aggregate} over {', '.join(f'{a:g}' for a in config.inclinations_deg)} deg"
    )
    heading = (
        f"{len(table)} designs, {sum(d['feasible'] for d in table)} feasible, {len(best)} shown of the "
        f"Pareto front ({over}); the best and the baseline (design 0):"
    )
    rows = [[d[c] for c in columns] + [d["reason"] if not d["feasible"] else ""] for d in shown]
    return heading + "\n" + tables.text_table(columns + ["infeasible because"], rows)
