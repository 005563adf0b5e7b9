#!/usr/bin/env bash
# Runs on the GPU machine (see README, Performance): benchmarks and the GPU-sized maps.
# Usage: bash sweeps/gpu.sh bench|maps OUT_DIR   (sweeps resume if a call is cut short)
set -u
what=$1; out=$2
g() { python3 -m gaitlab.cli "$@" 2>&1 | grep -v "import warp\|import mujoco_warp"; }
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv
g info
case $what in
bench)
  g bench math --repeats 30 --out "$out/math-gpu.json"
  g bench math --batch 16384 --strategy position+region --out "$out/math-gpu-posregion.json"
  g bench lipm --out "$out/lipm-gpu.json"
  timeout 240 python3 -m gaitlab.cli sweep sweeps/force-gap-lipm.toml --out results/force-gap-lipm --quiet
  tar czf "$out/force-gap-lipm.tgz" --exclude=chunks results/force-gap-lipm
  ;;
maps)
  timeout "${MAP_TIMEOUT_S:-420}" python3 -m gaitlab.cli sweep sweeps/force-gap.toml --out results/force-gap --quiet
  tar czf "$out/force-gap.tgz" --exclude=chunks results/force-gap
  timeout 120 python3 -m gaitlab.cli bench step --batch 4096,16384 --stones 16 --out "$out/step-gpu.json"
  ;;
esac
ls -la "$out"
