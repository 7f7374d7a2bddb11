"""A search over a sweep's design space at a budget of simulations (`wallbot search`).

The loop is the same for every method (optimisers.py's init / ask / tell; METHOD_NAMES): the
config's initial sample (design 0, the baseline, then its sampler's draws) is simulated and
told, then one generation at a time the method asks a batch, the batch is simulated as one
(in chunks of the config's chunk_size) and told, until the budget, the initial sample
included, is spent. With `robust`, every design runs nominal and under robust.py's
perturbations in the same batch and is judged by the worst case (each variant counts as a
simulation).

Each generation's rows are written to DIR/generations/ whole or not at all. Started again
with the same command, a killed search replays its method from those files (the methods are
deterministic for the seed, so they ask the same designs again), simulates only what is
missing and ends with the same files. Given a larger budget, it goes on from where it ended to
the files a search of that budget writes. Output as a sweep's (results.csv, designs.csv,
pareto.csv, manifest.json) plus history.csv, plots/convergence.png and, with `robust`,
robust_results.csv (every variant's rows) and robustness.csv (the front off the nominal point).
"""

from __future__ import annotations

import collections
import csv
import dataclasses
import io
import json
import math
import time
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from wallbot_mjx.study import files, pareto, peers, robust, sampling, sweep, tables
from wallbot_mjx.study.config import SweepConfig, check_duration, of_folder
from wallbot_mjx.study.members import ES_LEARNING_RATE, ES_SIGMA, check_numeric_range, cmaes_method, es_method
from wallbot_mjx.study.optimisers import Problem, handover

METHOD_NAMES = ("es", "nsga2", "tpe", "tpe-es", "pymoo-nsga2", "cmaes", "sobol")
# The method `wallbot search` runs unless told otherwise, by budget: (from this budget on, method),
# the best mean hypervolume at every budget benchmarks/search_peers.py measured (README, "Search";
# tests/test_search.py checks it against the benchmark's figures.json).
DEFAULT_METHODS = ((0, "tpe-es"), (2000, "pymoo-nsga2"))
# tpe-es: TPE for the designs where it leads the benchmark (its first 140), then es from the best
# of them, where es climbs on at a constant cost per ask.
TPE_ES_HANDOVER = 140
HISTORY_COLUMNS = ("generation", "simulations", "designs", "feasible", "best_feasible_speed_m_s", "hypervolume")
ROBUST_RESULTS_CSV = "robust_results.csv"


def default_method(designs: int) -> str:
    """Returns the method of DEFAULT_METHODS for a search of `designs` designs.

    The benchmark's budgets chose them, one simulation a design.
    """
    return [name for start, name in DEFAULT_METHODS if designs >= start][-1]


@dataclass(frozen=True)
class SearchOptions:
    method: str | None = None  # None: default_method of the designs the budget buys
    budget: int = 264  # simulations in all, the initial sample's included
    members: int = 4  # es and cmaes: scalarisations, weights evenly spread over (0, 1)
    pairs: int = 4  # es: antithetic perturbation pairs per member and generation
    sigma: float = ES_SIGMA  # es: perturbation size in the unit cube
    learning_rate: float = ES_LEARNING_RATE  # es
    robust: bool = False  # judge each design by its worst case over robust.py's perturbations

    def __post_init__(self):
        for key in ("budget", "members", "pairs"):  # first: the default method reads the budget
            if getattr(self, key) < 1:
                raise ValueError(f"{key}: must be >= 1, got {getattr(self, key)}")
        for key in ("sigma", "learning_rate"):
            if not 0 < getattr(self, key) < math.inf:
                raise ValueError(f"{key}: must be a finite number > 0, got {getattr(self, key)}")
        if self.method is None:
            # frozen: set once, here; robust, each design costs its variants too
            object.__setattr__(self, "method", default_method(self.budget // self.variants))
        if self.method not in METHOD_NAMES:
            raise ValueError(f"method: expected one of {', '.join(METHOD_NAMES)}, got {self.method!r}")

    @property
    def batch(self) -> int:
        """Returns the designs per generation, for every method: the es generation's size.

        So methods compared at one setting see the same batches.
        """
        return self.members * (2 * self.pairs + 1)

    @property
    def variants(self) -> int:
        """Returns the simulations per design: 1, or the nominal design and its perturbed variants."""
        return 1 + (robust.PERTURBED_VARIANTS if self.robust else 0)


def method(options: SearchOptions):
    """Returns the Method of options.method."""
    name = options.method
    if name == "es":
        return es_method(options.members, options.pairs, options.sigma, options.learning_rate)
    if name == "cmaes":
        return cmaes_method(options.members)
    if name in ("nsga2", "tpe"):
        return peers.optuna_method(name)
    if name == "tpe-es":
        return handover(peers.optuna_method("tpe"), method(dataclasses.replace(options, method="es")), TPE_ES_HANDOVER)
    if name == "pymoo-nsga2":
        return peers.pymoo_nsga2_method()
    return peers.sobol_method()


class Evaluator:
    """Simulates one generation's points (and their perturbed variants), or reads them back from
    the generation's file; keeps every result row (CSV text, variant_columns(config))."""

    def __init__(
        self, config: SweepConfig, evaluate, out: Path, options: SearchOptions, runner: sweep.Runner = sweep.run_local
    ):
        self.config, self.evaluate, self.out, self.runner = config, evaluate, out, runner
        self.signs = robust.corner_signs() if options.robust else np.zeros((0, 6))
        self.text_rows: list[dict] = []
        self.designs = 0
        self.simulated = 0  # simulations run now, not read back

    @property
    def simulations(self) -> int:
        """Returns the simulations of the designs so far, their perturbed variants included."""
        return self.designs * (1 + len(self.signs))

    def __call__(self, generation: int, points: list[dict]) -> list[dict]:
        """designs.csv-style rows of `points`, in order."""
        path = self.out / "generations" / f"generation_{generation:05d}.csv"
        if path.exists() and (why := self._damage(path)):
            warnings.warn(f"{path}: {why}; simulating the generation again", sweep.DamagedChunkWarning, stacklevel=2)
            path.unlink()
        if path.exists():
            text = tables.read_csv(path)
            if (stored := self._check(path, text, points)) < len(points):  # a larger budget goes on
                text += evaluate_variants(
                    points[stored:], self.signs, self.config, self.evaluate, self.designs + stored, self.runner
                )
                files.write_atomic(path, tables.to_csv(text, variant_columns(self.config)))
                self.simulated += (len(points) - stored) * (1 + len(self.signs))
        else:
            text = evaluate_variants(points, self.signs, self.config, self.evaluate, self.designs, self.runner)
            files.write_atomic(path, tables.to_csv(text, variant_columns(self.config)))
            self.simulated += len(points) * (1 + len(self.signs))
        self.designs += len(points)
        self.text_rows += text
        return self.table(text)

    def _damage(self, path: Path) -> str | None:
        """Why generation file `path` is not what a search wrote (not a CSV, other columns, a row
        cut short, a cell that is no number, a design without all its variants), or None."""
        columns = variant_columns(self.config)
        try:
            header, *rows = list(csv.reader(io.StringIO(path.read_text(), newline="")))
        except (UnicodeDecodeError, ValueError, csv.Error):
            return "not a CSV file"
        if tuple(header) != columns:
            return "its columns are not this search's"
        if any(len(r) != len(columns) for r in rows):
            return "a row is cut short"
        try:
            typed = [tables.typed(dict(zip(columns, r))) for r in rows]
        except ValueError as err:
            return f"a cell is not a number ({err})"
        variants = collections.Counter(r["design_id"] for r in typed)
        if any(n != len(self.config.inclinations_deg) * (1 + len(self.signs)) for n in variants.values()):
            return "a design lacks some of its rows (cut short?)"
        return None

    def _check(self, path: Path, text: list[dict], points: list[dict]) -> int:
        """How many of points the generation's file holds: all, or the first ones where the
        budget ended inside this generation."""
        first_rows: dict[str, dict] = {}  # each design's first nominal row
        for r in text:
            if r["variant"] == "0":
                first_rows.setdefault(r["design_id"], r)
        stored = [{f: r[f] for f in tables.FIELD_TYPES} for r in first_rows.values()]
        if stored != [sweep_fields(p, self.config.mission) for p in points[: len(stored)]]:
            raise ValueError(
                f"{path}: holds other designs than this search asks (another method, seed or "
                "code?); remove the folder or choose --out"
            )
        return len(stored)

    def table(self, text: list[dict]) -> list[dict]:
        """Returns designs.csv rows of result rows: the nominal ones, or the worst case over the variants."""
        rows = [tables.typed(r) for r in text]
        return worst_case(variant_tables(rows, 1 + len(self.signs), self.config), self.config)


def sweep_fields(point: dict, legs=()) -> dict:
    """Returns a point's design fields as results.csv writes them (the validated design's, where it is valid)."""
    return {f: tables.csv_cell(v) for f, v in sweep.candidate(point, legs).fields.items()}


def run_search(
    config: SweepConfig,
    out_dir,
    options: SearchOptions = SearchOptions(),
    *,
    evaluate,
    runner: sweep.Runner = sweep.run_local,
    engine: str | None = None,
) -> list[dict]:
    """Searches (or resumes a search of) the design space of `config` into out_dir; returns the Pareto front.

    Args:
        config: the sweep file's design space, climbs and constraints.
        out_dir: the results folder; a search there is resumed.
        options: the method and its settings, the budget, --robust.
        evaluate: the engine, an engine's simulate_batch.
        runner: runs each generation's chunks (sweep.run_local, or a cluster.Cluster).
        engine: the engine's name, which the folder keeps (run_sweep's).

    Returns:
        The rows of pareto.csv.
    """
    if options.robust and config.mission:
        raise ValueError("robust: a mission sweep is not searched robustly yet; its legs fix the climb angles")
    if options.method in ("es", "tpe-es"):
        check_numeric_range(config)  # tpe-es would otherwise fail at its handover, mid-search
    started = time.perf_counter()
    check_duration(config)
    out = Path(out_dir)
    _claim(out, config, options, engine)
    evaluator = Evaluator(config, evaluate, out, options, runner)
    initial = sampling.points(config)[: max(1, options.budget // options.variants)]
    problem = Problem(config, initial, evaluator(0, initial), options.batch, config.seed)
    chosen = method(options)
    state = chosen.init(problem)
    sizes = [len(initial)]
    while (room := (options.budget - evaluator.simulations) // options.variants) > 0:
        state, points = chosen.ask(state)
        if not points:  # the method has nothing more to ask
            break
        rows = evaluator(len(sizes), points[:room])
        sizes.append(len(rows))
        if len(rows) < len(points):  # the budget ended inside this generation
            break
        state = chosen.tell(state, rows)

    table = evaluator.table(evaluator.text_rows)
    nominal = [{k: v for k, v in r.items() if k != "variant"} for r in evaluator.text_rows if r["variant"] == "0"]
    tables.write_tables(out, nominal, table, config)
    if options.robust:
        files.write_atomic(out / ROBUST_RESULTS_CSV, tables.to_csv(evaluator.text_rows, variant_columns(config)))
        reevaluate(pareto.front(table, config.objectives), config, evaluate, out, runner)
    history = _history(table, sizes, options.variants, config.objectives)
    files.write_atomic(out / "history.csv", tables.to_csv(history, HISTORY_COLUMNS))
    _plot_history(out / "plots" / "convergence.png", history, options.method)
    tables.write_manifest(
        out,
        config,
        {
            "wall_s": round(time.perf_counter() - started, 3),
            "simulations": evaluator.simulations,
            "simulations_computed": evaluator.simulated,
            "search": asdict(options),
        },
    )
    return pareto.front(table, config.objectives)


def variant_columns(config: SweepConfig) -> tuple[str, ...]:
    """Returns the columns of a search's result rows: results.csv's and the variant (0: the nominal design)."""
    return (*tables.columns(config)[0], "variant")


def variant_tables(rows: list[dict], count: int, config: SweepConfig) -> list[list[dict]]:
    """Splits typed variant_columns(config) rows into designs.csv-style tables, one per variant 0..count-1."""
    return [tables.designs([r for r in rows if r["variant"] == v], config) for v in range(count)]


def worst_case(per_variant: list[list[dict]], config: SweepConfig) -> list[dict]:
    """Returns each design's row over its variants, ranked again.

    The variants are tables of the same designs in the same order; a row has the nominal design's
    fields, every metric at its worst, and is feasible only if every variant is.
    """
    table = []
    for group in zip(*per_variant):
        row = dict(group[0])
        simulated = [d for d in group if tables.is_simulated(d)]
        for metric, worse in tables.WORSE.items():
            values = [d[metric] for d in simulated]
            row[metric] = tables.aggregate(values, worse, "worst") if values and row[metric] is not None else None
        row["feasible"] = all(d["feasible"] for d in group)
        reasons = [r for r in group[0]["reason"].split("; ") if r]
        reasons += sorted({f"{r} (perturbed)" for d in group[1:] for r in d["reason"].split("; ") if r} - set(reasons))
        row["reason"] = "; ".join(reasons)
        table.append(row)
    return tables.rank(table, config)


def evaluate_variants(
    points: list[dict],
    signs: np.ndarray,
    config: SweepConfig,
    evaluate,
    first_id: int = 0,
    runner: sweep.Runner = sweep.run_local,
) -> list[dict]:
    """Simulates every point and its variants at config's angles; returns variant_columns(config) rows (CSV text).

    Args:
        points: the points to simulate (design fields).
        signs: the variants' perturbation signs (variants, 6), robust.corner_signs(); none for nominal only.
        config: the sweep's config (angles, chunk_size, mission).
        evaluate: the engine, an engine's simulate_batch.
        first_id: the first point's design_id; the others are numbered on from it.
        runner: runs the batches of at most config.chunk_size designs (all at once on a cluster).
    """
    count = 1 + len(signs)
    candidates = [sweep.candidate(v, config.mission) for p in points for v in robust.variants(p, signs)]
    shape = min(config.chunk_size, len(candidates))
    jobs = [
        sweep.ChunkJob(ids, {i: candidates[i] for i in ids}, config, shape)
        for ids in (range(start, min(start + shape, len(candidates))) for start in range(0, len(candidates), shape))
    ]
    rows = [r for done in sorted(runner(jobs, evaluate), key=lambda d: d.index) for r in done.rows]
    return [
        {
            **{k: tables.csv_cell(v) for k, v in r.items()},
            "design_id": str(first_id + r["design_id"] // count),
            "variant": str(r["design_id"] % count),
        }
        for r in rows
    ]


def reevaluate(
    front: list[dict], config: SweepConfig, evaluate, out_dir, runner: sweep.Runner = sweep.run_local
) -> list[dict]:
    """Runs every front design nominal and perturbed at the config's angles and the unseen ones.

    Writes robustness_results.csv (every run) and robustness.csv (per design).

    Args:
        front: the front designs (designs.csv rows).
        config: the sweep's config.
        evaluate: the engine, an engine's simulate_batch.
        out_dir: the folder to write the two files in.
        runner: runs the batches (sweep.run_local, or a cluster.Cluster).

    Returns:
        The rows of robustness.csv.
    """
    signs = robust.corner_signs()
    unseen = tuple(a for a in robust.UNSEEN_INCLINATIONS_DEG if a not in config.inclinations_deg)
    wide = dataclasses.replace(config, inclinations_deg=config.inclinations_deg + unseen)
    points = [{f: d[f] for f in tables.FIELD_TYPES} for d in front]
    text = evaluate_variants(points, signs, wide, evaluate, runner=runner) if points else []
    out = Path(out_dir)
    files.write_atomic(out / robust.ROBUSTNESS_RESULTS_CSV, tables.to_csv(text, variant_columns(config)))
    rows = [tables.typed(r) for r in text]
    at_search_angles = [r for r in rows if r["inclination_deg"] in config.inclinations_deg]
    per_variant = variant_tables(at_search_angles, 1 + len(signs), config)
    worst = worst_case(per_variant, config)
    second = list(config.objectives)[1]
    summary = []
    for k, d in enumerate(front):
        mine = [r for r in rows if r["design_id"] == k]
        nominal_at = {r["inclination_deg"]: r for r in mine if r["variant"] == 0}
        summary.append(
            {
                "design_id": d["design_id"],
                "climb_speed_m_s": d["climb_speed_m_s"],
                second: d[second],
                **{f"feasible_at_{a:g}_deg": nominal_at[a]["feasible"] for a in unseen},
                "perturbed_feasible": sum(t[k]["feasible"] for t in per_variant[1:]),
                "perturbed_variants": len(signs),
                "worst_climb_speed_m_s": worst[k]["climb_speed_m_s"],
                f"worst_{second}": worst[k][second],
                "stays_feasible": all(r["feasible"] for r in mine),
                "fails": "; ".join(
                    sorted(
                        {
                            f"{r['reason']} at {r['inclination_deg']:g} deg" + (" (perturbed)" if r["variant"] else "")
                            for r in mine
                            if not r["feasible"]
                        }
                    )
                ),
            }
        )
    columns = tuple(summary[0]) if summary else ("design_id",)
    files.write_atomic(out / robust.ROBUSTNESS_CSV, tables.to_csv(summary, columns))
    return summary


def reevaluate_folder(folder, evaluate) -> list[dict]:
    """Runs reevaluate() on the front of a results folder (its pareto.csv), written into the folder."""
    config = of_folder(folder)
    if config.mission:
        raise ValueError(f"--robust: {folder} is a mission sweep; its legs fix the climb angles the re-runs would vary")
    front = [tables.typed(r) for r in tables.read_csv(Path(folder) / "pareto.csv")]
    return reevaluate(front, config, evaluate, folder)


def _claim(out: Path, config: SweepConfig, options: SearchOptions, engine: str | None) -> None:
    """Marks out as this search's folder, or refuses one that holds another search or a sweep.
    The same search with a larger budget goes on from where it ended (the methods are not told
    the budget, so its first simulations are the same)."""
    stamp = out / "config.json"

    def text(budget: int) -> str:
        search = {**asdict(options), "budget": budget}
        identity = {
            "config": config.to_dict(),
            "search": search,
            **tables.calibration_stamp(),
            **tables.engine_stamp(engine),
        }
        return json.dumps(identity, indent=2) + "\n"

    if stamp.exists():
        try:
            searched = json.loads(stamp.read_text())["search"]
            before = searched["budget"]
        except (ValueError, KeyError, TypeError):  # not a search's stamp
            raise ValueError(f"{out} holds a sweep, not a search ({stamp}); remove it or choose --out") from None
        if searched.get("method") != options.method:  # the default method depends on the budget
            raise ValueError(
                f"{out} holds a search by {searched.get('method')}; give --method {searched.get('method')} "
                f"to go on with it (this budget's default is {options.method}), or choose --out"
            )
        tables.refuse_other_stamp(stamp, text(before), "search")
        if options.budget < before:
            raise ValueError(
                f"{out} holds this search to a budget of {before}; a smaller budget would "
                "not end on the same files: choose --out"
            )
    files.write_atomic(stamp, text(options.budget))


def _history(table: list[dict], sizes: list[int], variants: int, objectives: dict[str, str]) -> list[dict]:
    """Per generation, the search so far: simulations, feasible designs, best feasible speed, and
    the hypervolume of its feasible designs (reference: pareto.reference_point of the whole search)."""
    reference = pareto.reference_point(table, objectives)
    history, end = [], 0
    for generation, size in enumerate(sizes):
        end += size
        so_far = table[:end]
        speeds = [d["climb_speed_m_s"] for d in so_far if d["feasible"]]
        history.append(
            {
                "generation": generation,
                "simulations": end * variants,
                "designs": end,
                "feasible": len(speeds),
                "best_feasible_speed_m_s": max(speeds) if speeds else None,
                "hypervolume": pareto.table_hypervolume(so_far, objectives, reference),
            }
        )
    return history


def _plot_history(path: Path, history: list[dict], name: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    fig, (ax_volume, ax_speed) = plt.subplots(1, 2, figsize=(10, 4))
    simulations = [h["simulations"] for h in history]
    ax_volume.plot(simulations, [h["hypervolume"] for h in history], marker="o")
    ax_volume.set(
        xlabel="simulations", ylabel="hypervolume of the feasible designs so far", title=f"Search convergence ({name})"
    )
    best = [np.nan if h["best_feasible_speed_m_s"] is None else 1e3 * h["best_feasible_speed_m_s"] for h in history]
    ax_speed.plot(simulations, best, marker="o")
    ax_speed.set(xlabel="simulations", ylabel="best feasible climb speed (mm/s)", title="Best feasible design")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
