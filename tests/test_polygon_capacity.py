"""polygon.shrink and polygon.intersect at full capacity (count == N_MAX) against shapely.

Clipping a polygon by the line of one of its own edges (shrink by 0, or intersect with itself)
puts vertices on the clip line up to rounding; the clip then yields near-duplicate and
collinear points besides the real vertices, which must not push real vertices out of N_MAX.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import shapely.geometry as sg
from hypothesis import given
from hypothesis import strategies as st

from gaitlab.core import polygon as P

# long: compiles at many shapes
pytestmark = [pytest.mark.usefixtures("x64"), pytest.mark.slow]

shrink = jax.jit(P.shrink)
intersect = jax.jit(P.intersect)
area = jax.jit(P.area)


def ngon(n, seed):
    """A random convex n-gon with exactly n vertices: sorted angles on an ellipse."""
    rng = np.random.default_rng(seed)
    for _ in range(100):
        ang = np.sort(rng.uniform(0, 2 * np.pi, n))
        pts = np.stack(
            [rng.uniform(0.5, 1.5) * np.cos(ang), rng.uniform(0.5, 1.5) * np.sin(ang)], axis=1
        ) + rng.uniform(-1, 1, 2)
        try:
            poly = P.from_points(pts, n, np.float64)
        except ValueError:
            continue
        if int(poly.count) == n:
            return np.asarray(poly.vertices_m)
    raise AssertionError("no convex n-gon drawn")


def as_poly(verts, n_max, dtype):
    """verts (n, 2) as a Polygon of capacity n_max in dtype."""
    n = len(verts)
    pad = np.concatenate([verts, np.repeat(verts[-1:], n_max - n, axis=0)])
    return P.Polygon(vertices_m=jnp.asarray(pad, dtype), count=jnp.asarray(n, jnp.int32))


def reference_area(verts, margin):
    """Shapely: the polygon cut by each edge's half-plane moved inward by margin (the erosion)."""
    shape = sg.Polygon(verts)
    for a, b in zip(verts, np.roll(verts, -1, axis=0)):
        e = (b - a) / np.linalg.norm(b - a)
        n = np.array([e[1], -e[0]])  # outward for a CCW polygon
        a = a - margin * n
        shape = shape.intersection(
            sg.Polygon([a - 100 * e, a + 100 * e, a + 100 * (e - n), a - 100 * (e + n)])
        )
    return shape.area


def sliver_tol(verts, dtype):
    """Area clipping may lose to vertex merging (MERGE_EPS_M per vertex and diameter) and
    rounding."""
    diameter = float(np.max(np.linalg.norm(verts[:, None] - verts[None], axis=-1)))
    return float(len(verts) * P.MERGE_EPS_M * diameter / 2 + 50 * np.finfo(dtype).eps * diameter**2)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("extra", [0, 1])
def test_shrink_by_zero_keeps_a_full_polygon(dtype, extra):
    """A 16-gon in 16 (and 17) rows shrunk by 0 is itself: same area, 16 vertices."""
    for seed in range(100):
        verts = ngon(16, seed).astype(dtype).astype(np.float64)
        out = shrink(as_poly(verts, 16 + extra, dtype), 0.0)
        assert float(area(out)) == pytest.approx(
            sg.Polygon(verts).area, abs=sliver_tol(verts, dtype)
        ), seed
        assert int(out.count) <= 16 + extra


# The capacities drawn (a compile each): the sole's, the regions', the reachable regions' and
# the largest; an n-gon fills its capacity or leaves one or two rows free.
CAPACITIES = st.sampled_from([4, 8, 12, 16])


@given(
    CAPACITIES,
    st.integers(0, 2),
    st.integers(0, 10**6),
    st.sampled_from([0.0, 1e-3, 0.05, 0.2]),
)
def test_shrink_at_capacity_matches_shapely(n_max, free, seed, margin):
    n = max(n_max - free, 3)
    verts = ngon(n, seed)
    out = shrink(as_poly(verts, n_max, np.float64), margin)
    ref = reference_area(verts, margin)
    assert float(area(out)) == pytest.approx(ref, abs=1e-9 + sliver_tol(verts, np.float64))
    if int(out.count):
        assert P.validity(out) == P.POLY_OK and int(out.count) <= n_max


@given(CAPACITIES, st.integers(0, 10**6))
def test_intersection_with_itself_at_capacity_is_itself(n, seed):
    verts = ngon(n, seed)
    poly = as_poly(verts, n, np.float64)
    out = intersect(poly, poly)
    assert float(area(out)) == pytest.approx(
        sg.Polygon(verts).area, abs=1e-9 + sliver_tol(verts, np.float64)
    )
