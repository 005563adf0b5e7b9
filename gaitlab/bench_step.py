"""Benchmark of the MJX pipeline against raw MJX on the same device (issue: performance).

For each batch size and stone count, in one process: (a) raw `mjx.step` of the same scene
(robot, pit floor, K stones per env, same solver) with fixed controls; (b) the controller tick
alone on fixed sensor data; (c) the full rollout step of `mjx_sim` (controller, physics, push,
outcome tracking, statistics). Throughput in env-steps/s, compile time, peak device memory.
"""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from gaitlab import controller, footstep, mjx_sim, robot, stones, terrain
from gaitlab.bench_math import timed


def _layouts(k_stones: int, batch: int):
    n_stones = max(1, min(k_stones - 1, 6))
    lay = terrain.stone_path(0.2, k_stones=k_stones, n_stones=n_stones)
    return lay, terrain.stack_layouts([lay] * batch)


def _peak_bytes():
    stats = jax.devices()[0].memory_stats() or {}
    return int(stats.get("peak_bytes_in_use", 0))


def run(batches, stone_counts=(16,), n_steps=200, repeats=3):
    """One row per (batch, stones); throughputs in env-steps/s."""
    rows = []
    params = controller.ControllerParams.make("full")
    for k in stone_counts:
        mc = mjx_sim.scene_model(k)
        m = mjx.put_model(mc)
        for batch in batches:
            lay, layouts = _layouts(k, batch)
            bm, in_axes = stones.randomize(m, layouts)
            cfg = mjx_sim.MjxConfig(k_stones=k, episode_s=n_steps * robot.TIMESTEP_S)
            env = mjx_sim.stack_inputs([mjx_sim.env_inputs(
                lay, cfg, int(footstep.Strategy.FULL), 300.0, 0.1, 0.0, 0.1, seed=0)] * batch)
            d_template = mjx.put_data(mc, mujoco.MjData(mc))

            def raw_one(m_env, q0):
                d = mjx.forward(m_env, d_template.replace(
                    qpos=q0, ctrl=q0[jnp.asarray(robot.ACT_QPOS_ADR)]))
                d, _ = jax.lax.scan(lambda d, _: (mjx.step(m_env, d), None), d, None,
                                    length=n_steps)
                return d.qpos

            raw = jax.jit(jax.vmap(raw_one, in_axes=(in_axes, 0)))
            raw_s, raw_compile = timed(raw, bm, jnp.asarray(env.qpos0), repeats=repeats)

            sens = jax.jit(jax.vmap(lambda m_env, q0: mjx.forward(m_env, d_template.replace(
                qpos=q0)).sensordata, in_axes=(in_axes, 0)))(bm, jnp.asarray(env.qpos0))
            command = cfg.command()

            def tick_one(s, foot):
                st = controller.init_state(s, params)

                def body(st, _):
                    _, st, _ = controller.tick(st, s, command, foot, params)
                    return st, None
                st, _ = jax.lax.scan(body, st, None, length=n_steps)
                return st.com_ref_m

            ticks = jax.jit(jax.vmap(tick_one))
            tick_s, tick_compile = timed(ticks, sens, env.footholds, repeats=repeats)

            pipe = mjx_sim.batched_rollout(cfg, layouts, params)
            pipe_s, pipe_compile = timed(lambda e: pipe(e)[0]["outcome"], env, repeats=repeats)
            steps = batch * n_steps
            rows.append(dict(
                batch=batch, stones=k, n_steps=n_steps,
                raw_steps_per_s=steps / raw_s, controller_steps_per_s=steps / tick_s,
                pipeline_steps_per_s=steps / pipe_s, pipeline_over_raw=raw_s / pipe_s,
                controller_share=tick_s / pipe_s, compile_s=pipe_compile,
                raw_compile_s=raw_compile, controller_compile_s=tick_compile,
                peak_bytes=_peak_bytes(),
                solver_iterations=int(mc.opt.iterations), ls_iterations=int(mc.opt.ls_iterations)))
    return rows


def format_rows(rows) -> str:
    lines = [f"{'batch':>6} {'K':>3} {'raw st/s':>10} {'ctrl st/s':>10} {'pipe st/s':>10} "
             f"{'(c)/(a)':>7} {'(b)/(c)':>7} {'compile s':>9} {'peak GB':>7}"]
    for r in rows:
        lines.append(f"{r['batch']:>6} {r['stones']:>3} {r['raw_steps_per_s']:>10.3e} "
                     f"{r['controller_steps_per_s']:>10.3e} {r['pipeline_steps_per_s']:>10.3e} "
                     f"{r['pipeline_over_raw']:>7.2f} {r['controller_share']:>7.2f} "
                     f"{r['compile_s']:>9.1f} {r['peak_bytes'] / 1e9:>7.2f}")
    return "\n".join(lines)
