"""`gaitlab bench math`: the footstep decision (Sec. V) vmapped over a batch of states and
region sets."""

import jax
import jax.numpy as jnp
import numpy as np

from gaitlab.bench import timing
from gaitlab.core import footstep, polygon
from gaitlab.humanoid import robot


def _regular_region_set(m, n, rng):
    """M random convex N-gons around a stepping-stone field ahead of the foot (host side)."""
    polys = []
    for k in range(m):
        centre = np.array([0.1 + 0.15 * (k % 4), -0.3 + 0.2 * (k // 4)])
        ang = 2 * np.pi * np.arange(n) / n + rng.uniform(0, 2 * np.pi)
        radius = rng.uniform(0.05, 0.12)
        polys.append(
            polygon.from_points(centre + radius * np.stack([np.cos(ang), np.sin(ang)], 1), n)
        )
    return polygon.stack(polys, m, n)


def _states(batch, rng):
    f32 = lambda v: jnp.asarray(v, jnp.float32)  # noqa: E731
    return footstep.StepState(
        cp_m=f32(rng.uniform([-0.05, -0.15], [0.35, 0.05], (batch, 2))),
        omega_per_s=f32(np.full(batch, 3.13)),
        foot_pos_m=f32(np.tile([0.0, -0.09], (batch, 1))),
        foot_yaw_rad=f32(rng.uniform(-0.2, 0.2, batch)),
        nominal_landing_m=f32(np.tile([0.0, 0.09], (batch, 1))),
        time_to_liftoff_s=f32(rng.uniform(0.2, 0.6, batch)),
        t_min_s=f32(np.full(batch, 0.2)),
        t_max_s=f32(np.full(batch, 2.0)),
    )


def run(batches, m_regions=16, n_vertices=8, repeats=20, strategy="full", seed=0):
    """Time one call per batch size; returns a list of row dicts."""
    rng = np.random.default_rng(seed)
    regions = _regular_region_set(m_regions, n_vertices, rng)
    support = polygon.from_points(robot.SOLE_CORNERS_M + np.array([0.0, -0.09]), n_vertices)
    params = footstep.step_params()
    code = jnp.int32(footstep.strategy_from_name(strategy))
    fn = jax.jit(jax.vmap(footstep.decide_footstep, in_axes=(None, 0, None, None, None)))
    rows = []
    for batch in batches:
        states = _states(batch, rng)
        med, compile_s = timing.timed(fn, code, states, support, regions, params, repeats=repeats)
        rows.append(
            dict(
                batch=batch,
                regions=m_regions,
                vertices=n_vertices,
                strategy=strategy,
                median_ms=1e3 * med,
                robots_per_s=batch / med,
                compile_s=compile_s,
            )
        )
    return rows


def format_rows(rows) -> str:
    lines = [f"{'batch':>7} {'M':>3} {'N':>3} {'median ms':>10} {'robots/s':>12} {'compile s':>9}"]
    for r in rows:
        lines.append(
            f"{r['batch']:>7} {r['regions']:>3} {r['vertices']:>3} "
            f"{r['median_ms']:>10.3f} {r['robots_per_s']:>12.3e} {r['compile_s']:>9.1f}"
        )
    return "\n".join(lines)
