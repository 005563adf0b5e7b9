"""A/B of the MJX pipeline step between code trees on one GPU, in one call.

Each tree runs this file as its own process (PYTHONPATH = the tree): all compile `gaitlab bench
step`'s raw, pipeline and controller functions at one batch at once; once all N have compiled
(a compile shares the host that drives the GPU), each times its own in turn (ORDER 0, 1, ...;
a file TURNS-done-K marks K timed), so neither compiles nor other timings overlap a timing.
Writes OUT/ab-NAME.json (env-steps/s of raw MJX, the pipeline and the controller alone; raw
MJX is the same code in every tree, so its spread across trees is the timing noise). Each
tree times its own gaitlab/bench_step.py's workload: copy this tree's into the others so that
all time the same one (its warm-up, window and pushes). Trees before commit 8dc6a0a lack the
two helpers it calls, `mjx_sim.torso_push` and `mjx_sim.freeze_failed` (and trees before the
eleventh session `mjx_sim._STATE_FIELDS`): append them to the tree's mjx_sim.py, which leaves its
own step unchanged.

  for each tree i: (cd TREE_i && PYTHONPATH=$PWD python3 sweeps/ab_step.py NAME_i i N OUT 16384 &)
  (sweeps/gpu.sh's `ab` part does this.)
"""

import json
import os
import sys
import time

import jax

from gaitlab import bench_step

TURNS = "/tmp/ab-turn"


def main(name: str, order: int, n_trees: int, out: str, batch: int,
         n_steps: int = bench_step.N_STEPS, repeats: int = 5):
    fns = bench_step._functions(bench_step.Config(batch=batch), n_steps)
    t0 = time.perf_counter()
    compiled = {k: fns[k][0].lower(*fns[k][1]).compile() for k in ("raw", "pipe", "tick")}
    row = {"variant": name, "batch": batch, "device": jax.devices()[0].device_kind,
           "compile_s": time.perf_counter() - t0}
    open(f"{TURNS}-compiled-{order}", "w").close()
    while not all(os.path.exists(f"{TURNS}-compiled-{k}") for k in range(n_trees)) or (
            order and not os.path.exists(f"{TURNS}-done-{order - 1}")):
        time.sleep(0.5)
    for k, f in compiled.items():
        row[f"{k}_steps_per_s"] = batch * n_steps / bench_step._time(f, fns[k][1], repeats)[0]
    with open(f"{out}/ab-{name}.json", "w") as f:
        json.dump(row, f)
    open(f"{TURNS}-done-{order}", "w").close()
    print(row, flush=True)


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], int(sys.argv[5]))
