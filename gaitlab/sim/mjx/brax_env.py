"""The MJX push-recovery scene as a brax environment (`brax.envs.base.Env`).

One env step is one control tick of `gaitlab.sim.mjx.rollout.step` (2 ms): the paper's controller
plus a residual `action` (robot.NU,) on its joint targets [rad], the push, one MJX step and the
latched outcome. pipeline_state is the whole `rollout.Carry` (the mjx.Data in `.d`, the
controller state, the latched outcome and the statistics), so brax's AutoResetWrapper, which
resets pipeline_state and obs, resets all of it; obs is the sensordata, reward 1 while the
rollout is RUNNING (an alive bonus) and 0 after, done 1 once an outcome is latched; the
failed state stays frozen and there is no auto-reset of its own.

What differs per env is `env.sys`, a `Scene` (the mjx.Model with the stones of a layout, and
the rollout's EnvInputs), so brax's `VmapWrapper` (one scene for all envs),
`DomainRandomizationVmapWrapper` with `randomize` (one drawn layout per env) and the trainers'
`brax.envs.wrappers.training.wrap` run it unchanged.
"""

from collections.abc import Mapping

import brax.envs.base
import flax.struct
import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from gaitlab import terrain
from gaitlab.humanoid import robot
from gaitlab.humanoid.params import ControllerParams
from gaitlab.sim import outcomes
from gaitlab.sim.mjx import inputs as mjx_inputs
from gaitlab.sim.mjx import rollout as mjx_rollout
from gaitlab.sim.mjx import stones
from gaitlab.sim.mjx.inputs import MjxInputs
from gaitlab.sim.mjx.scene import MjxConfig
from gaitlab.terrain import Layout


@flax.struct.dataclass
class Scene:
    """One env's system: the MJX model (stone poses of its layout) and its rollout inputs."""

    model: mjx.Model
    inputs: MjxInputs


def scene_for(cfg: MjxConfig, layout: Layout, inputs: MjxInputs) -> Scene:
    """The Scene of one layout and its EnvInputs (host side)."""
    m = mjx.put_model(cfg.model())
    batched, in_axes = stones.randomize(m, terrain.stack_layouts([layout]))
    model = jax.tree_util.tree_map(
        lambda x, axis: x if axis is None else x[0], batched, in_axes, is_leaf=lambda x: x is None
    )
    return Scene(model=model, inputs=inputs)


class PushRecoveryEnv(brax.envs.base.Env):
    """The humanoid pushed on stepping stones (module docstring); `sys` is a Scene."""

    def __init__(self, cfg: MjxConfig, params: ControllerParams, scene: Scene):
        mc = cfg.model()
        self.cfg, self.params, self.sys = cfg, params, scene
        self.d_template = mjx.put_data(mc, mujoco.MjData(mc))
        self._obs_size = int(mc.nsensordata)

    def reset(self, rng: jax.Array) -> brax.envs.base.State:
        """The scene's initial state (EnvInputs.qpos0/qvel0; rng draws nothing)."""
        del rng
        carry = mjx_rollout.init(
            self.cfg, self.sys.model, self.d_template, self.sys.inputs, self.params
        )
        zero = jnp.zeros((), carry.d.qpos.dtype)
        return brax.envs.base.State(
            pipeline_state=carry, obs=carry.d.sensordata, reward=zero, done=zero
        )

    def step(self, state: brax.envs.base.State, action: jax.Array) -> brax.envs.base.State:
        carry, _, _ = mjx_rollout.step(
            self.cfg, self.sys.model, self.sys.inputs, self.params, state.pipeline_state, action
        )
        running = (carry.outcome == outcomes.RUNNING).astype(state.reward.dtype)
        return state.replace(
            pipeline_state=carry, obs=carry.d.sensordata, reward=running, done=1.0 - running
        )

    @property
    def observation_size(self) -> int:
        return self._obs_size

    @property
    def action_size(self) -> int:
        return robot.NU

    @property
    def backend(self) -> str:
        return "mjx"


def randomize(
    scene: Scene,
    rng: jax.Array,
    *,
    cfg: MjxConfig,
    terrain_config: Mapping,
    gap_range_m: tuple[float, float],
) -> tuple[Scene, Scene]:
    """One random layout per env: (scene, rng (B, 2)) -> (batched scene, in_axes).

    Each key draws a gap width uniformly in gap_range_m [m] and a seed (the layout's random
    fields and the initial perturbation) for terrain.from_config({**terrain_config,
    "gap_width_m": gap}); strategy and push are the scene's. Host side (rng concrete, as in
    DomainRandomizationVmapWrapper's constructor); bind the keywords with functools.partial.
    """
    rng = jnp.asarray(rng)
    if rng.ndim != 2:
        raise ValueError(f"rng: expected a batch of keys (B, 2), got shape {rng.shape}")
    gap_lo, gap_hi = gap_range_m
    gaps = np.asarray(
        jax.vmap(
            lambda k: jax.random.uniform(jax.random.fold_in(k, 0), (), minval=gap_lo, maxval=gap_hi)
        )(rng)
    )
    seeds = np.asarray(
        jax.vmap(lambda k: jax.random.randint(jax.random.fold_in(k, 1), (), 1, 2**31 - 1))(rng)
    )
    base = jax.device_get(scene.inputs)
    layouts, envs = [], []
    for gap, seed in zip(gaps, seeds):
        layout = terrain.from_config(
            {**terrain_config, "gap_width_m": float(gap)}, k_stones=cfg.k_stones, seed=int(seed)
        )
        layouts.append(layout)
        envs.append(
            mjx_inputs.env_inputs(
                layout,
                cfg,
                int(base.strategy),
                float(base.push_force_n),
                float(base.push_duration_s),
                float(base.push_direction_rad),
                float(base.push_onset_s),
                seed=int(seed),
            )
        )
    model, model_axes = stones.randomize(scene.model, terrain.stack_layouts(layouts))
    inputs = mjx_inputs.stack_inputs(envs)
    return (
        Scene(model=model, inputs=inputs),
        Scene(model=model_axes, inputs=jax.tree_util.tree_map(lambda _: 0, inputs)),
    )


def evaluate(env: brax.envs.base.Env, rng: jax.Array, n_ticks: int):
    """Reset, then n_ticks zero-action steps, no auto-reset; pure (jit it).

    env: a batched env (e.g. VmapWrapper or DomainRandomizationVmapWrapper around
    PushRecoveryEnv); rng: the keys its reset takes. Returns (final State, per-tick
    (done, reward, obs) with a leading tick axis).
    """
    state = env.reset(rng)
    zero = jnp.zeros(state.done.shape + (env.action_size,), state.obs.dtype)

    def tick(s, _):
        s = env.step(s, zero)
        return s, (s.done, s.reward, s.obs)

    return jax.lax.scan(tick, state, None, length=n_ticks)
