"""gaitlab.core.convex against shapely and gaitlab.core.polygon (float64)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import shapely.geometry as sg
import shapely.ops
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from gaitlab.core import convex
from gaitlab.core import polygon as P

pytestmark = pytest.mark.usefixtures("x64")

point = st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))
_project = jax.jit(P.project)  # one compile for every example (was op by op)


@pytest.mark.slow
@settings(max_examples=80)
@given(st.lists(point, min_size=3, max_size=8), point)
def test_nearest_point_matches_shapely_and_project(points, q):
    pts = np.asarray(points)
    try:
        hull = ConvexHull(pts)
    except Exception:
        return
    if hull.volume < 1e-3:
        return
    poly = P.from_points(pts[hull.vertices], 8, np.float64)
    got, dist = jax.jit(convex.nearest_point)(poly, jnp.asarray(q))
    shape = sg.Polygon(pts[hull.vertices])
    ref = np.asarray(shapely.ops.nearest_points(shape, sg.Point(q))[0].coords[0])
    np.testing.assert_allclose(got, ref, atol=1e-9)
    assert float(dist) == pytest.approx(shape.distance(sg.Point(q)), abs=1e-9)
    np.testing.assert_allclose(got, _project(poly, jnp.asarray(q)).point_m, atol=1e-9)


@settings(max_examples=80)
@given(st.lists(point, min_size=3, max_size=7), point, point)
def test_convex_clip_matches_shapely(points, a, b):
    pts = np.asarray(points)
    try:
        hull = ConvexHull(pts)
    except Exception:
        return
    if hull.volume < 1e-3 or np.allclose(a, b):
        return
    poly = P.from_points(pts[hull.vertices], 8, np.float64)
    normal = np.array([b[1] - a[1], a[0] - b[0]]) / np.hypot(b[0] - a[0], b[1] - a[1])
    offset = normal @ np.asarray(a)
    verts, count = jax.jit(convex.clip)(
        poly.vertices_m, poly.count, jnp.asarray(normal), jnp.asarray(offset)
    )
    a, d = np.asarray(a), (np.asarray(b) - a) / np.hypot(b[0] - a[0], b[1] - a[1])
    half = sg.Polygon(
        [a - 100 * d, a + 100 * d, a + 100 * d - 100 * normal, a - 100 * d - 100 * normal]
    )  # n . x <= c, within 100 m
    ref = sg.Polygon(pts[hull.vertices]).intersection(half)
    got = np.asarray(verts)[: int(count)]
    if ref.area < 1e-9:
        assert int(count) == 0 or sg.Polygon(got).area < 1e-9
        return
    assert sg.Polygon(got).symmetric_difference(ref).area < 1e-9
    assert float(P.area(P.Polygon(verts, count))) > 0.0  # still counter-clockwise


def test_a_clip_that_keeps_everything_or_nothing():
    poly = P.rectangle(0.0, 1.0, 0.0, 1.0, n_max=6, dtype=np.float64)
    clip = jax.jit(convex.clip)
    verts, count = clip(poly.vertices_m, poly.count, jnp.asarray([1.0, 0.0]), jnp.asarray(2.0))
    assert int(count) == 4
    np.testing.assert_array_equal(verts, poly.vertices_m)
    _, count = clip(poly.vertices_m, poly.count, jnp.asarray([1.0, 0.0]), jnp.asarray(-0.5))
    assert int(count) == 0
    verts, count = clip(
        poly.vertices_m, poly.count, jnp.asarray([1.0, 0.0]), jnp.asarray(0.5), jnp.asarray(False)
    )
    assert int(count) == 4
