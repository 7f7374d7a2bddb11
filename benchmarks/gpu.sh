#!/usr/bin/env bash
# The GPU benchmarks, as run through the `device` tool (one H100, 16 cores, no network).
# Usage there: bash benchmarks/gpu.sh STAGE...   (rows land in $OUT/<stage>.json)
# Stages: scale (batch sizes, MuJoCo C on every core); cache (a second process: compile from
# the persistent cache); big, big4 (65536 designs, reference and 4/4 solver iterations);
# ref (the knob batch, reference settings) and the knobs at that batch: iter4, iter1, ls5,
# pyramidal, unroll2, triton (an XLA flag), cg (the CG solver); profile (a jax.profiler trace
# of the rollout at 8192 and 65536, kernel time by MJX phase), profile_graphs_off (the same at
# 8192 without CUDA graphs, which is what attributes every kernel);
# cpu (MJX on the same host's CPU vs MuJoCo C).
# The Warp stages, after `bash ../shared/gpu/stage-gpu.sh` here and a first call that copied
# .gpu/a/* to /tmp/w (carry .gpu/b; docs/gpu.md gives the calls): warp (joins and installs warp-lang into
# /tmp/warpsite, kept off the path of the CPU stages), engines (MuJoCo C on every core, MJX and
# Warp at 8 k / 32 k / 128 k worlds, solver iterations, bytes per world, compile), dense (Warp
# with the dense Jacobian), agreement (the engine panel, all three), full (sweeps/full.toml end
# to end on Warp), and the stages commented at their lines below; suite_cpu (the default test
# suite with JAX on this host's CPU), or suite_fast (the same over 8 pytest-xdist workers).
# Each stage has its own time limit so that one slow stage leaves the others their time.
set -u
[ -d /tmp/site/mujoco ] || bash .gpu/b/install.sh || exit  # the site and warp-lang as stage-gpu.sh staged them
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1 WALLBOT_JAX_CACHE=/tmp/jaxcache
with_warp="env PYTHONPATH=/tmp/warpsite:/tmp/site:$PWD XLA_FLAGS=--xla_gpu_graph_min_graph_size=1"
OUT=${OUT:-/tmp/out}
KNOB_BATCH=${KNOB_BATCH:-8192}
KNOB_STEPS=${KNOB_STEPS:-200}
# timeout runs programs, not shell functions
bench="python3 -m wallbot_mjx.cli bench --steps 500 --threads $(nproc)"
nvidia-smi -L
for stage in "$@"; do
  echo "== $stage $(date +%T)"
  case $stage in
    scale) timeout 300 $bench --batch 1024 8192 --c-batch 2048 --out "$OUT/scale.json" ;;
    ref) timeout 120 $bench --batch "$KNOB_BATCH" --steps "$KNOB_STEPS" --c-batch 2048 --out "$OUT/ref.json" ;;
    big) timeout 150 $bench --batch 65536 --steps 100 --c-batch 0 --out "$OUT/big.json" ;;
    big4) timeout 120 $bench --batch 65536 --steps 100 --c-batch 0 --iterations 4 --ls-iterations 4 --out "$OUT/big4.json" ;;
    cache) timeout 90 $bench --batch 1024 --c-batch 0 --out "$OUT/cache.json" ;;
    iter4) timeout 150 $bench --batch "$KNOB_BATCH" --steps "$KNOB_STEPS" --c-batch 0 --iterations 4 --ls-iterations 4 --out "$OUT/iter4.json" ;;
    ls5) timeout 150 $bench --batch "$KNOB_BATCH" --steps "$KNOB_STEPS" --c-batch 0 --ls-iterations 5 --out "$OUT/ls5.json" ;;
    iter1) timeout 150 $bench --batch "$KNOB_BATCH" --steps "$KNOB_STEPS" --c-batch 0 --iterations 1 --ls-iterations 1 --out "$OUT/iter1.json" ;;
    pyramidal) timeout 150 $bench --batch "$KNOB_BATCH" --steps "$KNOB_STEPS" --c-batch 0 --cone pyramidal --out "$OUT/pyramidal.json" ;;
    unroll2) timeout 110 $bench --batch "$KNOB_BATCH" --steps "$KNOB_STEPS" --c-batch 0 --unroll 2 --out "$OUT/unroll2.json" ;;
    cg) timeout 150 $bench --batch "$KNOB_BATCH" --steps "$KNOB_STEPS" --c-batch 0 --solver cg --out "$OUT/cg.json" ;;
    profile) timeout 300 python3 benchmarks/mjx_profile.py --batch "$KNOB_BATCH" 65536 --steps 20 --out "$OUT/profile.json" ;;
    # CUDA graphs hide their kernels' names from the trace: off, every kernel is attributed
    profile_graphs_off) XLA_FLAGS="--xla_gpu_enable_command_buffer=" timeout 200 python3 benchmarks/mjx_profile.py \
      --batch "$KNOB_BATCH" --steps 20 --out "$OUT/profile_graphs_off.json" --raw "$OUT" ;;
    triton) XLA_FLAGS="--xla_gpu_triton_gemm_any=true" timeout 150 $bench --batch "$KNOB_BATCH" --steps "$KNOB_STEPS" --c-batch 0 --out "$OUT/triton.json" ;;
    cpu) JAX_PLATFORMS=cpu timeout 150 $bench --batch 256 --steps 200 --c-batch 2048 --out "$OUT/cpu.json" ;;
    warp) [ -d /tmp/warpsite/warp ] || timeout 120 bash .gpu/b/install.sh ;;
    engines) timeout 150 $bench --engine mjx --batch 8192 --steps 200 --c-batch 2048 --out "$OUT/engines_mjx.json"
      timeout 330 $with_warp $bench --engine warp --batch 8192 32768 131072 --steps 200 --c-batch 2048 \
        --out "$OUT/engines_warp.json" ;;
    warp_big) timeout 330 $with_warp $bench --engine warp --batch 32768 131072 --steps 200 --c-batch 2048 \
        --out "$OUT/warp_big.json" ;;
    glue) timeout 300 $with_warp python3 benchmarks/warp_glue.py --batch 32768 131072 --steps 200 \
        --out "$OUT/warp_glue.json" ;;
    dense) timeout 150 $with_warp $bench --engine warp --batch 32768 --steps 200 --c-batch 0 --jacobian dense \
      --out "$OUT/dense.json" ;;
    # solver: warp_solver_options.py's climbs at the engine's settings and at each of $VARIANTS;
    # pace: warp_pace.py, every step's Newton iterations and rows, climb against bench
    solver) timeout ${SOLVER_LIMIT:-330} $with_warp python3 benchmarks/warp_solver_options.py --designs 1170 \
      --variants ${VARIANTS:-jacobian=dense} --out "$OUT/solver.json" ;;
    pace) timeout ${PACE_LIMIT:-200} $with_warp python3 benchmarks/warp_pace.py --designs 1170 \
      --options ${PACE_OPTIONS:-ref} --out "$OUT/pace.json" ;;
    # kernels: warp_kernels.py, every kernel's device time in a chunk-shaped climb; again: the chunk's
    # shape (4096 designs x 7 angles x 16 s) run twice, the second call the climb alone
    kernels) timeout ${KERNELS_LIMIT:-240} $with_warp python3 benchmarks/warp_kernels.py --designs 4096 \
      --duration-s ${KERNELS_S:-1} --out "$OUT/kernels.json" ;;
    again) timeout ${AGAIN_LIMIT:-330} $with_warp python3 benchmarks/warp_solver_options.py --designs 4096 --again \
      --variants --out "$OUT/again.json" ;;
    # kernel_cache: warp_kernel_cache.py's probe, three processes on one kernel cache folder (the
    # first builds, the second loads as Warp has it, the third loads as the engine has it)
    kernel_cache) rm -rf /tmp/warp_kernels_shared
      for flag in "" --warp-streams ""; do timeout ${CACHE_LIMIT:-150} $with_warp python3 benchmarks/warp_kernel_cache.py \
        --cache /tmp/warp_kernels_shared $flag 2>&1 | grep '^{' | tee -a "$OUT/kernel_cache.jsonl"; done ;;
    agreement) timeout 300 $with_warp python3 benchmarks/engine_agreement.py --engines mujoco_c mjx warp \
      --out "$OUT/agreement.json" ;;
    # clear: empty the JAX compile cache and Warp's kernel cache (the next full run is cold); full:
    # the sweep as committed; full_big: as one chunk of 4096 designs (28 672 worlds). Each run's
    # manifest and wall time.
    agreement_cw) timeout 240 $with_warp python3 benchmarks/engine_agreement.py --engines mujoco_c warp \
      --out "$OUT/agreement_warp.json" ;;
    clear) rm -rf /tmp/jaxcache "$(python3 -c 'import platformdirs; print(platformdirs.user_cache_dir("warp", "NVIDIA"))')" ;;
    full|full_big) toml=sweeps/full.toml; runs=$((${runs:-0} + 1)); name=${stage}_$runs
      [ $stage = full_big ] && sed 's/^chunk_size = .*/chunk_size = 4096/' sweeps/full.toml > /tmp/full_big.toml && toml=/tmp/full_big.toml
      t0=$(date +%s%N); timeout ${FULL_LIMIT:-400} $with_warp python3 -m wallbot_mjx.cli sweep $toml --engine warp --out /tmp/$name
      echo "$name wall_ms $(( ($(date +%s%N) - t0) / 1000000 ))" | tee -a "$OUT/full_wall.txt"
      cp /tmp/$name/manifest.json "$OUT/${name}_manifest.json"; gzip -c /tmp/$name/designs.csv > "$OUT/${name}_designs.csv.gz" ;;
    suite_cpu) JAX_PLATFORMS=cpu timeout 560 python3 -m pytest -q -p no:cacheprovider 2>&1 | tee "$OUT/suite_cpu.log" | tail -15 ;;
    # the same suite over 8 processes (pytest-xdist, on the image): a third of the time on 16 cores
    suite_fast) JAX_PLATFORMS=cpu timeout 300 python3 -m pytest -q -p no:cacheprovider -n 8 2>&1 \
      | tee "$OUT/suite_cpu.log" | tail -15 ;;
    *) echo "unknown stage $stage" ;;
  esac
done
echo "== done $(date +%T)"
