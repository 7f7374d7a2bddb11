#!/usr/bin/env bash
# The closed-loop MuJoCo C engine against open-loop mujoco.rollout on a GPU host's CPU cores (JAX on
# the CPU, no GPU used), at 16, 96, 1 024 and 10 000 designs: the 16-core row of docs/engines.md.
# The host lacks mujoco: stage it here with `bash ../shared/gpu/stage-gpu.sh` (its .gpu/b holds the
# slim site), then in one device call carrying .gpu/b:
#     bash benchmarks/cpu_host.sh .gpu/b/site.tar.xz
# Each bench's rows go to $OUT as it ends (a machine can be taken back mid-call); RUNS overrides
# the designs:steps pairs, REPEATS the engine/open-loop pairs timed of each (medians; default 3).
set -uo pipefail
site=${1:?the slim site tarball (.gpu/b/site.tar.xz)}
[ -d /tmp/site/mujoco ] || { mkdir -p /tmp/site && tar -xJf "$site" -C /tmp/site; } || exit 1
export PYTHONPATH=/tmp/site:$PWD JAX_PLATFORMS=cpu PYTHONUNBUFFERED=1 WALLBOT_JAX_CACHE=/tmp/jaxcache
out=${OUT:-/tmp/cpu_host}
mkdir -p "$out"
nproc
for run in ${RUNS:-16:3000 96:1500 1024:600 10000:200}; do
  designs=${run%%:*} steps=${run##*:}
  python3 -m wallbot_mjx.cli bench --engine mujoco_c --c-batch 0 --batch "$designs" --steps "$steps" --repeats "${REPEATS:-3}" \
    --out "$out/cpu_host_${designs}x${steps}.json" 2>&1 | tee -a "$out/cpu_host.log"
done
