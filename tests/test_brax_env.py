"""gaitlab.sim.mjx.brax_env: the brax env steps the same rollout as sim.mjx.rollout, batches under
brax's DomainRandomizationVmapWrapper (with brax_env.randomize) and latches done; brax's
training wrappers reset the whole rollout.

Two compiles: the wrapper's zero-action episode (brax_env.evaluate) of two envs of
tests/push_batch.py (a pushed one and one with a NaN velocity), whose own rollouts (shared with
test_push.py) are the reference; and brax's training wrappers around the env.
"""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import push_batch
import pytest
from brax.envs.wrappers import training
from brax.envs.wrappers.training import DomainRandomizationVmapWrapper

from gaitlab import terrain
from gaitlab.humanoid import robot
from gaitlab.humanoid.params import ControllerParams
from gaitlab.sim import outcomes
from gaitlab.sim.mjx import brax_env, stones
from gaitlab.sim.mjx import inputs as mjx_inputs

pytestmark = pytest.mark.slow  # MJX compiles

CFG = push_batch.CFG
PAIR = (push_batch.ALONE, 4)  # push_batch's pushed `full` rollout and its NaN one
N_TICKS = CFG.n_ticks  # the whole episode, as push_batch's rollouts
# The env's scan against the rollout's over 2 s with a push: the same float32 ops, fused
# differently by XLA in the two programs (as a batch's composition does: test_push.py).
QPOS_TOL = 5e-4
RANDOMIZE = dict(cfg=CFG, terrain_config={"kind": "ditch"}, gap_range_m=(0.2, 0.4))


@pytest.fixture(scope="module")
def setup():
    """The env on the pair's layout, the pair as a batched Scene, and the compiled episode."""
    items = push_batch.rollout_items()
    layout, ok = items[PAIR[0]]
    params = ControllerParams.make("full")
    env = brax_env.PushRecoveryEnv(CFG, params, brax_env.scene_for(CFG, layout, ok))
    pair = brax_env.Scene(
        model=stones.randomize(env.sys.model, terrain.stack_layouts([layout] * 2))[0],
        inputs=mjx_inputs.stack_inputs([items[i][1] for i in PAIR]),
    )
    _, axes = brax_env.randomize(env.sys, jax.random.split(jax.random.PRNGKey(0), 2), **RANDOMIZE)

    @jax.jit
    def run(scene_v):
        venv = DomainRandomizationVmapWrapper(env, lambda _: (scene_v, axes))
        return brax_env.evaluate(venv, jax.random.split(jax.random.PRNGKey(1), 2), N_TICKS)

    return env, pair, run


def test_env_steps_equal_the_rollout_and_done_latches(setup):
    env, pair, run = setup
    state, (done, reward, obs) = jax.device_get(run(pair))
    _, (res, _, qpos), _ = push_batch.batch()
    rows = list(PAIR)
    carry = state.pipeline_state
    # (a) The env's zero-action steps are the rollout: same outcome, statistics and state.
    np.testing.assert_array_equal(outcomes.finish(carry.outcome), res["outcome"][rows])
    np.testing.assert_array_equal(carry.failure_time_s, res["failure_time_s"][rows])
    np.testing.assert_array_equal(carry.stats.landings, res["landings_total"][rows])
    np.testing.assert_allclose(carry.d.qpos, qpos[rows, -1], rtol=0, atol=QPOS_TOL)
    assert int(res["outcome"][PAIR[0]]) == outcomes.finish(outcomes.RUNNING)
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
    state, (done, _, obs) = jax.device_get(run(venv._sys_v))
    assert np.all(np.isfinite(obs)) and obs.shape == (N_TICKS, 2, env.observation_size)
    # done is the latched outcome: set once the rollout has ended, and kept
    ended = np.asarray(state.pipeline_state.outcome) != outcomes.RUNNING
    np.testing.assert_array_equal(state.done == 1, ended)
    assert np.all(np.diff(done, axis=0) >= 0)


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
