"""Where a batched rollout's time goes: a `jax.profiler` trace of the compiled sweep, each
kernel's time attributed to the MJX phase it belongs to.

    python benchmarks/mjx_profile.py --batch 8192 65536 --steps 20 [--solver cg ...] [--out profile.json]
    python benchmarks/mjx_profile.py --niter --batch 32 --steps 1500   # Newton and line-search counts

The trace is read back with `jax.profiler.ProfileData`; a kernel is attributed through the
`op_name` metadata of its HLO instruction in the optimised program, whose name stack holds
MJX's named scopes (fwd_position, solve, ...) and the primitives (cholesky, ...). Times are
per physics step of the whole batch: the trace covers one call (model build, rollout,
metrics), so the building of the models shows up as its own line. On a GPU, XLA runs loop
bodies as CUDA graphs whose kernels the trace names only by graph: set
XLA_FLAGS=--xla_gpu_enable_command_buffer= to attribute every kernel.
"""

from __future__ import annotations

import argparse
import collections
import gzip
import json
import re
import tempfile
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from wallbot_mjx.engines import benchmark as bench
from wallbot_mjx.engines import mjx_model, mjx_private, mjx_rollout
from wallbot_mjx.engines import mjx as mjx_engine

# Checked in order against a kernel's name stack: the first match names its phase. MJX's
# named scopes stop at fwd_position (collision and the constraint rows are inside it).
PHASES = (
    ("solver: Cholesky", ("/solve/", "cholesky")),
    ("solver: triangular solves", ("/solve/", "triangular_solve")),
    ("solver: line search", ("/solve/while/body/while",)),
    ("solver: Newton iteration (gradient, Hessian)", ("/solve/while",)),
    ("solver: warm start, set-up", ("/solve/",)),
    ("fwd_position (kinematics, inertia, collision, rows)", ("/fwd_position",)),
    ("fwd_velocity", ("/fwd_velocity",)),
    ("fwd_actuation", ("/fwd_actuation",)),
    ("fwd_acceleration", ("/fwd_acceleration",)),
    ("integrator", ("/implicit",)),
    ("gait, IK, suction, metrics (scan body)", ("while/body",)),
    ("model build, initial state, summary", ("",)),
)
UNATTRIBUTED = "ops without a name stack (copies XLA added; CUDA graphs)"
_INSTRUCTION = re.compile(r'^\s*(?:ROOT\s+)?%?([\w.\-]+)\s*=.*?metadata=\{[^}]*op_name="([^"]*)"')
_NAME = re.compile(r"^\s*(?:ROOT\s+)?%?([\w.\-]+)\s*=")
_CALLS = re.compile(r"(?:calls|to_apply)=%?([\w.\-]+)")
_COMPUTATION = re.compile(r"^\s*(?:ENTRY\s+)?%?([\w.\-]+)\s.*\{\s*$")


def op_names(hlo_text: str) -> dict[str, str]:
    """HLO instruction name -> op_name (its JAX name stack), from the optimised HLO text. A
    fusion or call that carries no metadata of its own (XLA's GPU fusions often don't) takes
    the first op_name found inside the computation it calls."""
    found, inside, calls, computation = {}, {}, {}, None
    for line in hlo_text.splitlines():
        header = _COMPUTATION.match(line)
        if header:
            computation = header.group(1)
            continue
        match = _INSTRUCTION.match(line)
        if match:
            found.setdefault(match.group(1), match.group(2))
            inside.setdefault(computation, match.group(2))
        named, called = _NAME.match(line), _CALLS.search(line)
        if named and called:
            calls[named.group(1)] = called.group(1)
    for name, computation in calls.items():
        if name not in found and computation in inside:
            found[name] = inside[computation]
    return found


def phase(op_name: str | None) -> str:
    if op_name is None:
        return UNATTRIBUTED
    for label, needles in PHASES:
        if all(n in op_name for n in needles):
            return label
    return PHASES[-1][0]


def kernel_times(trace_dir: str, module_names: set[str]) -> tuple[list[tuple[str, float]], list[str]]:
    """(hlo_op, seconds) of every XLA op of the traced program -- device kernels where the
    trace has a GPU plane, else the CPU runtime's thunks -- and the trace lines read."""
    path = max(Path(trace_dir).rglob("*.xplane.pb"))
    data = jax.profiler.ProfileData.from_file(str(path))
    planes = [p for p in data.planes if p.name.startswith("/device:GPU")] or list(data.planes)
    events, read = [], []
    for plane in planes:
        lines = list(plane.lines)
        # a GPU plane's kernels are on its stream lines; other lines summarise them again
        streams = [line for line in lines if line.name.startswith("Stream")] or lines
        for line in streams:
            read.append(f"{plane.name} {line.name}")
            for event in line.events:
                stats = dict(event.stats)
                if "hlo_op" in stats:
                    events.append((stats.get("hlo_module", ""), stats["hlo_op"], event.duration_ns * 1e-9))
    if not events:
        raise RuntimeError(f"no XLA op in the trace's lines {read}")
    ours = [(op, s) for module, op, s in events if module in module_names]
    # kept whole where the trace names its modules otherwise (then ops of other programs count too)
    return ours or [(op, s) for _, op, s in events], read


def profile(batch: int, n_steps: int, options: dict, raw_dir: Path | None = None) -> dict:
    cfg, template, params, angles = bench.inputs(batch, n_steps, options)
    compiled = mjx_engine.batched_rollout(cfg).lower(template, params, angles).compile()
    jax.block_until_ready(compiled(template, params, angles))
    names = op_names(compiled.as_text())
    modules = set(re.findall(r"^HloModule ([\w.\-]+)", compiled.as_text(), re.MULTILINE))
    with tempfile.TemporaryDirectory() as trace_dir:
        with jax.profiler.trace(trace_dir):
            start = time.perf_counter()
            jax.block_until_ready(compiled(template, params, angles))
            wall_s = time.perf_counter() - start
        events, lines = kernel_times(trace_dir, modules)
    if raw_dir:
        per_op = collections.defaultdict(lambda: [0.0, 0])
        for hlo_op, seconds in events:
            per_op[hlo_op][0] += seconds
            per_op[hlo_op][1] += 1
        raw_dir.mkdir(parents=True, exist_ok=True)
        (raw_dir / f"ops_{batch}.json").write_text(json.dumps(per_op))
        with gzip.open(raw_dir / f"hlo_{batch}.txt.gz", "wt") as f:
            f.write(compiled.as_text())
    per_phase = collections.defaultdict(float)
    launches = collections.Counter()
    for hlo_op, seconds in events:
        label = phase(names.get(hlo_op))
        per_phase[label] += seconds
        launches[label] += 1
    busy_s = sum(per_phase.values())
    rows = [{"phase": label, "ms_per_step": 1e3 * s / n_steps, "share": s / busy_s,
             "kernels_per_step": launches[label] / n_steps}
            for label, s in sorted(per_phase.items(), key=lambda kv: -kv[1])]
    return {"device": str(jax.devices()[0].device_kind), "batch": batch, "steps": n_steps,
            "options": options, "wall_s": wall_s, "busy_s": busy_s, "kernels": len(events), "trace_lines": lines,
            "phases": rows}


def solver_iterations(batch: int, n_steps: int, options: dict, every: int = 50) -> dict:
    """How many Newton iterations each robot's solve needs, at a state every `every` steps of
    the climb: the fewest k whose result equals the capped solve's (MJX does not return its
    count), and whether doubling the cap still changes it. Under `vmap` the batch's solver
    loop runs until its slowest robot stops, so a batch pays its largest count."""
    # imported after wallbot_mjx, which quiets mjx's note about its absent Warp backend
    from mujoco import mjx

    cfg, template, params, _ = bench.inputs(batch, n_steps, options)
    idx = mjx_engine.template()[1]
    cap = template.opt.iterations
    caps = list(range(1, cap + 1)) + [2 * cap]

    def one(mx, p):
        mx = mjx_rollout.inclined(mx, bench.BENCH_INCLINATION_DEG)

        def chunk(state, steps):
            state, _ = jax.lax.scan(lambda s, i: (mjx_rollout.step(mx, p, idx, cfg, s, i)[0], None), state, steps)
            d = state.data
            for stage in (mjx.fwd_position, mjx.fwd_velocity, mjx.fwd_actuation, mjx.fwd_acceleration):
                d = stage(mx, d)
            return state, jnp.stack([mjx.solve(mx.replace(opt=mx.opt.replace(iterations=k)), d).qacc for k in caps])

        steps = jnp.arange(n_steps - n_steps % every).reshape(-1, every)
        return jax.lax.scan(chunk, mjx_rollout.initial_state(mx, p, idx, cfg), steps)[1]  # (samples, caps, nv)

    qacc = np.asarray(jax.jit(lambda t, p: jax.vmap(one)(mjx_model.model_batch(t, idx, p), p))(template, params))
    # 1e-5 of the largest acceleration: above the float32 noise between two compiled solves
    # (the 10- and 20-iteration solves agreed within it in all 960 states measured), far
    # below what a Newton step changes
    scale = np.abs(qacc[:, :, -2:]).max(axis=(2, 3), keepdims=True) + 1e-6
    same = np.all(np.abs(qacc - qacc[:, :, -2:-1]) <= 1e-5 * scale, axis=3)  # (batch, samples, caps)
    needed = np.array(caps)[np.argmax(same, axis=2)]
    capped = ~same[:, :, -1]
    needed = np.where(capped, 2 * cap, needed)
    return {"batch": batch, "steps": n_steps, "every": every, "options": options, "cap": cap,
            "mean_needed": float(needed.mean()), "robot_states_capped": float(capped.mean()),
            "states_where_some_robot_is_capped": float(capped.any(axis=0).mean()),
            "needed_histogram": {int(k): int(np.sum(needed == k)) for k in caps}}


def line_search_iterations(batch: int, n_steps: int, options: dict) -> dict:
    """How many steps each robot's line searches take. MJX runs them as a scan of
    `ls_iterations` steps (a select under vmap: every robot pays them all); counting swaps
    in a `lax.while_loop` with a step counter -- the same iterates, the loop's condition
    holds the cap -- while this program is traced, and reads the counts back per call."""
    counts = collections.Counter()  # vmap calls the callback robot by robot

    def record(count):
        counts[int(count)] += 1

    def counting_loop(cond_fun, body_fun, init_val, max_iter):
        val, count = jax.lax.while_loop(lambda s: cond_fun(s[0]), lambda s: (body_fun(s[0]), s[1] + 1),
                                        (init_val, jnp.int32(0)))
        jax.debug.callback(record, count)
        return val

    cfg, template, params, angles = bench.inputs(batch, n_steps, options)
    run = mjx_engine.batched_rollout.__wrapped__(cfg)  # a fresh jit (not the cached one): traced anew
    with mjx_private.line_search_loop(counting_loop):
        jax.block_until_ready(run(template, params, angles))
    cap = template.opt.ls_iterations
    return {"batch": batch, "steps": n_steps, "options": options, "ls_cap": cap,
            "mean": sum(k * n for k, n in counts.items()) / sum(counts.values()),
            "searches_at_cap": counts[cap] / sum(counts.values()),
            "histogram": {k: counts[k] for k in range(cap + 1)}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, nargs="+", default=[8192])
    parser.add_argument("--steps", type=int, default=50)
    bench.add_solver_arguments(parser)
    parser.add_argument("--niter", action="store_true",
                        help="count each robot's Newton and line-search iterations instead of tracing")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--raw", type=Path, default=None, help="also keep each op's time and the HLO here")
    args = parser.parse_args()
    options = bench.solver_options(args)
    if args.niter:
        rows = [f(batch, args.steps, options) for batch in args.batch
                for f in (solver_iterations, line_search_iterations)]
        for row in rows:
            print(json.dumps(row))
        if args.out:
            args.out.write_text(json.dumps(rows, indent=2) + "\n")
        return
    results = []
    for batch in args.batch:
        result = profile(batch, args.steps, options, args.raw)
        results.append(result)
        print(f"{result['device']}  batch {batch}  {args.steps} steps  {options or 'reference'}: "
              f"wall {result['wall_s']:.3f} s, kernels busy {result['busy_s']:.3f} s, "
              f"{result['kernels'] / args.steps:.0f} kernels/step")
        for row in result["phases"]:
            print(f"  {row['phase']:<42} {row['ms_per_step']:8.3f} ms/step  {100 * row['share']:5.1f} %"
                  f"  {row['kernels_per_step']:7.1f} kernels/step")
        if args.out:
            args.out.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
