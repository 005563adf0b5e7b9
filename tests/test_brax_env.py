"""gaitlab.brax_env: the brax env steps the same rollout as mjx_sim, batches under brax's
DomainRandomizationVmapWrapper (with brax_env.randomize) and latches done.

One compile: a jitted function of a batched Scene that runs, for a batch of two envs, the
wrapper (brax_env.evaluate: reset, then N_TICKS zero-action steps) and mjx_sim.rollout on
the same inputs.
"""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.envs.wrappers import training
from brax.envs.wrappers.training import DomainRandomizationVmapWrapper

from gaitlab import terrain
from gaitlab.humanoid import robot
from gaitlab.humanoid.params import ControllerParams
from gaitlab.sim import outcomes
from gaitlab.sim.mjx import brax_env, stones
from gaitlab.sim.mjx import inputs as mjx_inputs
from gaitlab.sim.mjx import rollout as mjx_rollout
from gaitlab.sim.mjx.scene import MjxConfig

pytestmark = pytest.mark.slow  # MJX compiles

CFG = MjxConfig(k_stones=2, m_max=4, n_max=8, episode_s=0.2)
N_TICKS = CFG.n_ticks
QPOS_TOL = 1e-5  # env scan vs rollout after N_TICKS (measured 9e-8)
RANDOMIZE = dict(cfg=CFG, terrain_config={"kind": "ditch"}, gap_range_m=(0.2, 0.4))


@pytest.fixture(scope="module")
def setup():
    """A ditch env pushed at 0.05 s and the same env with a NaN velocity; the compiled run."""
    params = ControllerParams.make("full")
    layout = terrain.ditch(0.3, k_stones=CFG.k_stones)
    ok = mjx_inputs.env_inputs(layout, CFG, 0, 150.0, 0.1, 0.5, 0.05, seed=1)
    v = np.array(ok.qvel0)
    v[6] = np.nan
    bad = ok.replace(qvel0=v)
    env = brax_env.PushRecoveryEnv(CFG, params, brax_env.scene_for(CFG, layout, ok))
    pair = brax_env.Scene(
        model=stones.randomize(env.sys.model, terrain.stack_layouts([layout] * 2))[0],
        inputs=mjx_inputs.stack_inputs([ok, bad]),
    )
    _, axes = brax_env.randomize(env.sys, jax.random.split(jax.random.PRNGKey(0), 2), **RANDOMIZE)
    d_template = env.d_template

    @jax.jit
    def run(scene_v):
        venv = DomainRandomizationVmapWrapper(env, lambda _: (scene_v, axes))
        state, trace = brax_env.evaluate(venv, jax.random.split(jax.random.PRNGKey(1), 2), N_TICKS)
        ref = jax.vmap(
            lambda m, e: mjx_rollout.rollout(CFG, m, d_template, e, params, N_TICKS),
            in_axes=(axes.model, 0),
        )(scene_v.model, scene_v.inputs)
        return state, trace, ref

    return env, pair, run


def test_env_steps_equal_the_rollout_and_done_latches(setup):
    env, pair, run = setup
    state, (done, reward, obs), (res, (_, qpos)) = jax.device_get(run(pair))
    carry = state.pipeline_state
    # (a) The env's zero-action steps are mjx_sim.rollout: same outcome, statistics and state.
    np.testing.assert_array_equal(outcomes.finish(carry.outcome), res["outcome"])
    np.testing.assert_array_equal(carry.failure_time_s, res["failure_time_s"])
    np.testing.assert_array_equal(carry.stats.landings, res["landings_total"])
    # The same float32 ops, fused differently by XLA in the two scans: rounding-level drift.
    np.testing.assert_allclose(carry.d.qpos, qpos[:, -1], rtol=0, atol=QPOS_TOL)
    assert int(res["outcome"][0]) == outcomes.finish(outcomes.RUNNING)
    # (c) No auto-reset: the NaN env is done from its first step on and stays frozen there.
    assert np.all(done[:, 0] == 0) and np.all(reward[:, 0] == 1)
    assert np.all(done[:, 1] == 1) and np.all(reward[:, 1] == 0)
    np.testing.assert_array_equal(obs[:, 1], np.broadcast_to(obs[0, 1], obs[:, 1].shape))
    assert np.all(np.isfinite(carry.d.qpos[1]))
    assert obs.shape[-1] == env.observation_size and env.action_size == robot.NU
    assert env.backend == "mjx"


def test_randomized_batch_runs_under_brax_wrapper(setup):
    env, _, run = setup
    keys = jax.random.split(jax.random.PRNGKey(0), 2)
    venv = DomainRandomizationVmapWrapper(
        env, functools.partial(brax_env.randomize, rng=keys, **RANDOMIZE)
    )
    far = stones.stone_ids(env.sys.model)[1]  # the ditch's far ground: starts past the gap
    m = venv._sys_v.model
    far_start_x_m = np.asarray(m.geom_pos[:, far, 0] - m.geom_size[:, far, 0])
    gaps_m = far_start_x_m - terrain.EDGE_X_M
    assert gaps_m[0] != gaps_m[1] and np.all((gaps_m >= 0.2 - 1e-6) & (gaps_m <= 0.4 + 1e-6))
    state, (done, _, obs), (res, _) = jax.device_get(run(venv._sys_v))
    assert np.all(np.isfinite(obs)) and obs.shape == (N_TICKS, 2, env.observation_size)
    success = outcomes.finish(outcomes.RUNNING)
    np.testing.assert_array_equal(state.done == 1, res["outcome"] != success)


def test_brax_training_wrappers_reset_the_whole_rollout(setup):
    """brax's training.wrap (episodes, auto-reset, per-env scenes) around the env: after an
    episode ends, the whole carry (state, time, latched outcome) starts again."""
    env, pair, _ = setup
    _, axes = brax_env.randomize(env.sys, jax.random.split(jax.random.PRNGKey(0), 2), **RANDOMIZE)
    episode, ticks = 60, 80
    wrapped = training.wrap(env, episode_length=episode, randomization_fn=lambda _: (pair, axes))

    @jax.jit
    def run(keys):
        state = wrapped.reset(keys)
        zero = jnp.zeros((2, env.action_size), state.obs.dtype)

        def tick(s, _):
            s = wrapped.step(s, zero)
            return s, s.done

        return jax.lax.scan(tick, state, None, length=ticks)

    state, done = jax.device_get(run(jax.random.split(jax.random.PRNGKey(1), 2)))
    carry = state.pipeline_state
    np.testing.assert_allclose(carry.d.time[0], (ticks - episode) * robot.TIMESTEP_S, atol=1e-6)
    assert int(carry.outcome[0]) == outcomes.RUNNING and int(state.info["steps"][0]) == 20
    # The NaN env fails on every step and is reset each time: back to its first state.
    assert np.all(done[1:, 1] == 1) and float(carry.d.time[1]) == 0.0
    assert int(carry.outcome[1]) == outcomes.RUNNING
