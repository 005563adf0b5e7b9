#!/usr/bin/env bash
# Runs on the GPU machine (see README, Performance): benchmarks and the GPU-sized maps, in order
# of priority within one call. Usage: bash sweeps/gpu.sh OUT_DIR [MAP_SECONDS]
# The map resumes where it stopped when called again on the same (warm) machine.
set -u
out=$1; map_s=${2:-330}
g() { python3 -m gaitlab.cli "$@" 2>&1 | grep -v "import warp\|import mujoco_warp"; }
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv
g info
[ -f "$out/math-gpu.json" ] || g bench math --repeats 20 --out "$out/math-gpu.json"
[ -f "$out/lipm-gpu.json" ] || g bench lipm --batch 4096,16384 --out "$out/lipm-gpu.json"
[ -f "$out/step-gpu.json" ] || timeout 200 python3 -m gaitlab.cli bench step --batch 4096,16384 \
  --out "$out/step-gpu.json" 2>&1 | grep -v "import warp\|import mujoco_warp"
[ "$map_s" -gt 0 ] || exit 0
timeout "$map_s" python3 -m gaitlab.cli sweep sweeps/force-gap.toml --out results/force-gap 2>&1 \
  | tr '\r' '\n' | grep -v "import warp\|import mujoco_warp" | tail -n 8
tar czf "$out/force-gap.tgz" --exclude=chunks results/force-gap
ls results/force-gap/chunks | wc -l
ls -la "$out"
