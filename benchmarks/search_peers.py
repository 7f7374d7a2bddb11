"""Our search against the optimisers designers already use, at equal simulation budgets.

    nice -n 10 python benchmarks/search_peers.py      # 49 searches of 1 000, 15 taken on to 5 000 (~3.5 h, 2-core CPU)
    python benchmarks/search_peers.py --figures-only  # the table and plot from the files

Every method of `wallbot search --method` (es: ours; nsga2 and tpe: Optuna's; tpe-es: TPE, then
es; pymoo-nsga2; cmaes on our scalarisations; sobol: no model) runs on
benchmarks/search_peers.toml for each seed (--seeds) up to the largest of --budgets, one batch of
20 designs a generation, the initial sample (20) counted; then the long runs: --long-methods
(the three best at 1 000) for --long-seeds, taken on to the largest of --long-budgets and read
at each of them (benchmarks/search_gpu.sh runs searches on the GPU host's cores, one a core).
None of the methods is told the budget, so its first b simulations are what a search of budget
b would have run: each run's hypervolume is read at every budget it reached from its
designs.csv. Hypervolume: climb speed (mm/s) up, mean power (W) down, over the feasible
designs; reference zero speed and the largest feasible power of any run (one reference for
every figure).

Then the robust objective on the same problem (seed 0, the default method, the largest of
--budgets): the nominal search's front and the robust search's front, each re-evaluated
nominal and perturbed at the search's angle and 30, 60, 75 deg (study/robust.py).

Kept under --out (default benchmarks/results/search_peers/): runs/<method>/seed_<s>/ (each
search's folder: every evaluation in designs.csv (in git as designs.csv.gz), its front,
history.csv; its generations/, results.csv and plots/ stay out of git),
fronts/<method>_seed<s>_budget<b>.csv, robust/ (both searches, robustness.csv of each front),
figures.json (every hypervolume, the robust comparison), table.md (mean ± std), seeds.md (every
run), hypervolume_vs_budget.png and
robust_fronts.png. A rerun resumes: finished searches are read back.
"""

from __future__ import annotations

import argparse
import dataclasses
import gzip
import json
import time
from pathlib import Path

import numpy as np

from wallbot_mjx import engines
from wallbot_mjx.study import config as sweep_config
from wallbot_mjx.study import files, pareto, robust, search, tables

HERE = Path(__file__).parent
MM = 1e3
# The long runs (--long-budgets): the three best methods at 1 000 simulations, on to 5 000.
LONG_METHODS = ("tpe-es", "es", "pymoo-nsga2")


def run_folder(out: Path, method: str, seed: int) -> Path:
    return out / "runs" / method / f"seed_{seed}"


def keep_designs(folder: Path) -> None:
    """designs.csv as git keeps it, gzipped (a run of 5 000: 3.3 MB, under 1 MB gzipped)."""
    if (folder / "designs.csv").exists():
        text = (folder / "designs.csv").read_bytes()
        files.write_atomic(folder / "designs.csv.gz", gzip.compress(text, mtime=0))


def read_table(folder: Path) -> list[dict]:
    return [tables.typed(r) for r in tables.read_csv(folder / "designs.csv.gz")]


def figures(out: Path, config, runs, budgets) -> dict:
    """Every run's ((method, seed) pairs) hypervolume at every budget it reached, from the runs'
    designs.csv; writes the fronts."""
    runs = {(m, s): read_table(run_folder(out, m, s)) for m, s in runs}
    feasible_power = [d["mean_power_w"] for t in runs.values() for d in t if d["feasible"]]
    reference = (0.0, float(max(feasible_power)))
    volumes = {m: {b: {} for b in budgets} for m, _ in runs}  # method -> budget -> seed -> hypervolume
    for (m, s), table in runs.items():
        for b in (b for b in budgets if b <= len(table)):  # the budgets this run reached
            first = tables.rank([dict(d) for d in table if d["design_id"] < b], config)
            volumes[m][b][s] = MM * pareto.table_hypervolume(first, config.objectives, reference)
            front = pareto.front(first, config.objectives)
            files.write_atomic(
                out / "fronts" / f"{m}_seed{s}_budget{b}.csv", tables.to_csv(front, tables.DESIGN_COLUMNS)
            )
    return {"reference_speed_m_s_power_w": reference, "hypervolume_mm_s_w": volumes}


def means(volumes: dict, budget: int) -> dict:
    """Each method's mean hypervolume over the seeds that reached budget (methods with none left out)."""
    return {m: float(np.mean(list(v[budget].values()))) for m, v in volumes.items() if v[budget]}


def table_text(volumes: dict, budgets) -> str:
    """Mean ± std over the seeds, the best mean in bold, "–" where a method was not run that far."""
    best = {b: max(means(volumes, b).items(), key=lambda item: item[1])[0] for b in budgets}
    head = "| method | " + " | ".join(f"{b} simulations" for b in budgets) + " |"
    lines = [head, "|---|" + "---|" * len(budgets)]
    for m in volumes:
        cells = []
        for b in budgets:
            v = np.asarray(list(volumes[m][b].values()))
            cell = f"{v.mean():.1f} ± {v.std(ddof=1) if len(v) > 1 else 0.0:.1f}" if len(v) else "–"
            cells.append(f"**{cell}**" if m == best[b] else cell)
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def seeds_text(volumes: dict, budgets, seeds) -> str:
    """Every run's hypervolume: a row per method and seed."""
    lines = [
        "| method | seed | " + " | ".join(f"{b} simulations" for b in budgets) + " |",
        "|---|---|" + "---|" * len(budgets),
    ]
    for m in volumes:
        for seed in seeds:
            cells = (f"{volumes[m][b][seed]:.1f}" if seed in volumes[m][b] else "–" for b in budgets)
            lines.append(f"| {m} | {seed} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot(path: Path, volumes: dict, budgets) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for m, by_budget in volumes.items():
        reached = [b for b in budgets if by_budget[b]]
        mean = np.array([np.mean(list(by_budget[b].values())) for b in reached])
        std = np.array([np.std(list(by_budget[b].values()), ddof=1) for b in reached])
        (line,) = ax.plot(reached, mean, marker="o", label=m)
        ax.fill_between(reached, mean - std, mean + std, color=line.get_color(), alpha=0.15)
    ax.set(
        xscale="log",
        xlabel="simulations (initial sample included)",
        ylabel="hypervolume (mm/s · W)",
        title="Search methods at equal budgets (mean ± std over seeds)",
    )
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def robust_comparison(out: Path, config, budget: int, evaluate) -> list[dict]:
    """The default method at `budget`, nominal and robust objective (seed 0), each front re-evaluated."""
    summary = []
    for robust_objective in (False, True):
        folder = out / "robust" / ("robust" if robust_objective else "nominal")
        options = search.SearchOptions(budget=budget, members=4, pairs=2, robust=robust_objective)
        front = search.run_search(config, folder, options, evaluate=evaluate)
        if not robust_objective:
            search.reevaluate(front, config, evaluate, folder)  # the robust search re-evaluates its own
        rows = robust.read_summary(folder)
        if not rows:
            summary.append({"objective": "worst case" if robust_objective else "nominal", "front": 0})
            continue
        summary.append(
            {
                "objective": "worst case" if robust_objective else "nominal",
                "front": len(rows),
                "stays_feasible": sum(r["stays_feasible"] for r in rows),
                "perturbed_feasible": f"{sum(r['perturbed_feasible'] for r in rows):.0f}/"
                f"{sum(r['perturbed_variants'] for r in rows):.0f}",
                **{k: sum(r[k] for r in rows) for k in rows[0] if k.startswith("feasible_at")},
                "fastest_nominal_mm_s": MM * max(r["climb_speed_m_s"] for r in rows),
                "fastest_worst_case_mm_s": MM * max(r["worst_climb_speed_m_s"] for r in rows),
            }
        )
    return summary


def plot_robust_fronts(out: Path) -> None:
    """The nominal search's front, nominal and at its worst case over the tolerances, and the
    robust search's front (worst case): how the front moves."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    nominal, worst = robust.read_summary(out / "robust" / "nominal"), robust.read_summary(out / "robust" / "robust")
    ax.plot(
        [r["mean_power_w"] for r in nominal],
        [MM * r["climb_speed_m_s"] for r in nominal],
        "o",
        color="tab:blue",
        label="nominal search, nominal",
    )
    ax.plot(
        [r["worst_mean_power_w"] for r in nominal],
        [MM * r["worst_climb_speed_m_s"] for r in nominal],
        "x",
        color="tab:blue",
        label="nominal search, worst case over the tolerances",
    )
    ax.plot(
        [r["worst_mean_power_w"] for r in worst],
        [MM * r["worst_climb_speed_m_s"] for r in worst],
        "s",
        color="tab:orange",
        mfc="none",
        label="robust search (worst case)",
    )
    for r in nominal + worst:
        if r["stays_feasible"]:
            ax.plot(r["worst_mean_power_w"], MM * r["worst_climb_speed_m_s"], ".", color="k")
    ax.set(
        xlabel="mean power (W)",
        ylabel="climb speed (mm/s)",
        title="Fronts off the nominal point (black dot: feasible at every angle and corner)",
    )
    ax.legend(fontsize=8)
    fig.savefig(out / "robust_fronts.png", dpi=120, bbox_inches="tight")
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(HERE / "search_peers.toml"))
    parser.add_argument("--methods", nargs="+", default=list(search.METHOD_NAMES), choices=search.METHOD_NAMES)
    parser.add_argument("--seeds", nargs="+", type=int, default=list(range(7)))
    parser.add_argument("--budgets", nargs="+", type=int, default=[60, 140, 260, 500, 1000])
    parser.add_argument(
        "--long-budgets",
        nargs="*",
        type=int,
        default=[2000, 5000],
        help="then the long runs, to the largest of these, read at each (none: no long runs)",
    )
    parser.add_argument("--long-methods", nargs="+", default=list(LONG_METHODS), choices=search.METHOD_NAMES)
    parser.add_argument("--long-seeds", nargs="+", type=int, default=list(range(5)))
    parser.add_argument("--engine", default="auto")
    parser.add_argument("--out", default=str(HERE / "results" / "search_peers"))
    parser.add_argument("--figures-only", action="store_true", help="recompute the figures from the kept runs")
    parser.add_argument("--no-robust", action="store_true", help="skip the robust-objective comparison")
    parser.add_argument(
        "--robust-only",
        action="store_true",
        help="the figures from the kept runs, then the robust-objective comparison",
    )
    args = parser.parse_args()
    config, out, budgets = sweep_config.load(args.config), Path(args.out), sorted(args.budgets)
    evaluate = None if args.figures_only else engines.choose(args.engine)
    runs = {(m, s): budgets[-1] for s in args.seeds for m in args.methods}  # each run's budget
    long_budgets = sorted(b for b in args.long_budgets if b > budgets[-1])
    if long_budgets:
        runs.update({(m, s): long_budgets[-1] for s in args.long_seeds for m in args.long_methods})
        budgets += long_budgets
    if not (args.figures_only or args.robust_only):
        for (m, seed), budget in runs.items():  # a long run takes a shorter run's folder on (run_search)
            tick = time.perf_counter()
            options = search.SearchOptions(method=m, budget=budget, members=4, pairs=2)
            search.run_search(
                dataclasses.replace(config, seed=seed), run_folder(out, m, seed), options, evaluate=evaluate
            )
            print(f"{m} seed {seed} to {budget}: {time.perf_counter() - tick:.1f} s", flush=True)
    for m, seed in runs:
        keep_designs(run_folder(out, m, seed))
    result = figures(out, config, runs, budgets)
    budgets = [b for b in budgets if means(result["hypervolume_mm_s_w"], b)]  # those some run reached
    text = table_text(result["hypervolume_mm_s_w"], budgets)
    plot(out / "hypervolume_vs_budget.png", result["hypervolume_mm_s_w"], budgets)
    before = json.loads((out / "figures.json").read_text()) if (out / "figures.json").exists() else {}
    if not args.no_robust and not args.figures_only:
        result["robust"] = robust_comparison(out, config, sorted(args.budgets)[-1], evaluate)
    else:
        result["robust"] = before.get("robust")
    if (out / "robust" / "robust" / robust.ROBUSTNESS_CSV).exists():
        plot_robust_fronts(out)
    manifests = {f"{m}/seed_{s}": json.loads((run_folder(out, m, s) / "manifest.json").read_text()) for m, s in runs}
    seeds = sorted({s for _, s in runs})
    result.update(
        budgets=budgets,
        seeds=seeds,
        config=args.config,
        simulations={k: v["timings"]["simulations"] for k, v in manifests.items()},
        # the run's last process: a long run's from where its shorter run ended
        wall_s={k: v["timings"]["wall_s"] for k, v in manifests.items()},
    )
    files.write_atomic(out / "figures.json", json.dumps(result, indent=2) + "\n")
    per_seed = seeds_text(result["hypervolume_mm_s_w"], budgets, seeds)
    files.write_atomic(out / "table.md", text)
    files.write_atomic(out / "seeds.md", per_seed)
    print(per_seed)
    print(text)
    for row in result.get("robust") or []:
        print(row)


if __name__ == "__main__":
    main()
