#!/usr/bin/env bash
# The search benchmarks on the GPU host (the device tool's machine: one GPU, 16 cores), side by side:
#   - a 100 000-simulation es search on the GPU (MJX), benchmarks/search_gpu.toml, on 2 cores;
#   - benchmarks/search_peers.py's searches (every method x SEEDS, default 7..9, SEEDS= none) on the
#     other cores, one search a core, the dearest (tpe, tpe-es) first.
# Each stops at LIMIT seconds and resumes from its generation files (in /tmp/wallbot_search): call
# again until all are done. $OUT (or ./device_out) gets five files, as the device tool returns them:
# gpu.txt (the machine), gpu.log, gpu_progress.txt (seconds, generations done; every 10 s, so a call
# killed at its limit still returns it), peers.log and results.tar.gz (both searches' tables).
# Needs the cp312 wheels of mujoco and mujoco-mjx (.whl) and, for the peers, theirs (.gpu/peers)
# carried; RESUME=results.tar.gz restores an earlier call's folders on a fresh machine.
#   bash benchmarks/search_gpu.sh 520
set -u
limit=${1:-520}
out=${OUT:-device_out}
work=/tmp/wallbot_search
mkdir -p "$out" "$work"
[ -d /tmp/site/mujoco ] || python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir \
    --target /tmp/site .whl/*.whl $(ls .gpu/peers/*.whl 2>/dev/null) || exit 1
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1 JAX_COMPILATION_CACHE_DIR=/tmp/jax_cache
[ -n "${RESUME:-}" ] && [ ! -d $work/peers ] && tar -xzf "$RESUME" -C $work
nvidia-smi --query-gpu=name --format=csv,noheader > "$out/gpu.txt"
lscpu | grep 'Model name' >> "$out/gpu.txt"

start=$(date +%s)
timeout "$limit" taskset -c 0,1 python3 -m wallbot_mjx.cli search benchmarks/search_gpu.toml --engine mjx \
    --method es --budget 100000 --members 32 --pairs 62 --out $work/gpu > "$out/gpu.log" 2>&1 &
gpu=$!
(while kill -0 $gpu 2>/dev/null; do
    echo "$(( $(date +%s) - start )) $(ls $work/gpu/generations 2>/dev/null | wc -l)" >> "$out/gpu_progress.txt"; sleep 10
 done) &

workers=$(( $(nproc) - 2 ))
jobs=()
for m in tpe-es tpe es nsga2 cmaes pymoo-nsga2 sobol; do for s in ${SEEDS-7 8 9}; do jobs+=("$m $s"); done; done
for w in $(seq 0 $((workers - 1))); do
    (for ((k = w; k < ${#jobs[@]}; k += workers)); do
        set -- ${jobs[$k]}
        left=$(( limit - ($(date +%s) - start) ))
        [ $left -gt 5 ] || break
        timeout $left taskset -c $((w + 2)) python3 benchmarks/search_peers.py --methods "$1" --seeds "$2" \
            --engine mujoco_c --no-robust --out $work/peers >> $work/peers_$w.log 2>&1
    done) &
done
wait
cat $work/peers_*.log > "$out/peers.log"
(cd $work && tar -czf "$out/results.tar.gz" --exclude='*/plots' peers \
    $(ls gpu/history.csv gpu/pareto.csv gpu/manifest.json 2>/dev/null))
