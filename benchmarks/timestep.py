"""The timestep knob under the accuracy guard: the guard's 32 designs at 90 deg with the
reference 2 ms physics step and with each longer one, on the CPU.

    python benchmarks/timestep.py --timestep 0.003 0.004 [--out timestep.json]

The step is a module constant (`spec.TIMESTEP_S`) that the model, the gait's sampling
and the friction rows' time constant (`spec.FRICTION_SOLREF`, two steps) read, so each
step runs in a process of its own that sets both before the rollout is imported. A step
k times longer needs 1/k of the physics steps for the same 12 s climb, so its speed-up
is k where MJX's cost per step stays the same (the same program, other numbers).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from wallbot_mjx.engines import benchmark as bench

REFERENCE_S = 0.002
_CHILD = """
import sys
import numpy as np
import wallbot_mjx.robot.spec as spec
spec.TIMESTEP_S = float(sys.argv[1])
spec.FRICTION_SOLREF = (2 * spec.TIMESTEP_S, 1.0)
from wallbot_mjx.engines import benchmark, mjx
np.savez(sys.argv[2], **benchmark.guard_metrics(mjx.template()[0]))
"""


def guard_metrics_at(timestep_s: float, folder: Path) -> dict:
    path = folder / f"metrics_{timestep_s}.npz"
    subprocess.run([sys.executable, "-c", _CHILD, str(timestep_s), str(path)], check=True)
    return dict(np.load(path))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timestep", type=float, nargs="+", default=[0.004])
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        ref = guard_metrics_at(REFERENCE_S, Path(folder))
        for timestep_s in args.timestep:
            row = {
                "engine": "accuracy_guard",
                "timestep_s": timestep_s,
                "reference_s": REFERENCE_S,
                "speedup_at_equal_step_cost": timestep_s / REFERENCE_S,
                **bench.compare_metrics(ref, guard_metrics_at(timestep_s, Path(folder))),
            }
            rows.append(row)
            print(json.dumps(row), flush=True)
    if args.out:
        args.out.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
