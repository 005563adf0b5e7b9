"""Benchmark of one robot's controller tick after jit (`gaitlab bench tick`).

One env, the controller alone on fixed sensor data of the robot standing in front of the
paper's 0.35 m ditch (two stones, its regions), stepping in place; per strategy:
    cycle_us     mean time per tick over N ticks inside one jitted scan (every phase of the gait)
    decision_us  time per tick in single support with the footstep decision open (Sec. V),
                 the costliest tick: the same state each iteration, sensors nudged so that
                 nothing is hoisted out of the loop
Best of `repeats` timed calls, in microseconds.  `full` runs the default drive of the COG
torque (arm_drive.ArmDrive.ARMS_WAIST: the arms and the waist pitch; its solve runs every tick,
torque or not); with arm_momentum_drive, a row "full+arms" times `full` with the arms alone
(ArmDrive.ARMS).
"""

import time

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from gaitlab import terrain
from gaitlab.core import footstep
from gaitlab.humanoid import controller, gait
from gaitlab.humanoid.params import ControllerParams
from gaitlab.sim.mjx import inputs as mjx_inputs
from gaitlab.sim.mjx.scene import MjxConfig

STRATEGIES = ("none", "position", "full")


def _setup():
    cfg = MjxConfig(k_stones=2, episode_s=1.0)
    lay = terrain.ditch(0.35, k_stones=2)
    env = mjx_inputs.env_inputs(lay, cfg, int(footstep.Strategy.FULL), 0.0, 0.1, 0.0, 1.0, seed=0)
    mc = cfg.model()
    d = mujoco.MjData(mc)
    d.qpos[:] = np.asarray(env.qpos0)
    mujoco.mj_forward(mc, d)
    return (
        jnp.asarray(d.sensordata),
        jax.tree_util.tree_map(jnp.asarray, env.footholds),
        cfg.command(),
    )


def _best_us(fn, arg, n_ticks, repeats):
    jax.block_until_ready(fn(arg))
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(arg))
        best = min(best, time.perf_counter() - t0)
    return best / n_ticks * 1e6


def run(n_ticks=2000, repeats=5, strategies=STRATEGIES, arm_momentum_drive=False) -> list[dict]:
    sens, fh, cmd = _setup()
    rows = []
    cases = [(name, name, {}) for name in strategies]
    if arm_momentum_drive:
        cases.append(("full+arms", "full", {"arm_momentum_drive": "arms"}))
    for label, name, overrides in cases:
        params = ControllerParams.make(name, **overrides)
        st0 = controller.init_state(sens, params, fh)

        def tick(st, s):
            # (params of this iteration: cycle and step run before the next one)
            return controller.tick(st, s, cmd, fh, params)  # noqa: B023

        @jax.jit
        def cycle(st):
            return jax.lax.scan(lambda st, _: (tick(st, sens)[1], None), st, None, length=n_ticks)[
                0
            ]

        # Into single support with the decision open (a few ticks after the first lift-off).
        st = st0
        step = jax.jit(tick)
        for _ in range(2000):
            st = step(st, sens)[1]
            if (
                int(st.gait.phase) == gait.PHASE_SINGLE
                and bool(controller.decision_open(st.gait, params))
                and (float(st.gait.phase_time_s) > 0.05)
            ):
                break
        else:
            raise RuntimeError("bench tick: the gait never reached an open decision")

        @jax.jit
        def decision(st):
            def body(k, _):
                ctrl, _, _ = tick(st, sens.at[3].add(1e-7 * k))
                return k + 1.0, ctrl[0]

            return jax.lax.scan(body, 0.0, None, length=n_ticks)[1]

        rows.append(
            dict(
                strategy=label,
                n_ticks=n_ticks,
                cycle_us=_best_us(cycle, st0, n_ticks, repeats),
                decision_us=_best_us(decision, st, n_ticks, repeats),
            )
        )
    return rows


def format_rows(rows) -> str:
    lines = [f"{'strategy':>14} {'cycle us/tick':>14} {'decision us/tick':>17}"]
    for r in rows:
        lines.append(f"{r['strategy']:>14} {r['cycle_us']:>14.1f} {r['decision_us']:>17.1f}")
    return "\n".join(lines)
