"""Benchmark of the region builder (gaitlab.region_builder) on random stone fields.

Per batch size B: B random fields (the field generator's defaults, gap widths uniform in
0.05-0.5 m, one seed each; built on the host, at most `distinct` of them, repeated to fill the
batch) are stacked and the builder's device part, jit(vmap(stone_regions)) then
jit(vmap(surfaces)), is timed on the default JAX device in float64 (what region_sets runs)
and in float32. On the host, for the distinct layouts: the whole `region_sets` (device part
plus the shapely pipeline for the layouts with a cluster of close stones), the shapely
reference `gaitlab.sim.mjx.inputs.footholds_for` on a sample, and the layout generation itself.

    python -c "from gaitlab.bench import regions as b; print(b.format_rows(b.run([1024, 8192])))"
"""

import time

import jax
import numpy as np

from gaitlab import terrain
from gaitlab.bench import timing
from gaitlab.core import polygon
from gaitlab.humanoid import robot
from gaitlab.sim.mjx import inputs as mjx_inputs
from gaitlab.sim.mjx.scene import MjxConfig
from gaitlab.terrain import budget as terrain_budget
from gaitlab.terrain import region_builder

M_MAX, N_MAX = 16, 8


def _layouts(n: int, seed: int, config: dict):
    rng = np.random.default_rng(seed)
    k = terrain_budget.stone_count(config)
    gaps = rng.uniform(0.05, 0.5, n)
    t0 = time.perf_counter()
    layouts = [
        terrain.from_config({**config, "gap_width_m": float(g)}, k_stones=k, seed=int(s))
        for g, s in zip(gaps, rng.integers(0, 2**31, n))
    ]
    return layouts, (time.perf_counter() - t0) / n


def run(
    batches=(1024, 8192), repeats=5, distinct=1024, reference_sample=64, seed=0, config=None
) -> list[dict]:
    """Rows: one per batch and dtype for the device part (kind "device"), one per batch for the
    host side (kind "host"). Times per layout in microseconds; compile times in seconds."""
    config = dict(config or {"kind": "field"})
    layouts, gen_s = _layouts(min(distinct, max(batches)), seed, config)
    sole = tuple(float(v) for v in robot.SOLE_HALF_M)
    stone_fn = region_builder._batched_stone_regions(0.03, 0.03, sole)  # defaults of regions.py
    rows, dev = [], timing.device_name()
    for batch in batches:
        take = [layouts[i % len(layouts)] for i in range(batch)]
        stacked = terrain.stack_layouts(take)
        for dtype in ("float64", "float32"):
            with jax.enable_x64(dtype == "float64"):
                lay = terrain.Layout(
                    *(
                        np.asarray(getattr(stacked, f), dtype)
                        for f in ("top_center_m", "half_size_m", "rpy_rad")
                    ),
                    active=np.asarray(stacked.active),
                )
                out = jax.device_get(stone_fn(lay))
                sets = polygon.Polygon(
                    vertices_m=np.zeros((batch, M_MAX, N_MAX, 2), np.float32),
                    count=np.zeros((batch, M_MAX), np.int32),
                )
                m = min(M_MAX, stacked.k_stones)
                sets.vertices_m[:, :m, :4] = out.vertices_m[:, :m].astype(np.float32)
                sets.count[:, :m] = np.where(np.arange(m) < out.pieces[:, None], 4, 0)
                stone_s, stone_c = timing.timed(stone_fn, lay, repeats=repeats, to_host=True)
                surf_s, surf_c = timing.timed(
                    region_builder._batched_surfaces, sets, lay, repeats=repeats, to_host=True
                )
            rows.append(
                dict(
                    kind="device",
                    device=dev,
                    batch=batch,
                    dtype=dtype,
                    stones=int(stacked.k_stones),
                    us_per_layout=1e6 * (stone_s + surf_s) / batch,
                    stone_regions_ms=1e3 * stone_s,
                    surfaces_ms=1e3 * surf_s,
                    compile_s=stone_c + surf_c,
                    host_fraction=float(np.mean(np.any(out.host, axis=1))),
                )
            )
    n = len(layouts)
    stacked = terrain.stack_layouts(layouts)
    region_builder.region_sets(stacked, m_max=M_MAX, n_max=N_MAX, sole_half_m=sole)
    t0 = time.perf_counter()
    built = region_builder.region_sets(stacked, m_max=M_MAX, n_max=N_MAX, sole_half_m=sole)
    hybrid_s = (time.perf_counter() - t0) / n
    # the reference; imports MuJoCo

    cfg = MjxConfig(k_stones=stacked.k_stones, m_max=M_MAX, n_max=N_MAX)
    sample = layouts[:reference_sample]
    t0 = time.perf_counter()
    for lay in sample:
        mjx_inputs.footholds_for(lay, cfg)
    ref_s = (time.perf_counter() - t0) / len(sample)
    rows.append(
        dict(
            kind="host",
            device=dev,
            batch=n,
            layouts=n,
            host_fraction=float(np.mean(built.host_layouts)),
            region_sets_us_per_layout=1e6 * hybrid_s,
            shapely_us_per_layout=1e6 * ref_s,
            generate_us_per_layout=1e6 * gen_s,
        )
    )
    return rows


def format_rows(rows) -> str:
    lines = [
        f"{'device':<28} {'batch':>6} {'dtype':>7} {'us/layout':>10} {'compile s':>9} "
        f"{'host frac':>9}"
    ]
    for r in rows:
        if r["kind"] == "device":
            lines.append(
                f"{r['device'][:28]:<28} {r['batch']:>6} {r['dtype']:>7} "
                f"{r['us_per_layout']:>10.2f} {r['compile_s']:>9.2f} "
                f"{r['host_fraction']:>9.3f}"
            )
    for r in rows:
        if r["kind"] == "host":
            lines.append(
                f"host, {r['layouts']} layouts ({r['host_fraction']:.1%} with a cluster): "
                f"region_sets {r['region_sets_us_per_layout'] / 1e3:.2f} ms/layout, "
                f"shapely {r['shapely_us_per_layout'] / 1e3:.2f} ms/layout, "
                f"generating the layout {r['generate_us_per_layout'] / 1e3:.2f} ms/layout"
            )
    return "\n".join(lines)
