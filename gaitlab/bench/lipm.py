"""Benchmark of the lipm backend: pendulum rollouts per second against batch size.

Each rollout is the paper's ditch scenario (stepping in place, pushed 0.1 s) with the full
strategy, forces spread over 0-1200 N; one call runs cfg.n_ticks ticks of 500 Hz control.
"""

import jax
import jax.numpy as jnp
import numpy as np

from gaitlab.bench import timing
from gaitlab.core import footstep
from gaitlab.sim import pendulum
from gaitlab.sim.pendulum import LipmInputs
from gaitlab.sweep import backend_lipm


def run(batches, episode_s=3.0, repeats=3, gap_width_m=0.35):
    cfg = pendulum.LipmConfig(episode_s=episode_s)
    fn = pendulum.batched_rollout(cfg)
    base = backend_lipm.region_sets(cfg, {"kind": "ditch"}, [gap_width_m], [0])
    rows = []
    for batch in batches:
        env = LipmInputs(
            regions=jax.tree_util.tree_map(
                lambda x, batch=batch: np.repeat(x, batch, axis=0), base
            ),
            strategy=jnp.full(batch, int(footstep.Strategy.FULL), jnp.int32),
            push_force_n=jnp.linspace(0.0, 1200.0, batch, dtype=jnp.float32),
            push_duration_s=jnp.full(batch, 0.1, jnp.float32),
            push_direction_rad=jnp.zeros(batch, jnp.float32),
            push_onset_s=jnp.full(batch, 0.2, jnp.float32),
            key=jax.random.split(jax.random.PRNGKey(0), batch),
        )
        med, compile_s = timing.timed(fn, env, repeats=repeats)
        rows.append(
            dict(
                batch=batch,
                episode_s=episode_s,
                ticks=cfg.n_ticks,
                run_s=med,
                rollouts_per_s=batch / med,
                env_steps_per_s=batch * cfg.n_ticks / med,
                compile_s=compile_s,
            )
        )
    return rows


def format_rows(rows) -> str:
    lines = [
        f"{'batch':>7} {'ticks':>6} {'run s':>8} {'rollouts/s':>11} {'steps/s':>10} "
        f"{'compile s':>9}"
    ]
    for r in rows:
        lines.append(
            f"{r['batch']:>7} {r['ticks']:>6} {r['run_s']:>8.3f} "
            f"{r['rollouts_per_s']:>11.1f} {r['env_steps_per_s']:>10.3e} "
            f"{r['compile_s']:>9.1f}"
        )
    return "\n".join(lines)
