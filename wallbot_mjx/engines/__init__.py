"""What runs the robot: one interface (`Engine`), several engines.

An engine is a module whose `simulate_batch` is an `Engine`: it runs every design at every climb
angle (RunConfig: duration, hold, warm-up) and judges each run with the shared metrics fold
(fold.py). `mjx` (MJX's JAX backend: mjx.py, mjx_rollout.py, mjx_model.py) runs on any JAX
device, `mujoco_c` (mujoco_c.py) runs MuJoCo C on every CPU core, `warp` (warp.py) runs MJX's
Warp backend on a CUDA GPU. Engine modules are imported on first use: a CPU user needs neither
MJX's compile nor warp. Every MJX private name the project touches is in mjx_private.py.
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import TYPE_CHECKING, Any, Protocol, Sequence

from wallbot_mjx import import_mjx_quietly

if TYPE_CHECKING:  # for annotations: this module imports no engine until one is chosen
    import numpy as np

    from wallbot_mjx.engines.fold import RunConfig
    from wallbot_mjx.robot.design import Design

ENGINES = {
    "mjx": "wallbot_mjx.engines.mjx",
    "mujoco_c": "wallbot_mjx.engines.mujoco_c",
    "warp": "wallbot_mjx.engines.warp",
}


class Engine(Protocol):
    """simulate_batch of every engine (tests/test_layout.py checks each module's against this).

    Args:
        designs: the designs, n of them (copies allowed: each gets its first copy's row).
        inclinations_deg: the climb angles, k of them.
        cfg: duration, hold, warm-up (fold.RunConfig).
        threads: CPU threads for an engine that steps on the CPU (None: every core this process may use).
        devices: JAX devices for one that runs on them (None: every local device).

    Returns:
        (metrics: name -> numpy array (n, k), trace rows (n, k, rows, ...) or None). An engine
        reads the options that concern it and ignores the others.
    """

    def __call__(
        self,
        designs: Sequence[Design],
        inclinations_deg: Sequence[float],
        cfg: RunConfig = ...,
        *,
        threads: int | None = None,
        devices: Sequence[Any] | None = None,
    ) -> tuple[dict[str, np.ndarray], Any]: ...


def get(name: str) -> Engine:
    """Returns the simulate_batch of engine `name`, importing its module; ValueError if it cannot run here."""
    if name not in ENGINES:
        raise ValueError(f"engine {name!r}: choose one of 'auto', {', '.join(map(repr, ENGINES))}")
    if name != "mujoco_c":
        import_mjx_quietly()
    try:
        module = importlib.import_module(ENGINES[name])
    except ImportError as err:  # an optional backend (warp) that is not installed
        raise ValueError(f"engine {name!r} is not available here: {err}") from None
    return module.simulate_batch


def auto_name() -> str:
    """Returns the engine `auto` picks.

    Warp on a CUDA GPU where warp imports, MJX-JAX on another accelerator, MuJoCo C where JAX runs
    on the CPU (ten times MJX's speed there)."""
    import jax

    backend = jax.default_backend()
    if backend == "cpu":
        return "mujoco_c"
    if backend == "gpu" and warp_installed():
        return "warp"
    return "mjx"


def refuse_obstacles(designs, engine: str) -> None:
    """Raises ValueError if a design has an obstacle: the MJX engines batch one template scene, a flat wall."""
    if any(d.obstacle != "none" for d in designs):
        raise ValueError(
            f"engine {engine!r} runs flat walls only (one template scene for the batch); "
            "run obstacle designs with --engine mujoco_c"
        )


def warp_installed() -> bool:
    """Tells whether warp-lang (the optional `gpu` extra) is importable here."""
    return importlib.util.find_spec("warp") is not None


def choose(name: str = "auto") -> Engine:
    """Returns the simulate_batch of an engine: 'auto' (auto_name) or one of ENGINES."""
    return get(auto_name() if name == "auto" else name)
