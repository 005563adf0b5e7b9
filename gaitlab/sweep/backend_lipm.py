"""Sweep backend `lipm` (gaitlab.sweep.backends): batches of pendulum rollouts of
`gaitlab.sim.pendulum`, one region set per row."""

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np

from gaitlab import terrain
from gaitlab.core import polygon
from gaitlab.sim import pendulum, sharding
from gaitlab.sim.pendulum import LipmInputs
from gaitlab.sweep import grid
from gaitlab.terrain import budget as terrain_budget
from gaitlab.terrain import region_builder


def region_sets(
    cfg: pendulum.LipmConfig, layout_config: dict, gap_widths_m, seeds, k_stones: int = 16
) -> polygon.Polygon:
    """Padded region sets (B, M, N, 2) for each rollout's layout (host side, cached per layout).

    The regions are those of the humanoid (`regions.region_set` eroded by the sole), so the two
    backends decide on the same regions.
    """
    layouts = grid.row_layouts(layout_config, gap_widths_m, seeds, k_stones=k_stones)
    # Region builder: the distinct layouts' sets at once (gaitlab.region_builder, the sets of
    # regions.region_set; separated stones built on the device, the rest by shapely).
    index = {}
    for layout in layouts:
        index.setdefault(id(layout), (len(index), layout))
    built = region_builder.region_sets(
        terrain.stack_layouts([lay for _, lay in index.values()]),
        m_max=cfg.m_max,
        n_max=cfg.n_max,
        sole_half_m=pendulum.SOLE_HALF_M,
        with_surfaces=False,
    ).regions
    rows = np.array([index[id(layout)][0] for layout in layouts], np.int64)
    return polygon.Polygon(vertices_m=built.vertices_m[rows], count=built.count[rows])


@functools.lru_cache(maxsize=8)
def config_for(episode_s: float, m_max: int = 8, n_max: int = 8) -> pendulum.LipmConfig:
    """The backend's configuration for a sweep spec's episode length and region set size."""
    return pendulum.LipmConfig(episode_s=episode_s, m_max=m_max, n_max=n_max)


def spec_config(spec) -> tuple[pendulum.LipmConfig, int]:
    """(config, stone pool size) of a spec: region set and pool sized by gaitlab.terrain.budget
    (the defaults where its layouts fit them)."""
    k, m, n = terrain_budget.sizes(spec.terrain_config, spec.gap_width_m)
    return config_for(spec.episode_s, m, n), k


def run_batch(spec, cells) -> dict:
    """Sweep backend interface (gaitlab.sweep.backends): one batch of cells -> per-rollout
    results."""
    cfg, k_stones = spec_config(spec)
    ids = cells["rollout_id"]
    regs = region_sets(
        cfg,
        spec.terrain_config,
        cells["gap_width_m"],
        grid.layout_seeds(spec.seed, ids),
        k_stones=k_stones,
    )
    f32 = lambda x: jnp.asarray(x, jnp.float32)  # noqa: E731
    env = LipmInputs(
        regions=regs,
        strategy=jnp.asarray(cells["strategy"], jnp.int32),
        push_force_n=f32(cells["push_force_n"]),
        push_duration_s=f32(cells["push_duration_s"]),
        push_direction_rad=f32(np.deg2rad(cells["push_direction_deg"])),
        push_onset_s=f32(cells["push_onset_s"]),
        key=jax.vmap(grid.rollout_key, in_axes=(None, 0))(spec.seed, jnp.asarray(ids)),
    )
    return pendulum.batched_rollout(cfg)(sharding.shard_rows(env))


def compile_info(spec) -> dict:
    cfg, _ = spec_config(spec)
    return dict(dataclasses.asdict(cfg), n_ticks=cfg.n_ticks, model="LIPM with flywheel")


def gait_timing(spec) -> tuple[float, float, float]:
    """Sweep backend interface: the pendulum's nominal step timing, (initial_shift_s,
    single_support_s, double_support_s): its first swing starts at t = 0 and each step is
    step_time_s of single support (no double support)."""
    cfg, _ = spec_config(spec)
    return 0.0, cfg.step_time_s, 0.0
