"""A/B of the clip's sparse branch in one process (thirty-first session).

bench step's controller alone (b) and full rollout step (c), each compiled twice from the same
code: as it is (`batch_cond.when(..., sparse=True)` for the reachable-region clip) and with the
sparse path off (`batch_cond.SPARSE_SHARE` above the batch, so no lane is free for it and the
branch runs dense, as before the thirtieth session). SPARSE_SHARE is read while tracing, so
each variant is traced afresh (`jax.clear_caches`), and the two compiled modules must differ.
Raw MJX (a) beside them; all timed in interleaved rounds. The controls of the two (b) and the
final qpos of the two (c) are compared.

  .venv/bin/python results/bench/sparse-ab.py BATCH STEPS ROUNDS
  (sparse-ab-cpu.txt: 256 400 5 on this CPU.)
"""
import re
import sys
import time

import jax
import numpy as np

from gaitlab import batch_cond, bench_step

batch, n, rounds = (int(a) for a in sys.argv[1:4])
fns = bench_step.functions(bench_step.Config(batch=batch), n)
print("device:", jax.devices()[0].device_kind, "batch", batch, "steps", n, flush=True)


def compile_(name, share):
    """fns[name] compiled with batch_cond.SPARSE_SHARE = share while it is traced."""
    fn, args = fns[name]
    jax.clear_caches()
    default, batch_cond.SPARSE_SHARE = batch_cond.SPARSE_SHARE, share
    try:
        t0 = time.perf_counter()
        compiled = jax.jit(fn.__wrapped__).lower(*args).compile()
    finally:
        batch_cond.SPARSE_SHARE = default
    text = compiled.as_text()
    count = len(re.findall(r"^\s*(?:ROOT\s+)?%?[\w.\-]+\s*=", text, re.M))
    print(f"{name} SPARSE_SHARE={share}: compile {time.perf_counter() - t0:.1f} s, "
          f"{count} instructions", flush=True)
    jax.block_until_ready(compiled(*args))
    return compiled, args, text


dense = batch + 1
comp = {"raw": compile_("raw", batch_cond.SPARSE_SHARE),
        "tick sparse": compile_("tick", batch_cond.SPARSE_SHARE),
        "tick dense": compile_("tick", dense),
        "pipe sparse": compile_("pipe", batch_cond.SPARSE_SHARE),
        "pipe dense": compile_("pipe", dense)}
for part in ("tick", "pipe"):
    assert comp[f"{part} sparse"][2] != comp[f"{part} dense"][2], f"{part}: the same module"
times = {k: [] for k in comp}
for _ in range(rounds):
    for k, (compiled, args, _) in comp.items():
        t0 = time.perf_counter()
        jax.block_until_ready(compiled(*args))
        times[k].append(time.perf_counter() - t0)
median = {k: float(np.median(t)) for k, t in times.items()}
for k, t in times.items():
    print(f"{k:12s} median {median[k]:.3f} s  {batch * n / median[k]:.4g} env-steps/s  "
          f"all {np.round(t, 3)}")
for v in ("sparse", "dense"):
    print(f"{v}: controller share {median['tick ' + v] / median['pipe ' + v]:.4f}, "
          f"(c)/(a) {median['raw'] / median['pipe ' + v]:.4f}")
out = {k: jax.device_get(c(*a)) for k, (c, a, _) in comp.items() if k != "raw"}
print("controls, (b) sparse vs dense, largest difference:",
      float(np.max(np.abs(out["tick sparse"] - out["tick dense"]))))
print("final qpos, (c) sparse vs dense, largest difference:",
      float(np.max(np.abs(out["pipe sparse"][0] - out["pipe dense"][0]))))
