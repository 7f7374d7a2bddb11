"""The search's own time at GPU scale: a generation of 10 000 designs (benchmarks/search_gpu.toml,
`--members 80 --pairs 62`) with a simulator that costs nothing (the tests' fake_evaluate), so
what is timed is the method's ask and tell, the tables, ranks and files of a generation.

    python benchmarks/search_host_cost.py es pymoo-nsga2 --generations 3
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE.parent / "tests"))

from helpers import fake_evaluate
from wallbot_mjx.study import config, search


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("methods", nargs="+", choices=search.METHOD_NAMES)
    parser.add_argument("--generations", type=int, default=3, help="the initial sample included")
    args = parser.parse_args()
    cfg = config.load(HERE / "search_gpu.toml")
    for method in args.methods:
        options = search.SearchOptions(method=method, budget=args.generations * cfg.samples, members=80, pairs=62)
        with tempfile.TemporaryDirectory() as out:
            tick = time.perf_counter()
            search.run_search(cfg, out, options, evaluate=fake_evaluate)
            wall = time.perf_counter() - tick
        print(
            f"{method}: {wall:.1f} s for {args.generations} generations of {options.batch}, "
            f"{wall / args.generations:.1f} s a generation",
            flush=True,
        )


if __name__ == "__main__":
    main()
