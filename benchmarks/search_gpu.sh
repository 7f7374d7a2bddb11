#!/usr/bin/env bash
# The search benchmarks on the GPU host (the device tool's machine: one GPU, 16 cores), side by side:
#   - a 100 000-simulation es search on the GPU (MJX), benchmarks/search_gpu.toml, on core 0;
#   - benchmarks/search_peers.py's searches (METHODS x SEEDS to the largest of BUDGETS; by default
#     every method, seeds 7-9 and the script's budgets; SEEDS= for none) on the other cores, one
#     search a core, in METHODS' order (the default puts the dearest, tpe-es and tpe, first).
# Each stops at LIMIT seconds and resumes from its generation files (in /tmp/wallbot_search): call
# again until all are done. $OUT (or ./device_out) gets six files, as the device tool returns them:
# gpu.txt (the machine), gpu.log, gpu_progress.txt (seconds, generations done; every 10 s, so a call
# killed at its limit still returns it), peers.log, peers.tar.gz and gpu.tar.xz or gpu.tar.gz (the
# searches' folders, to resume from or read). Needs .gpu/b (../shared/gpu/stage-gpu.sh; the
# Warp search also a first call that copied .gpu/a/* to /tmp/w) and, for the peers, their wheels
# (.gpu/peers) carried. RESUME=DIR (carried) restores the
# tarballs in it first, on a fresh machine: an earlier call's, or kept runs' config.json and
# generations/ (as peers/runs/<method>/seed_<s>/) that a larger budget takes further.
#   bash benchmarks/search_gpu.sh 520
#   METHODS="tpe-es es pymoo-nsga2" SEEDS="0 1 2 3 4" BUDGETS="60 140 260 500 1000 5000" \
#       RESUME=.gpu/resume bash benchmarks/search_gpu.sh 520
set -u
limit=${1:-520}
out=${OUT:-device_out}
work=/tmp/wallbot_search
mkdir -p "$out" "$work"
[ -d /tmp/site/mujoco ] || bash .gpu/b/install.sh || exit 1  # the site and warp-lang as stage-gpu.sh staged them
ls .gpu/peers/*.whl >/dev/null 2>&1 && { python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir \
    --target /tmp/site .gpu/peers/*.whl || exit 1; }
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1 JAX_COMPILATION_CACHE_DIR=/tmp/jax_cache
[ -n "${RESUME:-}" ] && [ ! -d $work/peers ] && for t in "$RESUME"/*.tar.*; do tar -xaf "$t" -C $work; done
nvidia-smi --query-gpu=name --format=csv,noheader > "$out/gpu.txt"
lscpu | grep 'Model name' >> "$out/gpu.txt"

start=$(date +%s)
# ENGINE=mjx (MJX-JAX) or warp (the default; needs /tmp/warpsite, as .gpu/b/install.sh leaves it)
engine=${ENGINE:-warp}
gpu_path=$PYTHONPATH; [ "$engine" = warp ] && gpu_path=/tmp/warpsite:$PYTHONPATH
PYTHONPATH=$gpu_path timeout "$limit" taskset -c 0 python3 -m wallbot_mjx.cli search benchmarks/search_gpu.toml --engine "$engine" \
    --method es --budget 100000 --members 80 --pairs 62 --out $work/gpu > "$out/gpu.log" 2>&1 &
gpu=$!
(while kill -0 $gpu 2>/dev/null; do
    echo "$(( $(date +%s) - start )) $(ls $work/gpu/generations 2>/dev/null | wc -l)" >> "$out/gpu_progress.txt"; sleep 10
 done) &

workers=$(( $(nproc) - 1 ))
jobs=()
for m in ${METHODS-tpe-es tpe es nsga2 cmaes pymoo-nsga2 sobol}; do for s in ${SEEDS-7 8 9}; do jobs+=("$m $s"); done; done
for w in $(seq 0 $((workers - 1))); do
    (for ((k = w; k < ${#jobs[@]}; k += workers)); do
        set -- ${jobs[$k]}
        [ -f $work/peers/runs/$1/seed_$2/manifest.json ] && continue  # finished in an earlier call
        left=$(( limit - ($(date +%s) - start) ))
        [ $left -gt 5 ] || break
        # JAX on the CPU: 15 processes each taking most of the GPU's memory would not fit.
        JAX_PLATFORMS=cpu timeout $left taskset -c $((w + 1)) python3 benchmarks/search_peers.py --methods "$1" --seeds "$2" \
            ${BUDGETS:+--budgets $BUDGETS} --long-budgets --engine mujoco_c --no-robust --out $work/peers >> $work/peers_$w.log 2>&1
    done) &
done
wait
cat $work/peers_*.log > "$out/peers.log"
# Under the device tool's 16 MiB a file: no results.csv (designs.csv has its rows); the GPU search's
# 100 000 rows (66 MB) go as its generations while it runs, and as its small tables once finished.
cd $work
tar -czf "$out/peers.tar.gz" --exclude='*/plots' --exclude='*/results.csv' peers
if [ -f gpu/manifest.json ]; then tar -czf "$out/gpu.tar.gz" gpu/config.json gpu/history.csv gpu/pareto.csv gpu/manifest.json
elif [ -d gpu/generations ]; then XZ_OPT='-9 -T0' tar -cJf "$out/gpu.tar.xz" gpu/generations; fi
