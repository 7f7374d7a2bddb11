"""wallbot_mjx: design search for a four-legged suction-cup wall-climbing robot in MuJoCo MJX.

Importing the package makes JAX safe on the CPU: XLA's concurrency-optimised CPU
scheduler deadlocks batched MJX rollouts of 64+ variants with jax >= 0.10 (all threads
asleep, no error), so its flag is switched off here, appended to the user's own
XLA_FLAGS, before JAX starts its backend. A user who wants it can set the flag to true.
"""

import os
import sys

_SAFE_CPU_FLAG = "--xla_cpu_enable_concurrency_optimized_scheduler"


def _make_cpu_safe() -> None:
    flags = os.environ.get("XLA_FLAGS", "")
    if _SAFE_CPU_FLAG in flags:
        return
    if "jax" in sys.modules:
        from jax._src import xla_bridge

        if xla_bridge.backends_are_initialized():
            import warnings

            warnings.warn(
                "wallbot_mjx was imported after JAX started its backend, so XLA_FLAGS can no longer "
                f"be changed; set XLA_FLAGS={_SAFE_CPU_FLAG}=false before importing jax or batched "
                "CPU rollouts may deadlock",
                RuntimeWarning,
                stacklevel=3,
            )
            return
    os.environ["XLA_FLAGS"] = f"{flags} {_SAFE_CPU_FLAG}=false".strip()


_make_cpu_safe()


def import_mjx_quietly() -> None:
    """Imports mujoco.mjx, which prints 'Failed to import warp' to stdout when its optional Warp
    backend is absent; that is expected here (the JAX backend is used) and would pollute our
    output. Called where an MJX engine is first imported (engines.get, the bench command), not
    on importing the package: MJX takes seconds to import, and `wallbot --help` none."""
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):
        import mujoco.mjx  # noqa: F401


__version__ = "0.1.0"
# XLA options for the small host-side programs (the spec's numbers, the MuJoCo C engine's fields
# and gait tables, the export's replay fold), which compile for seconds and run for milliseconds:
# measured on the 2-core CPU, the gait table's program compiles in 3.6 s instead of 6.7 s and
# runs in 0.09 s instead of 0.04 s, its numbers the same to float32 rounding.
HOST_COMPILE = {"xla_backend_optimization_level": 0, "xla_llvm_disable_expensive_passes": True}
# The longest run any command simulates, an hour (1.8 M steps): the MuJoCo C engine holds every
# step of a design's runs (~1.2 kB a step, 2.2 GB a run of an hour), and the rates come from whole
# gait cycles, which a shorter run measures as well. Far beyond it a step count overflows int32.
LONGEST_RUN_S = 3600.0
