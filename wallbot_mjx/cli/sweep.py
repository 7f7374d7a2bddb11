"""`wallbot sweep sweeps/quick.toml [--out DIR]`: every design of a sweep at every inclination."""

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


def add_arguments(parser) -> None:
    """Adds the sweep command's arguments (config, --out, multi-host processes, engine, cluster, calibration)."""
    parser.add_argument("config", help="sweep file, e.g. sweeps/quick.toml")
    parser.add_argument("--out", type=folder, help="results folder (default: results/<name>/); shared by every host")
    parser.add_argument("--processes", type=int, default=1, help="hosts taking part (JAX multi-controller)")
    parser.add_argument("--process-id", type=int, default=0, help="this host's index in [0, processes)")
    parser.add_argument("--coordinator", help="HOST:PORT of process 0, reachable from every host")
    add_engine_argument(parser)
    add_cluster_argument(parser)
    add_calibration_argument(parser)


def main(args) -> int:
    """Runs this host's chunks of a sweep, then prints the best designs once all are done; returns the exit status."""
    apply_calibration(args.calibration)
    config = sweep_config.load(args.config)
    if args.cluster and args.processes > 1:
        raise ValueError("--cluster: a Ray cluster spreads the chunks itself; leave out --processes")
    from wallbot_mjx import engines
    from wallbot_mjx.engines import distributed
    from wallbot_mjx.study import cluster
    from wallbot_mjx.study.sweep import run_sweep, summary

    distributed.initialize(args.coordinator, args.processes, args.process_id)
    out = Path(args.out or Path("results") / config.name)
    engine = engine_name(args.engine)
    table = run_sweep(config, out, engines.get(engine), cluster.runner(args.cluster), engine)
    if table is None:
        print(
            f"this host's chunks are in {out}/chunks/; the tables are written by the run that finishes "
            "the last chunk (or run the command again once every host is done)"
        )
        return 0
    print(summary(table, config))
    print(f"results in {out}/")
    return 0
