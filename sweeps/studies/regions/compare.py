"""Check the region builder (gaitlab.region_builder) against the shapely pipeline on random layouts.

For each terrain kind (field, path, ditch, merged), N random layouts: gap widths uniform in
[0.05, 0.5] m and the generator's sizes drawn around their defaults (fields with random seeds,
tilts and top heights). Each layout's footholds are built by `region_builder.region_sets` and by
the reference, `mjx_sim.footholds_for` (regions.region_set and the regions' surfaces), and
compared:

* union: the union of the regions has the same area within 1e-6 m^2, and the symmetric
  difference of the two unions has less area than that;
* points: P random points farther than --eps from both unions' boundaries are inside one union
  exactly when inside the other;
* convex: every region of the builder is strictly convex and counter-clockwise;
* surface: at the points inside both, the region under the point gives the same surface height
  (within 1e-6 m) and normal (within 1e-6);
* budget: the reference needs no more regions or vertices than gaitlab.terrain_budget allows.

It also counts layouts whose sets are equal to the last bit and those built by the shapely
fallback (a cluster of close stones), and times both. Exits 1 when a check fails.

    PYTHONPATH=$PWD python sweeps/studies/regions/compare.py --layouts 1000
"""

import argparse
import math
import sys
import time

import numpy as np
import shapely

from gaitlab import terrain
from gaitlab.core import polygon
from gaitlab.humanoid import robot
from gaitlab.sim.mjx import inputs as mjx_inputs
from gaitlab.sim.mjx.scene import MjxConfig
from gaitlab.terrain import budget as terrain_budget
from gaitlab.terrain import region_builder

KINDS = ("field", "path", "ditch", "merged")
AREA_TOL_M2 = 1e-6
SURFACE_TOL_M = 1e-6
K_STONES, M_MAX, N_MAX = 24, 48, 16  # room for any layout here; the budget is checked apart


def random_config(kind: str, rng: np.random.Generator) -> tuple[dict, int]:
    """A random [terrain] table of one kind (with gap_width_m) and a seed."""
    gap = float(rng.uniform(0.05, 0.5))
    if kind == "field":
        tilt = float(rng.uniform(0.0, math.radians(20.0)))
        h = float(rng.uniform(0.0, 0.1))
        config = dict(
            n_rows=int(rng.integers(1, 6)),
            stones_per_row=int(rng.integers(1, 5)),
            max_tilt_rad=tilt,
            max_yaw_rad=float(rng.uniform(0.0, math.radians(30.0))),
            height_range_m=[-h, h],
        )
    elif kind == "path":
        config = dict(
            n_stones=int(rng.integers(1, 9)),
            stone_length_m=float(rng.uniform(0.2, 0.45)),
            stone_width_m=float(rng.uniform(0.2, 0.45)),
            lateral_stagger_m=float(rng.uniform(0.0, 0.4)),
            top_height_m=float(rng.uniform(-0.1, 0.1)),
        )
    elif kind == "ditch":
        config = dict(
            near_length_m=float(rng.uniform(0.5, 2.0)),
            far_length_m=float(rng.uniform(0.5, 2.0)),
            width_m=float(rng.uniform(0.4, 2.0)),
            top_height_m=float(rng.uniform(-0.1, 0.1)),
        )
    else:
        config = dict(
            n_blocks=int(rng.integers(1, 7)),
            joint_m=float(rng.uniform(0.0, 0.1)),
            step_m=float(rng.uniform(0.0, 0.2)),
            block_length_m=float(rng.uniform(0.3, 0.5)),
            block_width_m=float(rng.uniform(0.15, 0.3)),
        )
    return {"kind": kind, "gap_width_m": gap, **config}, int(rng.integers(0, 2**31 - 1))


def _union(verts, counts):
    polys = [
        shapely.Polygon(np.asarray(verts[i, :c], np.float64))
        for i, c in enumerate(counts)
        if c >= 3
    ]
    return shapely.union_all(polys) if polys else shapely.Polygon()


def _convex(verts, counts) -> bool:
    for i, c in enumerate(counts):
        if c == 0:
            continue
        v = np.asarray(verts[i, :c], np.float64)
        e = np.roll(v, -1, axis=0) - v
        turn = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
        if c < 3 or not np.all(turn > 0):
            return False
    return True


def _surface_z(footholds, points):
    """(surface height, unit normal) under each point: the first region containing it, its
    plane through top_z_m at the centroid with its normal (controller.landing_pose)."""
    verts, counts = np.asarray(footholds.regions.vertices_m), np.asarray(footholds.regions.count)
    region = np.full(len(points), -1)
    for i in range(len(counts) - 1, -1, -1):
        if counts[i] >= 3:
            poly = shapely.Polygon(np.asarray(verts[i, : counts[i]], np.float64))
            region[shapely.contains_xy(poly, points[:, 0], points[:, 1])] = i
    z = np.full(len(points), np.nan)
    normal = np.full((len(points), 3), np.nan)
    for i in np.unique(region[region >= 0]):
        at = region == i
        centroid = verts[i, : counts[i]].mean(axis=0).astype(np.float64)
        n = np.asarray(footholds.normal[i], np.float64)
        d = points[at] - centroid
        z[at] = footholds.top_z_m[i] - (n[0] * d[:, 0] + n[1] * d[:, 1]) / n[2]
        normal[at] = n
    return z, normal


def compare_layout(layout, built_i, ref, rng, n_points: int, eps_m: float) -> dict:
    """The checks of one layout (built_i: the builder's Footholds-like row, ref: reference)."""
    v, c = built_i.regions.vertices_m, built_i.regions.count
    rv, rc = ref.regions.vertices_m, ref.regions.count
    mine, theirs = _union(v, c), _union(rv, rc)
    out = dict(
        union=abs(mine.area - theirs.area) <= AREA_TOL_M2
        and mine.symmetric_difference(theirs).area <= AREA_TOL_M2
    )
    corners = terrain.footholds_m(layout)[np.asarray(layout.active)].reshape(-1, 2)
    lo, hi = corners.min(axis=0) - 0.05, corners.max(axis=0) + 0.05
    pts = rng.uniform(lo, hi, (n_points, 2))
    if not theirs.is_empty:  # half the points where the regions are
        x0, y0, x1, y1 = theirs.bounds
        pts[: n_points // 2] = rng.uniform([x0, y0], [x1, y1], (n_points // 2, 2))
    far = np.ones(len(pts), bool)
    for u in (mine, theirs):
        if not u.is_empty:
            far &= shapely.distance(u.boundary, shapely.points(pts)) > eps_m
    pts = pts[far]
    inside_mine = shapely.contains_xy(mine, pts[:, 0], pts[:, 1]) if len(pts) else np.zeros(0, bool)
    inside_theirs = (
        shapely.contains_xy(theirs, pts[:, 0], pts[:, 1]) if len(pts) else np.zeros(0, bool)
    )
    out["points"] = bool(np.array_equal(inside_mine, inside_theirs))
    out["convex"] = _convex(v, c)
    both = pts[inside_mine & inside_theirs]
    z_mine, n_mine = _surface_z(built_i, both)
    z_ref, n_ref = _surface_z(ref, both)
    out["surface"] = bool(
        np.all(np.abs(z_mine - z_ref) <= SURFACE_TOL_M)
        and np.all(np.abs(n_mine - n_ref) <= SURFACE_TOL_M)
    )
    out["bitwise"] = (
        np.array_equal(v, rv)
        and np.array_equal(c, rc)
        and np.array_equal(built_i.top_z_m, ref.top_z_m)
        and np.array_equal(built_i.normal, ref.normal)
    )
    same_shape = np.array_equal(c, rc)
    out["max_vertex_diff_m"] = (
        float(np.max(np.abs(v.astype(np.float64) - rv))) if same_shape else math.inf
    )
    return out


class _Row:
    def __init__(self, regions, top_z_m, normal):
        self.regions, self.top_z_m, self.normal = regions, top_z_m, normal


def run_kind(
    kind: str, n_layouts: int, n_points: int, eps_m: float, seed: int, batch: int = 256
) -> dict:
    """All checks on n_layouts random layouts of one kind; counts of passes and timings."""
    rng = np.random.default_rng([seed, KINDS.index(kind)])
    configs = [random_config(kind, rng) for _ in range(n_layouts)]
    layouts = [terrain.from_config(cfg, k_stones=K_STONES, seed=s) for cfg, s in configs]
    mcfg = MjxConfig(k_stones=K_STONES, m_max=M_MAX, n_max=N_MAX)
    size = min(batch, n_layouts)

    def build(chunk):  # padded to one batch size, so that it compiles once
        chunk = chunk + chunk[-1:] * (size - len(chunk))
        return region_builder.region_sets(
            terrain.stack_layouts(chunk), m_max=M_MAX, n_max=N_MAX, sole_half_m=robot.SOLE_HALF_M
        )

    build(layouts[:size])
    t0 = time.perf_counter()
    built, host = [], []
    for start in range(0, n_layouts, size):
        n = len(layouts[start : start + size])
        b = build(layouts[start : start + size])
        host += list(b.host_layouts[:n])
        built += [
            _Row(
                polygon.Polygon(b.regions.vertices_m[j], b.regions.count[j]),
                b.top_z_m[j],
                b.normal[j],
            )
            for j in range(n)
        ]
    builder_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    refs = [mjx_inputs.footholds_for(lay, mcfg) for lay in layouts]
    ref_s = time.perf_counter() - t0
    totals = dict(union=0, points=0, convex=0, surface=0, bitwise=0, budget=0)
    worst_diff = 0.0
    for (cfg, _), lay, mine, ref in zip(configs, layouts, built, refs):
        r = compare_layout(lay, mine, ref, rng, n_points, eps_m)
        for name in ("union", "points", "convex", "surface", "bitwise"):
            totals[name] += bool(r[name])
        worst_diff = max(worst_diff, r["max_vertex_diff_m"])
        table = {key: value for key, value in cfg.items() if key != "gap_width_m"}
        need = terrain_budget.budget(table, [cfg["gap_width_m"]])
        counts = np.asarray(ref.regions.count)
        totals["budget"] += bool(np.sum(counts > 0) <= need.m_max and counts.max() <= need.n_max)
    return dict(
        kind=kind,
        layouts=n_layouts,
        host=int(np.sum(host)),
        worst_vertex_diff_m=worst_diff,
        builder_ms=1e3 * builder_s / n_layouts,
        reference_ms=1e3 * ref_s / n_layouts,
        **totals,
    )


def format_rows(rows) -> str:
    head = (
        f"{'kind':<7} {'layouts':>7} {'host':>5} {'union':>6} {'points':>6} {'convex':>6} "
        f"{'surface':>7} {'budget':>6} {'bitwise':>7} {'max |dv| m':>10} "
        f"{'builder ms':>10} {'shapely ms':>10}"
    )
    lines = [head]
    for r in rows:
        lines.append(
            f"{r['kind']:<7} {r['layouts']:>7} {r['host']:>5} {r['union']:>6} "
            f"{r['points']:>6} {r['convex']:>6} {r['surface']:>7} {r['budget']:>6} "
            f"{r['bitwise']:>7} {r['worst_vertex_diff_m']:>10.2e} "
            f"{r['builder_ms']:>10.2f} {r['reference_ms']:>10.2f}"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--layouts", type=int, default=1000, help="random layouts per kind (1000)")
    p.add_argument("--points", type=int, default=2000, help="random points per layout (2000)")
    p.add_argument(
        "--eps",
        type=float,
        default=1e-6,
        help="points closer than this to a boundary are skipped [m] (1e-6)",
    )
    p.add_argument("--kinds", nargs="+", default=list(KINDS), choices=KINDS)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    rows = [run_kind(kind, args.layouts, args.points, args.eps, args.seed) for kind in args.kinds]
    print(format_rows(rows))
    checks = ("union", "points", "convex", "surface", "budget")
    failed = [(r["kind"], c) for r in rows for c in checks if r[c] != r["layouts"]]
    print("all checks pass" if not failed else f"FAILED: {failed}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
