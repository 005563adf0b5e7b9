"""The batch of 9 MJX push rollouts that tests/test_push.py checks (impulse, outcome codes,
statistics, batch independence, MJX against MuJoCo C) and tests/test_brax_env.py steps again
through the brax env: each rollout built for one check, and one of them again in a batch of 9
copies of itself. One compile per test process (functools.cache, about 100 s on a 2-core CPU);
conftest.SHARED_PROGRAMS runs both files in one worker."""

import functools
import math

import jax
import mujoco
import numpy as np
from mujoco import mjx

from gaitlab import terrain
from gaitlab.core import footstep
from gaitlab.humanoid import robot, start_state
from gaitlab.humanoid.params import ControllerParams
from gaitlab.sim.mjx import inputs as mjx_inputs
from gaitlab.sim.mjx import rollout as mjx_rollout
from gaitlab.sim.mjx import scene as mjx_scene
from gaitlab.sim.mjx import stones
from gaitlab.sim.mjx.scene import MjxConfig

CFG = MjxConfig(k_stones=2, m_max=4, n_max=8, episode_s=2.0)
RECORD = 5  # ticks between trace samples (10 ms)
FULL = int(footstep.Strategy.FULL)
FALL_HEIGHT_M = 3.0  # the impulse rollout starts this high: free fall for 0.78 s
IMPULSE = dict(force_n=300.0, duration_s=0.1, direction_rad=math.radians(30.0), onset_s=0.1)
STATS_PUSH = dict(force_n=250.0, onset_s=0.6)  # during the first swing (0.5-1.1 s)
ALONE = 5  # the rollout that is also run among copies of itself
AGREE = 8  # the unpushed rollout that MuJoCo C runs too


def layout_pillar():
    """A 2 cm pillar under the origin, between the feet: both feet stand over a gap."""
    return terrain.make_layout(
        [[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]], [[0.01, 0.01, 0.2], [0.5, 0.5, 0.2]], k_stones=2
    )


def layout_wall():
    """Start ground with a tall stone beside the robot, 3 cm from its outermost left body."""
    m = mjx_scene.scene_model(2)
    d = mujoco.MjData(m)
    q, _ = start_state.initial_state(0)
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    feet = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in robot.FOOT_BODIES}
    y_max = max(d.xpos[i][1] for i in range(1, m.nbody) if i not in feet)
    face = y_max + 0.03
    return terrain.make_layout(
        [[0.0, face - 0.36, 0.0], [0.0, face + 0.15, 1.4]],
        [[0.5, 0.35, 0.2], [0.3, 0.15, 0.8]],
        k_stones=2,
    )


def rollout_items():
    ditch = terrain.ditch(0.35, k_stones=2)
    env = lambda lay, strategy=FULL, f=0.0, dur=0.1, direction=0.0, onset=1.0: (  # noqa: E731
        lay,
        mjx_inputs.env_inputs(lay, CFG, strategy, f, dur, direction, onset, seed=0),
    )
    items = []
    lay, e = env(
        ditch,
        f=IMPULSE["force_n"],
        dur=IMPULSE["duration_s"],
        direction=IMPULSE["direction_rad"],
        onset=IMPULSE["onset_s"],
    )
    q = np.array(e.qpos0)
    q[2] += FALL_HEIGHT_M
    items.append((lay, e.replace(qpos0=q)))  # 0 impulse
    items.append(env(layout_pillar()))  # 1 gap
    items.append(env(ditch, int(footstep.Strategy.NONE), 2000.0, 0.1, math.pi, 0.2))  # 2 tipped
    items.append(env(layout_wall()))  # 3 non-foot
    lay, e = env(ditch)
    v = np.array(e.qvel0)
    v[6] = np.nan
    items.append((lay, e.replace(qvel0=v)))  # 4 NaN
    items.append(env(ditch, FULL, STATS_PUSH["force_n"], 0.1, 0.0, STATS_PUSH["onset_s"]))  # 5
    items.append(env(ditch, FULL, 378.0, 0.1, 0.0, 0.6))  # 6
    items.append(env(ditch, int(footstep.Strategy.POSITION), 378.0, 0.1, 0.0, 0.6))  # 7
    items.append(env(ditch, f=0.0))  # 8 C
    return items


def rollout_batch(items, fn=None):
    """(results, trace, qpos) of the items' rollouts, and the jitted batched rollout (fn: one
    built by an earlier call, for a batch of the same size: it is not traced again)."""
    layouts = terrain.stack_layouts([lay for lay, _ in items])
    if fn is None:
        fn = mjx_rollout.batched_rollout(CFG, layouts, ControllerParams.make("full"), RECORD)
    else:
        fn = functools.partial(fn.func, stones.randomize(mjx.put_model(CFG.model()), layouts)[0])
    res, (tel, qpos) = jax.device_get(fn(mjx_inputs.stack_inputs([e for _, e in items])))
    return ({k: np.asarray(v) for k, v in res.items()}, tel, np.asarray(qpos)), fn


@functools.cache
def batch():
    """(items, mixed, copies): the (layout, MjxInputs) of each rollout, and (results, trace,
    qpos) of the batch of them all and of the batch of 9 copies of items[ALONE]; results are
    the rollouts table's columns (9,), trace the controller's Telemetry and qpos (9, T, NQ)
    every RECORD ticks."""
    items = rollout_items()
    mixed, fn = rollout_batch(items)
    copies, _ = rollout_batch([items[ALONE]] * len(items), fn)
    return items, mixed, copies
