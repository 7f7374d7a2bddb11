"""`wallbot search sweeps/quick.toml [--method M] [--budget 264] [--robust]`: a search over a sweep's design space."""

from __future__ import annotations

from pathlib import Path

from wallbot_mjx.cli import (
    add_calibration_argument,
    add_cluster_argument,
    add_engine_argument,
    apply_calibration,
    engine_name,
    folder,
)
from wallbot_mjx.study import config as sweep_config
from wallbot_mjx.study.search import DEFAULT_METHODS, METHOD_NAMES, SearchOptions, run_search


def add_arguments(parser) -> None:
    """Adds the search command's arguments (config, --out, method and its options, --robust, engine, cluster)."""
    parser.add_argument("config", help="sweep file whose design space, climbs and constraints to search")
    parser.add_argument(
        "--out", type=folder, help="results folder (default: results/<name>-search/); resumes the search there"
    )
    defaults = SearchOptions()
    by_budget = ", ".join(f"{name} from {start}" for start, name in DEFAULT_METHODS[1:])
    parser.add_argument(
        "--method",
        choices=METHOD_NAMES,
        help=f"search method (default {DEFAULT_METHODS[0][1]}, {by_budget} designs, each one "
        "simulation or, with --robust, its variants' too: the best at the budgets measured, README)",
    )
    parser.add_argument(
        "--budget", type=int, default=defaults.budget, help="simulations in all, the initial sample's included"
    )
    parser.add_argument(
        "--members",
        type=int,
        default=defaults.members,
        help="es and cmaes: scalarisations of the two objectives searched side by side, their "
        "weights evenly spread; a generation is members x (2 pairs + 1) designs",
    )
    parser.add_argument(
        "--pairs", type=int, default=defaults.pairs, help="es: antithetic perturbation pairs per member and generation"
    )
    parser.add_argument(
        "--sigma", type=float, default=defaults.sigma, help="es: perturbation size in the unit cube of the design space"
    )
    parser.add_argument(
        "--learning-rate",
        dest="learning_rate",
        type=float,
        default=defaults.learning_rate,
        help="es: step size of the update",
    )
    parser.add_argument(
        "--robust",
        action="store_true",
        help="judge each design by its worst case over manufacturing and payload tolerances "
        "(run in the same batch), and re-evaluate the front at unseen angles (robustness.csv)",
    )
    add_engine_argument(parser)
    add_cluster_argument(parser)
    add_calibration_argument(parser)


def main(args) -> int:
    """Runs a search of a sweep file's design space and prints its front's best design; returns the exit status."""
    apply_calibration(args.calibration)
    config = sweep_config.load(args.config)
    from wallbot_mjx import engines
    from wallbot_mjx.study import cluster

    options = SearchOptions(
        args.method, args.budget, args.members, args.pairs, args.sigma, args.learning_rate, args.robust
    )
    out = Path(args.out or Path("results") / f"{config.name}-search")
    engine = engine_name(args.engine)
    front = run_search(
        config, out, options, evaluate=engines.get(engine), runner=cluster.runner(args.cluster), engine=engine
    )
    best = ", ".join(f"{key} {front[0][key]:.4g}" for key in config.objectives) if front else "none feasible"
    print(f"{len(front)} designs on the front; best in {next(iter(config.objectives))}: {best}")
    print(f"results in {out}/")
    return 0
