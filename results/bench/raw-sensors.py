"""What raw MJX (a) costs with its sensors computed (twenty-eighth session).

`bench step`'s raw MJX returned the final qpos alone, so XLA dropped from every step what only
the sensor data needs (nothing in mjx.step's own state reads it). Here the same raw function
returns qpos only (raw_qpos, the old (a), now (a0)), qpos and sensor data (raw_sensors, the new
(a)) or the whole Data (raw_data), beside the pipeline (c): the compiled modules' instruction
counts, then the four timed in interleaved rounds, and the qpos of the first two compared.

  .venv/bin/python results/bench/raw-sensors.py BATCH STEPS ROUNDS [VARIANT,...]
  (VARIANT: some of raw_qpos, raw_sensors, raw_data, pipe; default all. raw-sensors-cpu.txt:
  64 200 7 on this CPU.)
"""
import sys, time, re
import jax, jax.numpy as jnp, numpy as np, mujoco
from mujoco import mjx
from gaitlab import bench_step, mjx_sim, stones
batch, n = int(sys.argv[1]), int(sys.argv[2])
c = bench_step.Config(batch=batch)
fns = bench_step.functions(c, n)
_, (bm, d0, replay) = fns["raw"]
cfg = mjx_sim.MjxConfig(k_stones=c.stones, max_contact_points=c.contact_cap,
                        max_geom_pairs=c.contact_cap, solver_iterations=c.solver_iterations)
mc = cfg.model(); m = mjx.put_model(mc)
_, layouts = bench_step._layouts(c.stones, c.batch)
_, in_axes = stones.randomize(m, layouts)

def make(out):
    def raw_one(m_env, d, replay):
        def body(d, x):
            ctrl, force, running = x
            new = mjx.step(m_env, d.replace(ctrl=ctrl, xfrc_applied=mjx_sim.torso_push(d, c.stones, force)))
            return mjx_sim.freeze_failed(running, new, d), None
        d, _ = jax.lax.scan(body, d, replay)
        return out(d)
    return jax.jit(jax.vmap(raw_one, in_axes=(in_axes, 0, 0)))

variants = {"raw_qpos": (make(lambda d: d.qpos), (bm, d0, replay)),
            "raw_sensors": (make(lambda d: (d.qpos, d.sensordata)), (bm, d0, replay)),
            "raw_data": (make(lambda d: d), (bm, d0, replay)),
            "pipe": fns["pipe"]}
chosen = sys.argv[4].split(",") if len(sys.argv) > 4 else list(variants)
print("device:", jax.devices()[0].device_kind, flush=True)
comp = {}
for k, (fn, args) in ((k, variants[k]) for k in chosen):
    t0 = time.perf_counter(); cc = fn.lower(*args).compile(); dt = time.perf_counter() - t0
    txt = cc.as_text()
    comp[k] = (cc, args)
    print(k, "compile", round(dt, 1), "s; instructions", len(re.findall(r"^\s*(?:ROOT\s+)?%?[\w.\-]+\s*=", txt, re.M)), flush=True)
    jax.block_until_ready(cc(*args))
times = {k: [] for k in comp}
for r in range(int(sys.argv[3])):
    for k, (cc, args) in comp.items():
        t0 = time.perf_counter(); jax.block_until_ready(cc(*args)); times[k].append(time.perf_counter() - t0)
for k, t in times.items():
    print(f"{k:12s} median {np.median(t):.3f} s  {batch*n/np.median(t):.4g} env-steps/s  all {np.round(t, 3)}")
if {"raw_qpos", "raw_sensors"} <= set(comp):
    q = np.asarray(comp["raw_qpos"][0](*comp["raw_qpos"][1]))
    q2 = np.asarray(comp["raw_sensors"][0](*comp["raw_sensors"][1])[0])
    print("qpos equal across raw variants:", np.max(np.abs(q - q2)))
