"""Steppable regions: closing, shrink, convex partition, padded region sets, reachable regions."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from gaitlab import terrain
from gaitlab.core import polygon
from gaitlab.terrain import regions

K = 24
M_MAX, N_MAX = 16, 8

L_SHAPE = shapely.Polygon([(0, 0), (0.6, 0), (0.6, 0.3), (0.3, 0.3), (0.3, 0.6), (0, 0.6)])
U_SHAPE = shapely.Polygon(
    [(0, 0), (0.9, 0), (0.9, 0.6), (0.6, 0.6), (0.6, 0.3), (0.3, 0.3), (0.3, 0.6), (0, 0.6)]
)
RING = shapely.box(0, 0, 0.9, 0.9).difference(shapely.box(0.3, 0.3, 0.6, 0.6))


def assert_exact_convex_cover(pieces, target, tol=1e-9):
    """Pieces are convex, disjoint up to boundaries, and their union is the target."""
    polys = [shapely.Polygon(p) for p in pieces]
    for p, poly in zip(pieces, polys):
        assert poly.is_valid and poly.exterior.is_ccw
        assert poly.convex_hull.area == pytest.approx(poly.area, abs=tol)
        polygon.from_points(p, len(p))  # raises unless in strictly convex position
    union = shapely.union_all(polys)
    assert union.symmetric_difference(target).area < tol
    assert sum(p.area for p in polys) == pytest.approx(target.area, abs=tol)


@pytest.mark.parametrize("shape, n_pieces", [(L_SHAPE, 2), (U_SHAPE, 3), (RING, 4)])
def test_partition_of_l_u_and_ring_is_exact_minimal_and_fat(shape, n_pieces):
    pieces = regions.convex_partition(shape)
    assert_exact_convex_cover(pieces, shape)
    assert len(pieces) == n_pieces
    assert min(regions.min_width_m(p) for p in pieces) >= 0.3 - 1e-9


def test_closing_merges_close_blocks_into_one_nonconvex_foothold():
    lay = terrain.merged_stones(0.2, k_stones=K, n_blocks=4, joint_m=0.02)
    merged = regions.steppable_area(lay)
    apart = regions.steppable_area(lay, closing_m=0.0)
    assert len(merged.geoms) == 2 and len(apart.geoms) == 5  # platform + blocks
    staircase = max(merged.geoms, key=lambda g: len(g.exterior.coords))
    assert staircase.convex_hull.area > staircase.area + 0.01  # non-convex
    pieces = regions.convex_partition(staircase)
    assert_exact_convex_cover(pieces, staircase)
    assert len(pieces) <= 5
    assert min(regions.min_width_m(p) for p in pieces) >= regions.SLIVER_WIDTH_M


def test_shrink_moves_every_edge_in_by_the_margin():
    lay = terrain.ditch(0.35, k_stones=K, near_length_m=1.0, width_m=1.2)
    near = min(regions.steppable_area(lay, margin_m=0.03).geoms, key=lambda g: g.bounds[0])
    np.testing.assert_allclose(
        near.bounds,
        [terrain.EDGE_X_M - 1.0 + 0.03, -0.57, terrain.EDGE_X_M - 0.03, 0.57],
        atol=1e-12,
    )


def test_shrunk_l_keeps_a_sharp_inner_corner():
    shrunk = L_SHAPE.buffer(-0.03, join_style="mitre")
    lay = terrain.make_layout(
        [[0.3, 0.15, 0], [0.15, 0.45, 0]], [[0.3, 0.15, 0.1], [0.15, 0.15, 0.1]], k_stones=2
    )
    area = regions.steppable_area(lay, closing_m=0.0)
    assert len(area.geoms) == 1
    assert area.symmetric_difference(shrunk).area < 1e-12
    assert len(area.geoms[0].exterior.coords) == 7  # 6 straight-edged corners, no arcs


@settings(max_examples=20, deadline=None)
@given(gap=st.floats(0.0, 0.1), seed=st.integers(0, 2**31 - 1))
def test_random_fields_partition_exactly_and_drop_only_slivers(gap, seed):
    lay = terrain.stone_field(
        gap, seed, k_stones=K, n_rows=4, stones_per_row=3, lateral_gap_range_m=(0.0, 0.08)
    )
    area = regions.steppable_area(lay)
    all_pieces = [p for part in area.geoms for p in regions.convex_partition(part)]
    assert_exact_convex_cover(all_pieces, area)
    kept = regions.convex_pieces(lay)
    dropped = [p for p in all_pieces if regions.min_width_m(p) < regions.SLIVER_WIDTH_M]
    assert len(kept) + len(dropped) == len(all_pieces)
    assert all(regions.min_width_m(p) >= regions.SLIVER_WIDTH_M for p in kept)
    union = shapely.union_all([shapely.Polygon(p) for p in kept])
    assert union.difference(area).area < 1e-9
    assert area.area - union.area == pytest.approx(
        sum(shapely.Polygon(p).area for p in dropped), abs=1e-9
    )


def test_region_set_is_padded_and_ordered():
    lay = terrain.stone_path(0.2, k_stones=K, n_stones=4)
    rs = regions.region_set(lay, m_max=M_MAX, n_max=N_MAX)
    assert rs.vertices_m.shape == (M_MAX, N_MAX, 2) and rs.count.shape == (M_MAX,)
    assert rs.count.tolist() == [4] * 5 + [0] * (M_MAX - 5)
    centres_x = [float(np.mean(rs.vertices_m[i, :4, 0])) for i in range(5)]
    assert centres_x == sorted(centres_x)
    areas = jax.vmap(polygon.area)(rs)
    np.testing.assert_allclose(areas[:5], [0.74 * 0.74] + [0.24 * 0.24] * 4, rtol=1e-5)


def test_region_set_names_the_limit_it_exceeds():
    lay = terrain.stone_path(0.2, k_stones=K, n_stones=4)
    with pytest.raises(ValueError, match="m_max: the layout's steppable area has 5 convex"):
        regions.region_set(lay, m_max=4, n_max=N_MAX)
    with pytest.raises(ValueError, match="n_max: convex piece 0 has 4 vertices"):
        regions.region_set(lay, m_max=M_MAX, n_max=3)
    with pytest.raises(ValueError, match="margin_m"):
        regions.region_set(lay, m_max=M_MAX, n_max=N_MAX, margin_m=-0.01)


@pytest.fixture(scope="module")
def reachable():
    return jax.jit(jax.vmap(regions.reachable_regions, in_axes=(None, 0, 0, 0, None)))


def shapely_rect(xy, yaw, left, reach):
    side = 1.0 if left else -1.0
    ys = sorted([side * reach.y_min_m, side * reach.y_max_m])
    rect = shapely.box(reach.x_min_m, ys[0], reach.x_max_m, ys[1])
    rect = shapely.affinity.rotate(rect, yaw, origin=(0, 0), use_radians=True)
    return shapely.affinity.translate(rect, *xy)


@pytest.mark.slow
def test_reachable_regions_match_shapely_intersections(reachable):
    lay = terrain.merged_stones(0.15, k_stones=K, n_blocks=4)
    rs = regions.region_set(lay, m_max=M_MAX, n_max=N_MAX)
    pieces = regions.convex_pieces(lay)
    reach = regions.ReachableRect()
    rng = np.random.default_rng(1)
    n = 12
    xy = np.stack([rng.uniform(-0.2, 0.7, n), rng.uniform(-0.4, 0.4, n)], 1).astype(np.float32)
    yaw = rng.uniform(-0.6, 0.6, n).astype(np.float32)
    left = np.arange(n) % 2 == 0
    out = reachable(rs, xy, yaw, left, reach)
    assert out.vertices_m.shape == (n, M_MAX, N_MAX + 4, 2)
    areas = np.asarray(jax.vmap(jax.vmap(polygon.area))(out))
    for e in range(n):
        rect = shapely_rect(xy[e], yaw[e], left[e], reach)
        want = [shapely.Polygon(p).intersection(rect).area for p in pieces]
        want += [0.0] * (M_MAX - len(pieces))
        np.testing.assert_allclose(areas[e], want, atol=1e-5)
        empty = np.asarray(out.count[e]) == 0
        assert np.all(np.asarray(want)[empty] < 1e-5)
    assert np.any(out.count == 0) and np.any(out.count > 0)


def test_reachable_rectangle_mirrors_for_the_right_foot(reachable):
    reach = regions.ReachableRect()
    left = regions.reachable_rect(jnp.zeros(2), 0.0, True, reach)
    right = regions.reachable_rect(jnp.zeros(2), 0.0, False, reach)
    assert float(polygon.area(left)) == pytest.approx(0.9 * 0.3, rel=1e-6)
    assert float(jnp.min(left.vertices_m[:, 1])) == pytest.approx(0.15)
    assert float(jnp.max(right.vertices_m[:, 1])) == pytest.approx(-0.15)
    assert float(polygon.area(right)) > 0  # still counter-clockwise


@pytest.mark.slow
def test_padding_does_not_change_the_reachable_regions():
    lay = terrain.merged_stones(0.15, k_stones=K, n_blocks=4)
    xy, yaw = jnp.array([0.5, -0.1]), jnp.array(0.2)
    small = regions.region_set(lay, m_max=M_MAX, n_max=N_MAX)
    big = regions.region_set(lay, m_max=M_MAX + 4, n_max=N_MAX + 5)
    areas = jax.jit(lambda rs: jax.vmap(polygon.area)(regions.reachable_regions(rs, xy, yaw, True)))
    a, b = areas(small), areas(big)
    np.testing.assert_allclose(b[:M_MAX], a, atol=1e-7)
    np.testing.assert_array_equal(b[M_MAX:], 0.0)
    assert float(jnp.sum(a)) > 0.01


def test_sole_erosion_keeps_the_whole_sole_on_the_footholds():
    """erode_by_rectangle: a point is in the eroded area iff its sole rectangle is in the area."""
    import shapely as shp

    rng = np.random.default_rng(7)
    area = shp.union_all(
        [
            shp.box(0, 0, 1.0, 0.4),
            shp.box(0.6, 0.0, 0.9, 1.2),
            shp.Polygon([(1.2, 0), (1.8, 0.2), (1.5, 0.9)]),
        ]
    )
    hx, hy = 0.105, 0.065
    eroded = regions.erode_by_rectangle(area, hx, hy)
    for x, y in rng.uniform([-0.1, -0.1], [1.9, 1.3], (400, 2)):
        sole = shp.box(x - hx, y - hy, x + hx, y + hy)
        margin = min(area.boundary.distance(shp.Point(x, y)), 1.0)
        if abs(eroded.boundary.distance(shp.Point(x, y))) < 1e-9 or margin < 1e-9:
            continue
        assert eroded.contains(shp.Point(x, y)) == area.buffer(1e-12).contains(sole)
    with pytest.raises(ValueError, match="sole_half_m"):
        regions.erode_by_rectangle(area, -0.1, 0.0)


def test_ditch_regions_with_the_sole_end_a_half_sole_before_the_edge():
    layout = terrain.ditch(0.35, k_stones=4)
    pieces = regions.convex_pieces(layout, sole_half_m=(0.105, 0.065))
    xs = sorted((p[:, 0].min(), p[:, 0].max()) for p in pieces)
    assert xs[0][1] == pytest.approx(terrain.EDGE_X_M - regions.SHRINK_MARGIN_M - 0.105, abs=1e-6)
    assert xs[1][0] == pytest.approx(
        terrain.EDGE_X_M + 0.35 + regions.SHRINK_MARGIN_M + 0.105, abs=1e-6
    )


def test_a_gap_the_closing_joins_is_straddled_only_with_every_sole_corner_on_a_foothold():
    """A 0.05 m ditch is closed (< 2 CLOSING_M), yet each landing point of the region set keeps
    the four corner contacts of the sole on the shrunk, unclosed footholds: near ground, a strip
    with the heel before the ditch and the toe beyond it, far ground."""
    gap, hx, hy = 0.05, 0.105, 0.065
    layout = terrain.ditch(gap, k_stones=2)
    pieces = regions.convex_pieces(layout, sole_half_m=(hx, hy))
    near_end = terrain.EDGE_X_M - regions.SHRINK_MARGIN_M
    far_start = terrain.EDGE_X_M + gap + regions.SHRINK_MARGIN_M
    xs = sorted((p[:, 0].min(), p[:, 0].max()) for p in pieces)
    assert len(xs) == 3
    np.testing.assert_allclose(
        [xs[0][1], xs[1][0], xs[1][1], xs[2][0]],
        [near_end - hx, far_start - hx, near_end + hx, far_start + hx],
        atol=1e-6,
    )
    ground = shapely.union_all(terrain.foothold_polygons(layout)).buffer(
        -regions.SHRINK_MARGIN_M + 1e-9, join_style="mitre"
    )
    area = shapely.union_all([shapely.Polygon(p) for p in pieces])
    rng = np.random.default_rng(3)
    x0, y0, x1, y1 = area.bounds
    for x, y in rng.uniform([x0, y0], [x1, y1], (2000, 2)):
        if area.contains(shapely.Point(x, y)):
            corners = shapely.MultiPoint(
                [(x + sx * hx, y + sy * hy) for sx in (-1, 1) for sy in (-1, 1)]
            )
            assert ground.contains(corners), (x, y)
