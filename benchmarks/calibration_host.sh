#!/usr/bin/env bash
# benchmarks/calibration.py's draws fitted one process a core on a larger host (the GPU host's 16
# CPU cores, no GPU used), then joined: 40 draws of 16 s in ~5 minutes there, against ~1.5 hours on
# the 2-core VM. Draw here first (cheap, and the draws are those of a run without --prepare):
#     python benchmarks/calibration.py --duration-s 16 --draws 40 --prepare .prep/d16
# then in one device call carrying .gpu/b/site.tar.xz and .prep (bash ../shared/gpu/stage-gpu.sh):
#     bash benchmarks/calibration_host.sh .gpu/b/site.tar.xz .prep/d16 NAME [calibration.py options]
# $OUT gets NAME.json (the joined draws and summary) and NAME_logs.tgz. DRAWS="0 1 ..." fits only those.
set -uo pipefail
site=${1:?the slim site tarball (.gpu/b/site.tar.xz)} prepared=${2:?the --prepare folder} name=${3:?a name}
shift 3
[ -d /tmp/site/mujoco ] || { mkdir -p /tmp/site && tar -xJf "$site" -C /tmp/site; } || exit 1
export PYTHONPATH=/tmp/site:$PWD JAX_PLATFORMS=cpu PYTHONUNBUFFERED=1
out=${OUT:-/tmp/calibration_host} work=$(mktemp -d)
mkdir -p "$out"
draws=$(python3 -c "import json, sys; print(json.load(open(sys.argv[1]))['draws'])" "$prepared/prepared.json")
export prepared work
# each draw its own process, pinned to a core (the engine runs as many threads as it may use)
echo "${DRAWS:-$(seq 0 $((draws - 1)))}" | tr ' ' '\n' | grep . | xargs -P "$(nproc)" --process-slot-var=SLOT -I{} sh -c \
  'WALLBOT_JAX_CACHE=/tmp/jaxcache$SLOT taskset -c $SLOT python3 benchmarks/calibration.py --from "$prepared" --only {} --out "$work/d_{}.json" "$@" > "$work/d_{}.log" 2>&1; echo "draw {} done $(date -u +%T)"' _ "$@"
python3 benchmarks/calibration.py --merge "$work"/d_*.json --out "$out/$name.json" | tail -n 80
tar -czf "$out/${name}_logs.tgz" -C "$work" .
