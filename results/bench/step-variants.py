"""bench step's functions for several variants of the code or configuration, in one process,
timed in interleaved rounds (thirty-first session).

  .venv/bin/python results/bench/step-variants.py BATCH STEPS ROUNDS VARIANT...

VARIANT: `sparse`, the code as it is (the reachable-region clip's `batch_cond.when(...,
sparse=True)`); `dense`, the same with the sparse path off (`batch_cond.SPARSE_SHARE` above
the batch while tracing, so no lane is free for it: the branch as before the thirtieth
session); `map`, the code as it is with the force-gap map's controller
(`bench_step.base_from_spec("sweeps/force-gap.toml")`: its lift-off hold, reach limit, vertical
landing and swing-pelvis feedback; the default bench runs ControllerParams' defaults). Each variant's
controller alone (b) and full rollout step (c) are compiled and timed, and raw MJX (a) once per
configuration (`dense` shares `sparse`'s: same trajectory). SPARSE_SHARE is read while
tracing, so each compile traces afresh (`jax.clear_caches`); variants of one configuration
must compile to different modules, and their controls and final qpos are compared.

sparse-ab-cpu.txt: `256 400 5 sparse dense` on this CPU (run as sparse-ab.py, this file's
first version, which timed those two alone); step-variants-cpu.txt: `256 400 5 sparse map`.
"""
import re
import sys
import time

import jax
import numpy as np

from gaitlab import batch_cond, bench_step


def variants(batch):
    """{name: (Config, SPARSE_SHARE while tracing)}."""
    base = bench_step.Config(batch=batch)
    return {"sparse": (base, batch_cond.SPARSE_SHARE), "dense": (base, batch + 1),
            "map": (bench_step.Config(batch=batch,
                                      **bench_step.base_from_spec("sweeps/force-gap.toml")),
                    batch_cond.SPARSE_SHARE)}


def compile_(label, fn, args, share):
    """fn compiled with batch_cond.SPARSE_SHARE = share while it is traced; (compiled, args,
    module text)."""
    jax.clear_caches()
    default, batch_cond.SPARSE_SHARE = batch_cond.SPARSE_SHARE, share
    try:
        t0 = time.perf_counter()
        compiled = jax.jit(fn.__wrapped__).lower(*args).compile()
    finally:
        batch_cond.SPARSE_SHARE = default
    text = compiled.as_text()
    count = len(re.findall(r"^\s*(?:ROOT\s+)?%?[\w.\-]+\s*=", text, re.M))
    print(f"{label} (SPARSE_SHARE {share}): compile {time.perf_counter() - t0:.1f} s, "
          f"{count} instructions", flush=True)
    jax.block_until_ready(compiled(*args))
    return compiled, args, text


def main(batch, n, rounds, names):
    known = variants(batch)
    unknown = [k for k in names if k not in known] or ([] if names else ["(none given)"])
    if unknown:
        raise SystemExit(f"variants: unknown {', '.join(unknown)}; expected some of "
                         f"{', '.join(known)}")
    chosen = {k: known[k] for k in names}
    print("device:", jax.devices()[0].device_kind, "batch", batch, "steps", n, flush=True)
    fns, comp = {}, {}
    for name, (cfg, share) in chosen.items():
        if cfg not in fns:
            fns[cfg] = bench_step.functions(cfg, n)
            comp[f"raw {name}"] = compile_(f"raw {name}", *fns[cfg]["raw"], share)
        for part in ("tick", "pipe"):
            comp[f"{part} {name}"] = compile_(f"{part} {name}", *fns[cfg][part], share)
    times = bench_step.time_interleaved(comp, rounds)
    median = {k: float(np.median(t)) for k, t in times.items()}
    for k, t in times.items():
        print(f"{k:12s} median {median[k]:.3f} s  {batch * n / median[k]:.4g} env-steps/s  "
              f"all {np.round(t, 3)}")
    raw_of = {}
    for name, (cfg, _) in chosen.items():
        raw_of.setdefault(cfg, f"raw {name}")
        print(f"{name}: controller share {median['tick ' + name] / median['pipe ' + name]:.4f}, "
              f"(c)/(a) {median[raw_of[cfg]] / median['pipe ' + name]:.4f}")
    names = list(chosen)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            if chosen[a][0] != chosen[b][0]:
                continue
            for part in ("tick", "pipe"):
                assert comp[f"{part} {a}"][2] != comp[f"{part} {b}"][2], f"{part}: one module"
            out = {k: jax.device_get(comp[k][0](*comp[k][1]))
                   for k in (f"tick {a}", f"tick {b}", f"pipe {a}", f"pipe {b}")}
            print(f"controls of (b), {a} vs {b}, largest difference:",
                  float(np.max(np.abs(out[f"tick {a}"] - out[f"tick {b}"]))))
            print(f"final qpos of (c), {a} vs {b}, largest difference:",
                  float(np.max(np.abs(out[f"pipe {a}"][0] - out[f"pipe {b}"][0]))))


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:4]), sys.argv[4:])
