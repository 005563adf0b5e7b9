#!/usr/bin/env bash
# Runs on the GPU machine (see README, Performance). Usage: bash sweeps/gpu.sh OUT_DIR PART [S [D]]
#   all    when device time is short: the map (S s), the bench, the fidelity pair, all ending
#          within D s (default 570) of the start
#   maps   the force-gap map (at most S seconds, default 400; resumes where it stopped when
#          called again on the same warm machine), then the fidelity pair and its comparison
#   bench  gaitlab bench step over batch sizes, stone counts, Newton iterations and contact caps
# Results go to OUT_DIR as tarballs (results folders) and JSON (benchmarks).
set -u
out=$1; part=$2; map_s=${3:-400}; end_s=${4:-570}
# No rendering here, and the GPU image has no EGL: gaitlab.cli would otherwise set MUJOCO_GL=egl.
export MUJOCO_GL=disable
export JAX_COMPILATION_CACHE_DIR=/tmp/jax-cache JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS=1
g() { python3 -m gaitlab.cli "$@" 2>&1 | tr '\r' '\n' | grep -v "import warp\|import mujoco_warp" \
      | tail -n 12; }
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv
if [ "$part" = all ]; then     # one call: the map (S s), a short bench, the fidelity pair if time is left
  timeout "$map_s" python3 -m gaitlab.cli sweep sweeps/force-gap.toml --out results/force-gap \
    2>&1 | tr '\r' '\n' | grep -v "import warp\|import mujoco_warp" | tail -n 6
  tar czf "$out/force-gap.tgz" results/force-gap   # chunks too: a fresh machine resumes from them
  ls results/force-gap/chunks | wc -l
  # The targets' rows first: the base batch alone, then 8 and 32 stones, uncapped, the batch sweep.
  timeout $((end_s - 10 - SECONDS)) python3 -m gaitlab.cli bench step --batch 16384,4096,32768,1024 \
    --stones 8,32 --iterations 1,2 --caps -1 --repeats 2 --out "$out/step-gpu.json" 2>&1 \
    | grep -v "import warp\|import mujoco_warp"
  left=$((end_s - SECONDS))
  if [ "$left" -gt 60 ]; then
    timeout "$left" bash -c 'python3 -m gaitlab.cli sweep sweeps/fidelity.toml --out results/fidelity \
      && python3 -m gaitlab.cli sweep sweeps/fidelity-reference.toml --out results/fidelity-reference \
      && python3 -m gaitlab.cli plot results/fidelity --compare results/fidelity-reference' 2>&1 \
      | tr '\r' '\n' | grep -v "import warp\|import mujoco_warp" | tail -n 12
    tar czf "$out/fidelity.tgz" --exclude=chunks results/fidelity*
  fi
elif [ "$part" = maps ]; then
  timeout "$map_s" python3 -m gaitlab.cli sweep sweeps/force-gap.toml --out results/force-gap \
    2>&1 | tr '\r' '\n' | grep -v "import warp\|import mujoco_warp" | tail -n 6
  tar czf "$out/force-gap.tgz" results/force-gap   # chunks too: a fresh machine resumes from them
  ls results/force-gap/chunks | wc -l
  g sweep sweeps/fidelity.toml --out results/fidelity
  g sweep sweeps/fidelity-reference.toml --out results/fidelity-reference
  g plot results/fidelity --compare results/fidelity-reference
  python3 - <<'EOF' | tee results/fidelity/contacts.txt
from gaitlab import run_folder
r = run_folder.read_csv("results/fidelity-reference/rollouts.csv")
t, d = r["contact_ticks"].sum(), r["contacts_dropped_at_cap"].sum()
print(f"reference run: {t} penetrating contact-ticks, {d} of them dropped by the caps "
      f"(fraction {d / max(t, 1):.2e})")
EOF
  tar czf "$out/fidelity.tgz" --exclude=chunks results/fidelity results/fidelity-reference
elif [ "$part" = bench ]; then
  g info
  timeout 540 python3 -m gaitlab.cli bench step --stones 8,16,32 --iterations 1,2,8 --caps -1 \
    --out "$out/step-gpu.json" 2>&1 | grep -v "import warp\|import mujoco_warp"
fi
ls -la "$out"
