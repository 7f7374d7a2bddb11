"""`wallbot sweep sweeps/quick.toml [--out DIR]`: every design of a sweep at every inclination.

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

import numpy as np

from wallbot_mjx import config as sweep_config
from wallbot_mjx import distributed, engine_c, plots, results, sampling
from wallbot_mjx.design import Design
from wallbot_mjx.metrics import METRICS
from wallbot_mjx.progress import Progress
from wallbot_mjx.rollout import RunConfig
from wallbot_mjx.simulate import simulate_batch

SUMMARY_ROWS = 10


def add_arguments(parser) -> None:
    parser.add_argument("config", help="sweep file, e.g. sweeps/quick.toml")
    parser.add_argument("--out", help="results folder (default: results/<name>/); shared by every host")
    parser.add_argument("--processes", type=int, default=1, help="hosts taking part (JAX multi-controller)")
    parser.add_argument("--process-id", type=int, default=0, help="this host's index in [0, processes)")
    parser.add_argument("--coordinator", help="HOST:PORT of process 0, reachable from every host")
    add_engine_argument(parser)


def add_engine_argument(parser) -> None:
    parser.add_argument("--engine", default="auto", choices=("auto", *engine_c.ENGINES),
                        help="auto: MuJoCo C where JAX runs on the CPU (the faster there), MJX on an accelerator")


def main(args) -> int:
    config = sweep_config.load(args.config)
    distributed.initialize(args.coordinator, args.processes, args.process_id)
    out = Path(args.out or Path("results") / config.name)
    table = run(config, out, evaluate=engine_c.choose_engine(args.engine))
    if table is None:
        print(f"this host's chunks are in {out}/chunks/; the tables are written by the run that finishes "
              "the last chunk (or run the command again once every host is done)")
        return 0
    print(summary(table, config))
    print(f"results in {out}/")
    return 0


def run(config: sweep_config.SweepConfig, out_dir, evaluate=simulate_batch) -> list[dict] | None:
    """Runs (or resumes) this process's chunks of the sweep into out_dir; returns the rows of
    designs.csv, or None while chunks of other hosts (distributed.my_chunks) are missing.

    evaluate has simulate_batch's signature: (designs, inclinations_deg, RunConfig) ->
    (dict of metric -> (n_designs, n_inclinations) arrays, trace)."""
    started = time.perf_counter()
    points = sampling.points(config)
    out = Path(out_dir)
    _claim(out, config)
    chunks = [range(i, min(i + config.chunk_size, len(points))) for i in range(0, len(points), config.chunk_size)]
    paths = [out / "chunks" / f"chunk_{k:05d}.csv" for k in range(len(chunks))]
    shape = min(config.chunk_size, len(points))
    resumed = sum(len(ids) for ids, path in zip(chunks, paths) if path.exists())
    bar = Progress(config.name, len(points), resumed)
    mine = distributed.my_chunks(len(chunks))
    simulated_s = _run_chunks(config, points, [(chunks[k], paths[k]) for k in mine], shape, evaluate, bar)
    if not all(path.exists() for path in paths):
        return None
    for leftover in (out / "chunks").glob("*.tmp"):  # of writers killed mid-chunk; none is writing now
        leftover.unlink(missing_ok=True)

    text_rows = [row for path in paths for row in results.read_csv(path)]
    rows = [results.typed(r) for r in text_rows]
    table = results.designs(rows, config)
    results.write_tables(out, text_rows, table)
    plots.write_all(out / "plots", rows, table, config)
    computed = len(points) - resumed
    results.write_manifest(out, config, {
        "wall_s": round(time.perf_counter() - started, 3),
        "simulate_s": round(simulated_s, 3),
        "engine": getattr(evaluate, "__name__", type(evaluate).__name__),
        "designs": len(points),
        "designs_computed": computed,
        "designs_resumed": resumed,
        "chunks": len(chunks),
        "chunk_shape": shape,
        "designs_per_s": _per_s(computed, simulated_s),
        "design_inclinations_per_s": _per_s(computed * len(config.inclinations_deg), simulated_s),
    })
    return table


def _run_chunks(config, points: list[dict], chunks, shape: int, evaluate, bar: Progress) -> float:
    """Computes and writes each (design ids, path) chunk not on disk yet; returns the seconds it took."""
    checked = [validated(p) for p in points]
    seconds = 0.0
    for ids, path in chunks:
        if path.exists():
            continue
        tick = time.perf_counter()
        rows = chunk_rows(ids, points, checked, config, evaluate, shape)
        seconds += time.perf_counter() - tick
        results.write_atomic(path, results.to_csv(rows, results.RESULT_COLUMNS))
        bar.advance(len(ids))
    bar.close()
    return seconds


def _per_s(count: int, seconds: float) -> float | None:
    return round(count / seconds, 4) if seconds else None


def validated(point: dict) -> tuple[Design | None, str | None]:
    try:
        return Design.from_dict(point), None
    except ValueError as err:
        return None, str(err)


def _claim(out: Path, config: sweep_config.SweepConfig) -> None:
    """Marks out as this config's folder, or refuses one that holds another sweep."""
    stamp = out / "config.json"
    text = json.dumps(config.to_dict(), indent=2) + "\n"
    if not stamp.exists():
        results.write_atomic(stamp, text)
    elif stamp.read_text() != text:
        raise ValueError(f"{out} holds a sweep of another config ({stamp}); remove it or choose --out")


def chunk_rows(ids: range, points: list[dict], checked: list, config, evaluate, shape: int) -> list[dict]:
    """results.csv rows of designs `ids`: the valid ones simulated in one batch of `shape`."""
    valid = [i for i in ids if checked[i][0] is not None]
    metrics = {}
    if valid:
        batch = [checked[i][0] for i in valid]
        batch += [batch[0]] * (shape - len(batch))
        out, _ = evaluate(batch, list(config.inclinations_deg), RunConfig(duration_s=config.duration_s))
        metrics = {i: {m: np.asarray(out[m])[j] for m in METRICS} for j, i in enumerate(valid)}
    return [row for i in ids for row in results.result_rows(
        i, points[i], config.inclinations_deg, metrics.get(i), checked[i][1], config.constraints)]


def summary(table: list[dict], config: sweep_config.SweepConfig) -> str:
    """The best designs as a text table: the front, fastest first, and the baseline."""
    best = results.front(table)[:SUMMARY_ROWS]
    shown = best + [d for d in table if d["design_id"] == 0 and d not in best]
    columns = ["design_id", "climb_speed_m_s", "mean_power_w", "energy_per_m_j", "mass_kg", *config.varied]
    lines = [
        f"{len(table)} designs, {sum(d['feasible'] for d in table)} feasible, {len(results.front(table))} on the "
        f"Pareto front ({config.aggregate} over {', '.join(f'{a:g}' for a in config.inclinations_deg)} deg); "
        f"best {len(best)} and the baseline (design 0):",
    ]
    cells = [[_short(d[c]) for c in columns] + [d["reason"] if not d["feasible"] else ""] for d in shown]
    header = columns + ["infeasible because"]
    widths = [max(len(h), *(len(r[j]) for r in cells)) for j, h in enumerate(header)] if cells else []
    lines += ["  ".join(h.rjust(w) for h, w in zip(header, widths))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(row, widths)) for row in cells]
    return "\n".join(lines)


def _short(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, (float, np.floating)):
        return f"{value:.4g}"
    return str(value)
