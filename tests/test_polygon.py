"""gaitlab.polygon against shapely and float64 NumPy references (Eq. 15-17, Fig. 2)."""

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import shapely.geometry as sg
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from gaitlab.core import polygon as P
from gaitlab.humanoid.support import SAFE_SOLE_HALF_M

pytestmark = pytest.mark.usefixtures("x64")

N_MAX = 8
project = jax.jit(P.project)
distance = jax.jit(P.distance)
contains = jax.jit(P.contains)
intersect = jax.jit(P.intersect)
shrink = jax.jit(P.shrink)
area = jax.jit(P.area)
wedge = jax.jit(P.wedge_edge)

coord = st.floats(-2.0, 2.0, allow_nan=False, width=64)
point_st = st.tuples(coord, coord)
cloud_st = st.lists(point_st, min_size=3, max_size=N_MAX)


def convex(points, n_max=N_MAX):
    """Polygon from the hull of random points; skips degenerate draws."""
    pts = np.asarray(points, np.float64)
    try:
        hull = ConvexHull(pts)
    except Exception:
        assume(False)
    assume(hull.volume > 1e-3)
    return P.from_points(pts[hull.vertices], n_max, np.float64)


def shp(poly):
    return sg.Polygon(np.asarray(poly.vertices_m)[: int(poly.count)])


@pytest.mark.slow
@given(cloud_st, point_st)
def test_contains_matches_shapely(points, q):
    poly = convex(points)
    ref = shp(poly)
    assume(ref.exterior.distance(sg.Point(q)) > 1e-9)  # exact boundary cases tested below
    assert bool(contains(poly, jnp.asarray(q))) == ref.contains(sg.Point(q))


@pytest.mark.slow
@given(cloud_st, point_st)
def test_projection_matches_shapely(points, q):
    poly = convex(points)
    ref = shp(poly)
    res = project(poly, jnp.asarray(q))
    assert float(res.distance_m) == pytest.approx(ref.distance(sg.Point(q)), abs=1e-9)
    assert float(distance(poly, jnp.asarray(q))) == pytest.approx(float(res.distance_m), abs=1e-12)
    if not ref.contains(sg.Point(q)):
        near = np.asarray(
            sg.Point(q)
            .__class__(ref.exterior.interpolate(ref.exterior.project(sg.Point(q))))
            .coords[0]
        )
        np.testing.assert_allclose(np.asarray(res.point_m), near, atol=1e-9)
        assert ref.exterior.distance(sg.Point(np.asarray(res.point_m))) < 1e-9
    # Idempotent (footstep's Fig. 5(b) projects the CCR centre once, relying on it).
    np.testing.assert_allclose(
        np.asarray(project(poly, res.point_m).point_m), np.asarray(res.point_m), atol=1e-12
    )


@given(cloud_st, point_st)
def test_wedge_search_matches_brute_force(points, q):
    poly = convex(points)
    verts = np.asarray(poly.vertices_m)[: int(poly.count)]
    pc = verts.mean(axis=0)
    ang = lambda v: np.mod(np.arctan2(v[1], v[0]) - np.arctan2(*(verts[0] - pc)[::-1]), 2 * np.pi)
    aq = ang(np.asarray(q) - pc)
    angles = [ang(v - pc) for v in verts]
    assume(min(abs(aq - a) for a in angles) > 1e-9)
    expected = max(k for k, a in enumerate(angles) if a <= aq)
    assert int(wedge(poly, jnp.asarray(q))) == expected


compact = jax.jit(P._compact, static_argnums=2)


@given(st.lists(st.booleans(), min_size=2 * N_MAX, max_size=2 * N_MAX))
def test_compact_keeps_the_kept_rows_in_order(keep):
    """The clip's compaction against NumPy's boolean indexing: the kept rows first, in order,
    at most N_MAX of them, padded with the last kept one; count = how many were kept."""
    points = np.arange(4 * N_MAX, dtype=np.float64).reshape(2 * N_MAX, 2)
    out, count = compact(jnp.asarray(points), jnp.asarray(keep), N_MAX)
    kept = points[np.asarray(keep)][:N_MAX]
    assert int(count) == len(kept)
    if len(kept):
        expected = np.concatenate([kept, np.repeat(kept[-1:], N_MAX - len(kept), axis=0)])
        np.testing.assert_array_equal(np.asarray(out), expected)


hull_of_translates = jax.jit(P.hull_of_translates, static_argnums=2)
# The translate's offset: one component of at least 1 cm, the other 0 (a tie: d . n = 0 for two
# of a rectangle's edges), a micrometre at most (a near-tie), or anything; or no offset at all.
main_st = st.floats(0.01, 0.6) | st.floats(-0.6, -0.01)
other_st = st.just(0.0) | st.floats(-1e-6, 1e-6) | st.floats(-0.6, 0.6)
offset_st = st.just((0.0, 0.0)) | st.tuples(main_st, other_st) | st.tuples(other_st, main_st)


@pytest.mark.slow
@given(
    st.lists(point_st, min_size=3, max_size=4),
    st.floats(-5.0, 5.0),
    st.floats(-5.0, 5.0),
    offset_st,
    st.booleans(),
)
def test_hull_of_translates_matches_scipy(points, x, y, offset, rectangle):
    """The closed-form hull of a convex polygon (a sole's rectangle, or up to 4 random
    vertices) and its translate against scipy's hull of all the points, in float32 as the
    controller runs it and metres from the origin as a walk goes (the gift wrapping it replaced
    lost such hulls where both soles had the same x): the same area and vertices (a near-tie
    may drop nearly collinear ones that scipy keeps), valid, every vertex an input point,
    strictly convex, starting at the lowest x (to float32's resolution of x * 1e6 + y), padded
    with the last vertex."""
    if rectangle:
        hx, hy = SAFE_SOLE_HALF_M
        a = np.asarray([[x - hx, y - hy], [x + hx, y - hy], [x + hx, y + hy], [x - hx, y + hy]])
    else:
        poly = convex(points, 4)
        a = np.asarray(poly.vertices_m[: int(poly.count)]) + [x, y]
    a = a.astype(np.float32)
    b = a + np.asarray(offset, np.float32)
    hull = hull_of_translates(jnp.asarray(a), jnp.asarray(b), N_MAX)
    n = int(hull.count)
    v = np.asarray(hull.vertices_m, np.float64)
    points64 = np.concatenate([a, b]).astype(np.float64)
    ref = ConvexHull(points64)
    near_tie = 0 < min(abs(offset[0]), abs(offset[1])) < 1e-5
    assert n == len(ref.vertices) or (near_tie and len(ref.vertices) - 2 <= n)
    assert P._shoelace(v[:n]) == pytest.approx(ref.volume, rel=1e-4)
    assert int(P.validity(hull)) == P.POLY_OK
    assert all(np.any(np.all(points64 == p, axis=1)) for p in v)
    np.testing.assert_array_equal(v[n:], np.repeat(v[n - 1 : n], N_MAX - n, axis=0))
    e = np.roll(v[:n], -1, axis=0) - v[:n]
    f = np.roll(e, -1, axis=0)
    assert np.all(e[:, 0] * f[:, 1] - e[:, 1] * f[:, 0] > 0)
    assert v[0, 0] - np.min(v[:n, 0]) <= 1e-6 * (1 + np.max(np.abs(v[:n, 0])))


@pytest.mark.slow
@given(cloud_st, cloud_st)
def test_intersection_area_matches_shapely(a_points, b_points):
    a, b = convex(a_points), convex(b_points)
    ref_shape = shp(a).intersection(shp(b))
    out = intersect(a, b)
    assert out.n_max == 2 * N_MAX
    got = float(area(out))
    # Vertices closer than MERGE_EPS_M are merged: slivers thinner than that may vanish.
    assert got == pytest.approx(ref_shape.area, abs=1e-9 + ref_shape.length * P.MERGE_EPS_M)
    if int(out.count) > 0:
        assert P.validity(out) == P.POLY_OK
        verts = np.asarray(out.vertices_m)[: int(out.count)]
        assert _is_convex_ccw(verts)


def _halfplane_reference_area(verts, margin):
    """Float64 erosion by brute force: vertices of the shifted half-plane arrangement."""
    e = np.roll(verts, -1, axis=0) - verts
    n = np.stack([e[:, 1], -e[:, 0]], 1) / np.linalg.norm(e, axis=1, keepdims=True)
    c = np.sum(n * verts, axis=1) - margin
    corners = []
    for i, j in itertools.combinations(range(len(verts)), 2):
        m = np.stack([n[i], n[j]])
        if abs(np.linalg.det(m)) < 1e-12:
            continue
        x = np.linalg.solve(m, [c[i], c[j]])
        if np.all(n @ x <= c + 1e-12):
            corners.append(x)
    if len(corners) < 3:
        return 0.0
    try:
        return ConvexHull(np.asarray(corners)).volume
    except Exception:
        return 0.0


@given(cloud_st, st.floats(0.0, 0.6))
def test_shrink_matches_halfplane_reference(points, margin):
    poly = convex(points)
    verts = np.asarray(poly.vertices_m)[: int(poly.count)]
    out = shrink(poly, margin)
    # Clipping merges vertices within MERGE_EPS_M (polygon._clip_halfplane); each merge may drop a
    # sliver of at most MERGE_EPS_M x diameter / 2 (e.g. a vertex 1e-7 m off a 1 m edge).
    diameter = max(np.linalg.norm(a - b) for a in verts for b in verts)
    merged = N_MAX * P.MERGE_EPS_M * diameter / 2
    assert float(area(out)) == pytest.approx(
        _halfplane_reference_area(verts, margin), abs=1e-8 + merged
    )
    if int(out.count):
        pts = np.asarray(out.vertices_m)[: int(out.count)]
        # Every vertex of the eroded polygon is at least `margin` inside the original.
        assert min(shp(poly).exterior.distance(sg.Point(p)) for p in pts) >= margin - 1e-9


def _is_convex_ccw(verts):
    v = np.asarray(verts)
    e = np.roll(v, -1, axis=0) - v
    cross = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
    return np.all(cross >= -1e-12)


@pytest.mark.slow
def test_padding_never_changes_a_result():
    pts = [(0.0, 0.0), (1.0, 0.0), (1.3, 0.8), (0.2, 1.1), (-0.4, 0.5)]
    small = P.from_points(pts, 5, np.float64)
    big = P.from_points(pts, 12, np.float64)
    garbage = P.Polygon(
        vertices_m=jnp.asarray(big.vertices_m).at[5:].set(jnp.array([[50.0, -70.0]])),
        count=big.count,
    )
    other = P.rectangle(-0.5, 0.6, 0.2, 2.0, 4, np.float64)
    for q in [(0.5, 0.5), (2.0, 0.4), (-1.0, -1.0), (0.2, 1.1), (5.0, 5.0)]:
        q = jnp.asarray(q)
        ref = project(small, q)
        for poly in (big, garbage):
            res = project(poly, q)
            np.testing.assert_allclose(res.point_m, ref.point_m, atol=1e-12)
            assert bool(res.inside) == bool(ref.inside) and int(res.edge) == int(ref.edge)
            assert bool(contains(poly, q)) == bool(contains(small, q))
    for poly in (big, garbage):
        assert float(area(poly)) == pytest.approx(float(area(small)))
        assert float(area(intersect(poly, other))) == pytest.approx(
            float(area(intersect(small, other)))
        )
        assert float(area(shrink(poly, 0.1))) == pytest.approx(float(area(shrink(small, 0.1))))


@pytest.mark.slow
def test_jit_and_vmap_equal_the_plain_call():
    poly = P.from_points([(0, 0), (2, 0), (2.5, 1), (1, 2), (-0.5, 1)], N_MAX, np.float64)
    qs = jnp.asarray(np.random.default_rng(1).normal(size=(64, 2)) * 2)
    batched = jax.jit(jax.vmap(P.project, in_axes=(None, 0)))(poly, qs)
    for i in range(0, 64, 7):
        plain = P.project(poly, qs[i])
        np.testing.assert_allclose(batched.point_m[i], plain.point_m, rtol=0, atol=1e-14)
        assert int(batched.edge[i]) == int(plain.edge)


def test_boundary_points_edges_and_vertices():
    poly = P.rectangle(-0.095, 0.115, -0.065, 0.065, N_MAX, np.float64)
    for q in [(0.115, 0.0), (-0.095, 0.01), (0.0, 0.065), (0.115, 0.065), (-0.095, -0.065)]:
        res = project(poly, jnp.asarray(q))
        assert bool(res.inside) and float(res.distance_m) == 0.0
        np.testing.assert_array_equal(res.point_m, q)


def test_vertical_and_horizontal_edges_project_exactly():
    poly = P.rectangle(0.0, 1.0, 0.0, 2.0, N_MAX, np.float64)
    cases = {
        (1.5, 0.7): (1.0, 0.7),
        (-3.0, 1.9): (0.0, 1.9),
        (0.3, 5.0): (0.3, 2.0),
        (0.3, -1.0): (0.3, 0.0),
        (2.0, 3.0): (1.0, 2.0),
        (-1.0, -1.0): (0.0, 0.0),
    }
    for q, expected in cases.items():
        np.testing.assert_allclose(project(poly, jnp.asarray(q)).point_m, expected, atol=1e-15)


@pytest.mark.parametrize("n", [3, 5, 6, 7])
def test_index_wraparound_for_counts_not_powers_of_two(n):
    """Pitfall: (i - 1) % n on unsigned ints is wrong unless n is a power of two."""
    ang = 2 * np.pi * np.arange(n) / n + 0.1
    poly = P.from_points(np.stack([np.cos(ang), np.sin(ang)], 1), N_MAX, np.float64)
    ref = shp(poly)
    v = np.asarray(poly.vertices_m)[:n]
    # Points just outside each vertex and each edge, including the closing edge (n-1, 0).
    probes = [1.3 * v[k] for k in range(n)] + [0.7 * (v[k] + v[(k + 1) % n]) for k in range(n)]
    for q in probes:
        res = project(poly, jnp.asarray(q))
        assert float(res.distance_m) == pytest.approx(ref.distance(sg.Point(q)), abs=1e-12)
    assert np.asarray(P.vertex(poly, jnp.int32(-1))).tolist() == v[n - 1].tolist()


def test_nearest_edge_walk_goes_both_ways():
    """Pitfall: a walk in one direction only leaves the point unprojected."""
    # A long thin polygon: points off its far ends have wedge edges that are not the nearest.
    poly = P.from_points(
        [(0, 0), (10, 0), (10.5, 0.5), (10, 1), (0, 1), (-0.5, 0.5)], N_MAX, np.float64
    )
    ref = shp(poly)
    walked = 0
    for q in [(12.0, 3.0), (-2.0, 3.0), (12.0, -2.0), (-2.0, -2.0), (5.0, 3.0)]:
        q = np.asarray(q)
        res = project(poly, jnp.asarray(q))
        assert float(res.distance_m) == pytest.approx(ref.distance(sg.Point(q)), abs=1e-12)
        walked += int(wedge(poly, jnp.asarray(q))) != int(res.edge)
    assert walked == 4  # the wedge edge was wrong in both directions and the walk fixed it


def test_degenerate_polygons_give_status_not_nan():
    q = jnp.asarray([0.3, 0.2])
    bad = {
        P.POLY_TOO_FEW_VERTICES: P.Polygon(
            jnp.zeros((N_MAX, 2)).at[1].set([1.0, 0.0]), jnp.int32(2)
        ),
        P.POLY_ZERO_AREA: P.Polygon(
            jnp.asarray(
                [[0, 0], [1, 1], [2, 2], [2, 2], [2, 2], [2, 2], [2, 2], [2, 2]], jnp.float64
            ),
            jnp.int32(3),
        ),
        P.POLY_NON_FINITE: P.Polygon(
            jnp.asarray([[0, 0], [1, 0], [jnp.nan, 1]] + [[0, 0]] * 5, jnp.float64), jnp.int32(3)
        ),
    }
    dup = P.Polygon(
        jnp.asarray([[0, 0], [0, 0], [1, 0], [1, 0]] + [[1, 0]] * 4, jnp.float64), jnp.int32(4)
    )
    bad[P.POLY_ZERO_AREA + 10] = dup
    good = P.rectangle(0.0, 1.0, 0.0, 1.0, N_MAX, np.float64)
    for code, poly in bad.items():
        assert int(P.validity(poly)) == code % 10
        res = project(poly, q)
        assert not bool(res.valid) and not bool(res.inside)
        assert float(distance(poly, q)) == np.inf
        assert np.all(np.isfinite(res.point_m))
        assert not bool(contains(poly, q))
        assert int(intersect(poly, good).count) == 0 and int(intersect(good, poly).count) == 0
        assert int(shrink(poly, 0.01).count) == 0
    assert int(shrink(good, 0.6).count) == 0  # margin beyond the inradius: empty


def test_duplicate_and_collinear_vertices_are_cleaned_by_the_constructor():
    poly = P.from_points([(0, 0), (0.5, 0), (1, 0), (1, 0), (1, 1), (0, 1)], 4, np.float64)
    assert int(poly.count) == 4
    assert float(area(poly)) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "points, message",
    [
        (np.zeros((3, 3)), "shape"),
        ([(0, 0), (1, 0), (np.nan, 1)], "NaN"),
        ([(0, 0), (1, 1), (2, 2)], "non-collinear"),
        ([(0, 0), (0, 0), (0, 0)], "non-collinear"),
        ([(0, 0), (2, 0), (2, 2), (0, 2), (1, 1)], "convex position"),
        ([(np.cos(a), np.sin(a)) for a in np.linspace(0, 6, 10)], "exceed n_max"),
    ],
)
def test_constructor_errors_name_the_problem(points, message):
    with pytest.raises(ValueError, match=message):
        P.from_points(points, N_MAX)


def test_rectangle_and_stack_validate():
    with pytest.raises(ValueError, match="x_min < x_max"):
        P.rectangle(1.0, 0.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="m_max"):
        P.stack([P.rectangle(0, 1, 0, 1)] * 3, 2)


@pytest.mark.slow
def test_float32_inputs_stay_float32_and_match_float64():
    pts = [(0.0, 0.0), (1.0, 0.1), (1.2, 0.9), (0.1, 1.0)]
    p32, p64 = P.from_points(pts, N_MAX, np.float32), P.from_points(pts, N_MAX, np.float64)
    q = np.array([1.7, 0.4])
    r32 = project(p32, jnp.asarray(q, jnp.float32))
    r64 = project(p64, jnp.asarray(q))
    assert r32.point_m.dtype == jnp.float32
    np.testing.assert_allclose(r32.point_m, r64.point_m, atol=1e-6)
    assert intersect(p32, p32).vertices_m.dtype == jnp.float32


@pytest.mark.slow
def test_unrolled_loops_give_the_rolled_results(monkeypatch):
    """Unrolled loops (GAITLAB_UNROLL_LOOPS=1) against the default rolled ones."""
    rng = np.random.default_rng(7)
    clouds = [rng.uniform(-2, 2, (N_MAX, 2)) for _ in range(64)]
    polys = [P.from_points(c[ConvexHull(c).vertices], N_MAX, np.float64) for c in clouds]
    polys.append(
        P.from_points(
            [(0, 0), (10, 0), (10.5, 0.5), (10, 1), (0, 1), (-0.5, 0.5)], N_MAX, np.float64
        )
    )  # the long walks of the test above
    batch = P.stack(polys, len(polys), N_MAX, np.float64)
    others = P.Polygon(batch.vertices_m[::-1] * 0.7 + 0.3, batch.count[::-1])
    qs = jnp.asarray(rng.uniform(-13, 13, (len(polys), 2)))

    def run():
        return (
            jax.jit(jax.vmap(P.project))(batch, qs),
            jax.jit(jax.vmap(P.intersect))(batch, others),
            jax.jit(jax.vmap(P.shrink, in_axes=(0, None)))(batch, 0.2),
        )

    def loops():
        return jax.jit(jax.vmap(P.project)).lower(batch, qs).as_text().count("stablehlo.while")

    rolled, rolled_loops = run(), loops()
    monkeypatch.setenv("GAITLAB_UNROLL_LOOPS", "1")
    unrolled = run()
    assert rolled_loops == 1 and loops() == 0  # the walk (the wedge search always unrolls)
    monkeypatch.setenv("GAITLAB_UNROLL_LOOPS", "yes")
    with pytest.raises(ValueError, match="GAITLAB_UNROLL_LOOPS='yes'"):
        P.unrolled_loops()
    for a, b in zip(jax.tree_util.tree_leaves(rolled), jax.tree_util.tree_leaves(unrolled)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
