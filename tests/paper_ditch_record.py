"""The paper-ditch rollouts that tests/test_paper_ditch_long.py (the long step across a narrow
ditch) and tests/test_angular_impulse.py (the impulses replayed in MuJoCo C) check, every tick's
state recorded: `full` pushed with the paper's push (scaled by mass) at EARLY_S and LATE_S in
front of a GAP_M ditch, and the scenario's own case (that push at 1.2 s in front of the paper's
0.35 m ditch, answered with a COG torque). One MJX compile per test process (functools.cache);
conftest.SHARED_PROGRAMS runs both files in one worker."""

import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from gaitlab import terrain
from gaitlab.humanoid import robot
from gaitlab.scenarios import push, runner
from gaitlab.sim.mjx import inputs as mjx_inputs
from gaitlab.sim.mjx import rollout as mjx_rollout
from gaitlab.sim.mjx import scene as mjx_scene
from gaitlab.sim.mjx import stones

GAP_M = 0.15
EARLY_S, LATE_S = 1.2, 1.45


@functools.cache
def rollouts():
    """(scenario, cases, results, records) of the three pushes (EARLY_S, LATE_S, the scenario's).

    results: the rollouts table's columns (gaitlab.sim.mjx.rollout.results), each (3,).
    records: one dict per case of per-tick arrays (T = the scenario's ticks, ...): the state
      before the tick (time_s, qpos, qvel, outcome), and the tick's COG torque (cog_torque_nm,
      (T, 2)), push force on the torso (push_force_n, (T, 3)), gait phase and landings so far.
    """
    sc = push.get("paper-ditch")
    cases = [
        runner.PushTrial("full", push.PAPER_PUSH_FORCE_N, None, None, onset, GAP_M, 0).resolve(sc)
        for onset in (EARLY_S, LATE_S)
    ] + [runner.PushTrial("full").resolve(sc)]
    layouts, envs = runner.case_inputs(sc, cases)
    cfg, params = sc.cfg, sc.params("full")
    mc = cfg.model()
    batched, in_axes = stones.randomize(mjx.put_model(mc), terrain.stack_layouts(layouts))
    template = mjx.put_data(mc, mujoco.MjData(mc))
    torso = mjx_scene.ids(cfg.k_stones).torso
    zero = jnp.zeros(robot.NU, jnp.float32)

    def one(m_env, env):
        def tick(c, _):
            before = dict(time_s=c.d.time, qpos=c.d.qpos, qvel=c.d.qvel, outcome=c.outcome)
            c, tel, _ = mjx_rollout.step(cfg, m_env, env, params, c, zero)
            return c, dict(
                before,
                cog_torque_nm=tel.cog_torque_nm,
                push_force_n=c.d.xfrc_applied[torso, :3],
                phase=tel.phase,
                steps_done=tel.steps_done,
            )

        carry = mjx_rollout.init(cfg, m_env, template, env, params)
        carry, rec = jax.lax.scan(tick, carry, None, length=cfg.n_ticks)
        return mjx_rollout.results(cfg, env, carry), rec

    res, rec = jax.device_get(
        jax.jit(jax.vmap(one, in_axes=(in_axes, 0)))(batched, mjx_inputs.stack_inputs(envs))
    )
    results = {k: np.asarray(v) for k, v in res.items()}
    records = [{k: np.asarray(v[i]) for k, v in rec.items()} for i in range(len(cases))]
    return sc, cases, results, records
