"""gaitlab.sim.mjx.brax_env: the brax env steps the same rollout as sim.mjx.rollout, batches under
brax's training wrappers (DomainRandomizationVmapWrapper with brax_env.randomize, episodes and
auto-reset) and reports a failure as done; a reset restarts the whole rollout.

One compile: brax_env.evaluate of brax's training.wrap around two envs, the episode length an
argument, run on tests/mjx_batch.py's pushed `full` rollout and its NaN one (their own
rollouts, shared with the other MJX tests, are the reference) and on two randomized layouts.
"""

import functools

import jax
import mjx_batch
import numpy as np
import pytest
from brax.envs.wrappers import training
from brax.envs.wrappers.training import DomainRandomizationVmapWrapper

from gaitlab import terrain
from gaitlab.humanoid import robot
from gaitlab.sim import outcomes
from gaitlab.sim.mjx import brax_env, stones
from gaitlab.sim.mjx import inputs as mjx_inputs

pytestmark = pytest.mark.slow  # MJX compiles

CFG = mjx_batch.CFG
PAIR = (mjx_batch.ALONE, 4)  # mjx_batch's pushed `full` rollout and its NaN one
N_TICKS = CFG.n_ticks  # the whole episode, as mjx_batch's rollouts
WHOLE = N_TICKS + 1  # an episode length that does not end within N_TICKS
SHORT = 60  # one that ends every 60 ticks: N_TICKS = 41 x 60 + 40
# The env's scan against the rollout's over 5 s with a push: the same float32 ops, fused
# differently by XLA in the two programs (as a batch's composition does: test_push.py).
QPOS_TOL = 5e-4
RANDOMIZE = dict(cfg=CFG, terrain_config={"kind": "ditch"}, gap_range_m=(0.2, 0.4))


@pytest.fixture(scope="module")
def setup():
    """The env on the pair's layout, the pair as a batched Scene, the scenes' in_axes and the
    compiled run(scene_v, episode_length) -> brax_env.evaluate's (final State, (done, reward,
    obs)) over N_TICKS of the two envs under training.wrap."""
    items = mjx_batch.rollout_items()
    layout, ok, params = items[PAIR[0]]
    env = brax_env.PushRecoveryEnv(CFG, params, brax_env.scene_for(CFG, layout, ok))
    pair = brax_env.Scene(
        model=stones.randomize(env.sys.model, terrain.stack_layouts([layout] * 2))[0],
        inputs=mjx_inputs.stack_inputs([items[i][1] for i in PAIR]),
    )
    _, axes = brax_env.randomize(env.sys, jax.random.split(jax.random.PRNGKey(0), 2), **RANDOMIZE)

    @jax.jit
    def run(scene_v, episode_length):
        wrapped = training.wrap(
            env, episode_length=episode_length, randomization_fn=lambda _: (scene_v, axes)
        )
        return brax_env.evaluate(wrapped, jax.random.split(jax.random.PRNGKey(1), 2), N_TICKS)

    return env, pair, run


def test_env_steps_equal_the_rollout_and_report_the_failure(setup):
    env, pair, run = setup
    state, (done, reward, obs) = jax.device_get(run(pair, WHOLE))
    _, (res, _, rec, _), _ = mjx_batch.batch()
    qpos = rec["qpos_after"]
    row = PAIR[0]
    carry = jax.tree_util.tree_map(lambda x: x[0], state.pipeline_state)
    # (a) The env's zero-action steps are the pushed rollout: same outcome, statistics and state.
    assert outcomes.finish(carry.outcome) == res["outcome"][row]
    assert int(res["outcome"][row]) == outcomes.finish(outcomes.RUNNING)
    np.testing.assert_array_equal(carry.failure_time_s, res["failure_time_s"][row])
    np.testing.assert_array_equal(carry.stats.landings, res["landings_total"][row])
    np.testing.assert_allclose(carry.d.qpos, qpos[row, -1], rtol=0, atol=QPOS_TOL)
    assert np.all(done[:, 0] == 0) and np.all(reward[:, 0] == 1)
    # (b) The NaN env fails at its first step, each step again after the wrapper's reset: done
    # and no reward at every tick, the observation its first one, the state finite.
    assert np.all(done[:, 1] == 1) and np.all(reward[:, 1] == 0)
    np.testing.assert_array_equal(obs[:, 1], np.broadcast_to(obs[0, 1], obs[:, 1].shape))
    assert np.all(np.isfinite(state.pipeline_state.d.qpos[1]))
    assert obs.shape[-1] == env.observation_size and env.action_size == robot.NU
    assert env.backend == "mjx"


def test_randomized_batch_runs_under_brax_wrapper(setup):
    env, _, run = setup
    keys = jax.random.split(jax.random.PRNGKey(0), 2)
    # brax_env.randomize as brax's randomization_fn: the scenes the wrapper draws, run below
    venv = DomainRandomizationVmapWrapper(
        env, functools.partial(brax_env.randomize, rng=keys, **RANDOMIZE)
    )
    scene_v = venv._sys_v
    far = stones.stone_ids(env.sys.model)[1]  # the ditch's far ground: starts past the gap
    m = scene_v.model
    far_start_x_m = np.asarray(m.geom_pos[:, far, 0] - m.geom_size[:, far, 0])
    gaps_m = far_start_x_m - terrain.EDGE_X_M
    assert gaps_m[0] != gaps_m[1] and np.all((gaps_m >= 0.2 - 1e-6) & (gaps_m <= 0.4 + 1e-6))
    state, (done, reward, obs) = jax.device_get(run(scene_v, WHOLE))
    assert np.all(np.isfinite(obs)) and obs.shape == (N_TICKS, 2, env.observation_size)
    np.testing.assert_array_equal(reward, 1.0 - done)
    # An env never done ran its whole rollout in one piece, still upright.
    whole = ~np.any(done == 1, axis=0)
    carry = state.pipeline_state
    assert np.all(carry.outcome[whole] == outcomes.RUNNING)
    np.testing.assert_allclose(carry.d.time[whole], N_TICKS * robot.TIMESTEP_S, rtol=1e-5)


def test_brax_training_wrappers_reset_the_whole_rollout(setup):
    """After an episode ends, the whole carry (state, time, latched outcome) starts again."""
    _, pair, run = setup
    state, (done, _, _) = jax.device_get(run(pair, SHORT))
    carry = state.pipeline_state
    ticks_left = N_TICKS % SHORT
    assert np.all(done[SHORT - 1 :: SHORT, 0] == 1) and np.sum(done[:, 0]) == N_TICKS // SHORT
    np.testing.assert_allclose(carry.d.time[0], ticks_left * robot.TIMESTEP_S, atol=1e-6)
    assert int(carry.outcome[0]) == outcomes.RUNNING and int(state.info["steps"][0]) == ticks_left
    # The NaN env fails on every step and is reset each time: back to its first state.
    assert np.all(done[:, 1] == 1) and float(carry.d.time[1]) == 0.0
    assert int(carry.outcome[1]) == outcomes.RUNNING
