"""Fixed-size convex polygons for jit and vmap, Kojio et al. Section III-B, Eq. 15-17, Fig. 2.

A `Polygon` holds `vertices_m` of shape (..., N_MAX, 2) in counter-clockwise order and a vertex
`count` of shape (...,). Rows at or beyond `count` are padding; the constructors here fill them
with the last valid vertex, but every function indexes modulo `count`, so padding never changes
a result. A batch of polygons (a region set, Section V-B) is the same class with leading axes;
`count == 0` marks an unused slot.

The JAX functions act on one polygon and one point; vmap them at the edge. None of them raises
or returns NaN for a degenerate polygon (fewer than 3 vertices, zero area, non-finite vertices):
`validity` gives a status code and the others return defined values flagged by `valid`.
"""

import enum
import math
import os

import flax.struct
import jax
import jax.numpy as jnp
import numpy as np


class PolygonStatus(enum.IntEnum):
    """Status codes of `validity` (int32 inside jit)."""

    OK = 0
    TOO_FEW_VERTICES = 1
    NON_FINITE = 2
    ZERO_AREA = 3


# The codes by their module names (the members themselves, as the stdlib's `re` exports its flags).
POLY_OK = PolygonStatus.OK
POLY_TOO_FEW_VERTICES = PolygonStatus.TOO_FEW_VERTICES
POLY_NON_FINITE = PolygonStatus.NON_FINITE
POLY_ZERO_AREA = PolygonStatus.ZERO_AREA

AREA_EPS_M2 = 1e-10  # polygons with less area are degenerate
MERGE_EPS_M = 1e-7  # vertices closer than this are merged by the clipping routines


@flax.struct.dataclass
class Polygon:
    """Convex polygon(s): vertices_m (..., N_MAX, 2) CCW [m], count (...,) int32."""

    vertices_m: jax.Array
    count: jax.Array

    @property
    def n_max(self) -> int:
        return self.vertices_m.shape[-2]


@flax.struct.dataclass
class Projection:
    """Result of `project` for one point.

    point_m (2,): nearest point of the polygon (the point itself when inside), Eq. 16.
    inside (): the point is in the closed polygon, Eq. 18.
    edge (): index i of the edge (v_i, v_{i+1}) nearest to the point. For an outside point
      whose nearest point is a vertex, the adjacent edge whose line the point violates most.
      For an inside point, the edge of the wedge of Fig. 2 that contains it.
    distance_m (): distance from the point to the polygon (0 inside); +inf if not valid.
    valid (): the polygon is valid (see `validity`).
    """

    point_m: jax.Array
    inside: jax.Array
    edge: jax.Array
    distance_m: jax.Array
    valid: jax.Array


def from_points(points, n_max: int, dtype=np.float32) -> Polygon:
    """Build a validated, CCW-ordered, padded polygon from the vertices of a convex polygon.

    Points may come in any order; duplicates and collinear points on edges are dropped.
    Raises ValueError naming the problem: wrong shape, non-finite values, fewer than 3
    distinct points, points not in convex position, zero area, more vertices than n_max.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points: expected shape (k, 2), got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError("points: contains NaN or inf")
    if n_max < 3:
        raise ValueError(f"n_max: must be >= 3, got {n_max}")
    hull = _convex_hull(pts)
    if len(hull) < 3:
        raise ValueError(f"points: need at least 3 non-collinear distinct points, got {len(pts)}")
    if _shoelace(hull) < AREA_EPS_M2:
        raise ValueError(f"points: polygon has zero area ({_shoelace(hull):.3g} m^2)")
    scale = max(1.0, float(np.max(np.abs(pts))))
    for i, p in enumerate(pts):
        if _outside_distance(hull, p) > 1e-9 * scale or _boundary_distance(hull, p) > 1e-9 * scale:
            raise ValueError(
                f"points: not in convex position: point {i} ({p[0]:.6g}, {p[1]:.6g}) lies inside "
                "the convex hull of the others; split the shape into convex pieces first"
            )
    if len(hull) > n_max:
        raise ValueError(f"points: {len(hull)} vertices exceed n_max={n_max}")
    verts = np.empty((n_max, 2), dtype=dtype)
    verts[: len(hull)] = hull
    verts[len(hull) :] = hull[-1]
    return Polygon(vertices_m=verts, count=np.asarray(len(hull), dtype=np.int32))


def rectangle(x_min_m, x_max_m, y_min_m, y_max_m, n_max: int = 4, dtype=np.float32) -> Polygon:
    """Axis-aligned rectangle as a Polygon (host side, validated)."""
    if not (x_max_m > x_min_m and y_max_m > y_min_m):
        raise ValueError(
            f"rectangle: need x_min < x_max and y_min < y_max, got x [{x_min_m}, {x_max_m}], "
            f"y [{y_min_m}, {y_max_m}]"
        )
    pts = [(x_min_m, y_min_m), (x_max_m, y_min_m), (x_max_m, y_max_m), (x_min_m, y_max_m)]
    return from_points(pts, n_max, dtype)


def empty(n_max: int, dtype=np.float32) -> Polygon:
    """An unused polygon slot (count 0)."""
    return Polygon(vertices_m=np.zeros((n_max, 2), dtype), count=np.asarray(0, np.int32))


def stack(polygons, m_max: int, n_max: int | None = None, dtype=np.float32) -> Polygon:
    """Stack polygons into a padded set (M_MAX, N_MAX, 2) with unused slots of count 0."""
    polygons = list(polygons)
    if len(polygons) > m_max:
        raise ValueError(f"polygons: {len(polygons)} exceed m_max={m_max}")
    n_max = n_max or max([p.n_max for p in polygons], default=3)
    verts = np.zeros((m_max, n_max, 2), dtype=dtype)
    counts = np.zeros((m_max,), dtype=np.int32)
    for i, p in enumerate(polygons):
        c = int(p.count)
        if c > n_max:
            raise ValueError(f"polygons[{i}]: {c} vertices exceed n_max={n_max}")
        v = np.asarray(p.vertices_m)[:c]
        verts[i, :c] = v
        verts[i, c:] = v[-1] if c else 0.0
        counts[i] = c
    return Polygon(vertices_m=verts, count=counts)


def _convex_hull(pts: np.ndarray) -> np.ndarray:
    """Strictly convex hull, CCW, starting at the lowest-then-leftmost point (monotone chain)."""
    uniq = np.unique(np.round(pts, 12), axis=0)
    if len(uniq) < 3:
        return uniq
    order = np.lexsort((uniq[:, 1], uniq[:, 0]))
    p = uniq[order]

    def chain(seq):
        out = []
        for q in seq:
            while len(out) >= 2 and _cross2(out[-1] - out[-2], q - out[-2]) <= 1e-15:
                out.pop()
            out.append(q)
        return out

    lower, upper = chain(p), chain(p[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _cross2(a, b):
    return a[0] * b[1] - a[1] * b[0]


def _shoelace(v: np.ndarray) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _outside_distance(hull: np.ndarray, p: np.ndarray) -> float:
    """Largest signed distance of p beyond the hull's edge lines (<= 0 inside)."""
    e = np.roll(hull, -1, axis=0) - hull
    n = np.stack([e[:, 1], -e[:, 0]], axis=1) / np.linalg.norm(e, axis=1, keepdims=True)
    return float(np.max(np.sum(n * (p - hull), axis=1)))


def _boundary_distance(hull: np.ndarray, p: np.ndarray) -> float:
    """Distance from p to the hull boundary (0 for a hull vertex or a point on an edge)."""
    a, b = hull, np.roll(hull, -1, axis=0)
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=1) / np.sum(ab * ab, axis=1), 0.0, 1.0)
    closest = a + t[:, None] * ab
    return float(np.min(np.linalg.norm(closest - p, axis=1)))


def _cross(a, b):
    """2-D cross product a x b = a_x b_y - a_y b_x (Fig. 2)."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def dot(a, b):
    """2-D dot product a . b over the last axis, as products: batched, a two-term sum or a
    vector product would be a library call (a reduction or a dot) on XLA's CPU backend."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def cyclic_neighbours(verts, count, step: int):
    """Rows verts[(i + step) mod count] of a padded vertex array (capacity, 2), step +1 or -1.

    A shift and one row, not a gather by computed index (batched, a separate kernel on a CPU).
    Rows i >= count hold other vertices: every caller masks them.
    """
    if step not in (1, -1):
        raise ValueError(f"cyclic_neighbours: step must be +1 or -1, got {step!r}")
    idx = jnp.arange(verts.shape[0])
    wrap_row, wrap_to = (count - 1, 0) if step == 1 else (0, jnp.maximum(count - 1, 0))
    return jnp.where((idx == wrap_row)[:, None], verts[wrap_to], jnp.roll(verts, -step, axis=0))


def _as_jax(poly: Polygon) -> Polygon:
    """The polygon with JAX arrays (host constructors give NumPy ones)."""
    return Polygon(vertices_m=jnp.asarray(poly.vertices_m), count=jnp.asarray(poly.count))


def _safe_count(poly: Polygon):
    return jnp.maximum(poly.count, 1)


def vertex(poly: Polygon, i):
    """Vertex i modulo count (signed int32 modulo, so i = -1 is the last vertex)."""
    poly = _as_jax(poly)
    return poly.vertices_m[jnp.mod(i, _safe_count(poly))]


def _valid_rows(poly: Polygon):
    return jnp.arange(poly.n_max) < poly.count


def area(poly: Polygon):
    """Signed area [m^2] by the shoelace formula; positive for a CCW polygon, 0 when empty."""
    poly = _as_jax(poly)
    v = poly.vertices_m
    nxt = cyclic_neighbours(v, poly.count, 1)
    terms = jnp.where(_valid_rows(poly), _cross(v, nxt), 0.0)
    return 0.5 * jnp.sum(terms)


def validity(poly: Polygon):
    """Status code: POLY_OK, POLY_TOO_FEW_VERTICES, POLY_NON_FINITE or POLY_ZERO_AREA."""
    poly = _as_jax(poly)
    finite = jnp.all(jnp.where(_valid_rows(poly)[:, None], jnp.isfinite(poly.vertices_m), True))
    clean = Polygon(jnp.where(jnp.isfinite(poly.vertices_m), poly.vertices_m, 0.0), poly.count)
    code = jnp.where(area(clean) > AREA_EPS_M2, POLY_OK, POLY_ZERO_AREA)
    code = jnp.where(finite, code, POLY_NON_FINITE)
    return jnp.where(poly.count >= 3, code, POLY_TOO_FEW_VERTICES).astype(jnp.int32)


def interior_point(poly: Polygon):
    """Mean of the valid vertices: strictly inside a valid convex polygon (p_c of Fig. 2)."""
    poly = _as_jax(poly)
    w = _valid_rows(poly)[:, None]
    return jnp.sum(jnp.where(w, poly.vertices_m, 0.0), axis=0) / _safe_count(poly)


def edge_line(poly: Polygon, i):
    """Implicit line of edge (v_i, v_{i+1}): outward unit normal n (2,) and offset c, n.x <= c
    inside.

    The implicit form stays well-conditioned for vertical edges, unlike y = a x + b (Eq. 20).
    A zero-length edge gives n = 0, c = 0.
    """
    poly = _as_jax(poly)
    a, b = vertex(poly, i), vertex(poly, i + 1)
    e = b - a
    length = jnp.sqrt(dot(e, e))
    n = jnp.stack([e[1], -e[0]]) / jnp.maximum(length, 1e-30)
    n = jnp.where(length > 0, n, 0.0)
    return n, dot(n, a)


def unrolled_loops() -> bool:
    """Whether this module's loops unroll; read at trace time.

    Off by default; GAITLAB_UNROLL_LOOPS=1 unrolls them into straight-line code and makes
    `project`'s edge walk take N_MAX masked steps (same results, bit for bit). On a GPU each
    iteration of a rolled loop launches its body's kernels anew, which unrolling avoids; on a
    CPU the rolled loops, with the walk's early exit, are faster (docs/performance.md has the
    measurements). The wedge search's few fixed steps unroll either way.
    """
    value = os.environ.get("GAITLAB_UNROLL_LOOPS", "0")
    if value not in ("0", "1"):
        raise ValueError(f"GAITLAB_UNROLL_LOOPS={value!r}: expected 0 (rolled loops) or 1")
    return value == "1"


def wedge_edge(poly: Polygon, p):
    """Index i such that p lies in the wedge (p_c, v_i, v_{i+1}) of Fig. 2, by binary search.

    O(log N_MAX): the rays p_c -> v_k are sorted by angle around the interior point p_c, so
    the wedge is found with ceil(log2 N_MAX) + 1 comparisons (Preparata-Shamos).
    """
    poly = _as_jax(poly)
    pc = interior_point(poly)
    r0 = vertex(poly, 0) - pc
    q = p - pc

    def angle(x):  # CCW angle from r0 in [0, 2 pi)
        a = jnp.arctan2(_cross(r0, x), dot(r0, x))
        return jnp.where(a < 0, a + 2 * jnp.pi, a)

    aq = angle(q)

    def body(_, lohi):
        lo, hi = lohi
        mid = (lo + hi) // 2
        go_right = angle(vertex(poly, mid) - pc) <= aq
        active = hi - lo > 1
        lo = jnp.where(active & go_right, mid, lo)
        hi = jnp.where(active & ~go_right, mid, hi)
        return lo, hi

    steps = math.ceil(math.log2(max(poly.n_max, 2))) + 1  # few and fixed: unrolled
    lo, _ = jax.lax.fori_loop(
        0, steps, body, (jnp.int32(0), poly.count.astype(jnp.int32)), unroll=True
    )
    return lo


def contains(poly: Polygon, p):
    """p in the closed polygon (Eq. 18), by the O(log n) wedge search of Fig. 2. False if
    invalid."""
    poly = _as_jax(poly)
    i = wedge_edge(poly, p)
    a, b = vertex(poly, i), vertex(poly, i + 1)
    return (_cross(b - a, p - a) >= 0.0) & (validity(poly) == POLY_OK)


def _edge_param(poly: Polygon, i, p):
    """d of Eq. 17 for edge (v_R, v_L) = (v_i, v_{i+1}); NaN-free (0.5 for a zero-length edge)."""
    a, b = vertex(poly, i), vertex(poly, i + 1)
    e = b - a
    ee = dot(e, e)
    return jnp.where(ee > 0, dot(e, p - a) / jnp.where(ee > 0, ee, 1.0), 0.5), ee > 0


def project(poly: Polygon, p) -> Projection:
    """Nearest point of the polygon to p, Eq. 16-17, with the nearest edge (Section III-B).

    The wedge edge of Fig. 2 is where the search starts; for an outside point the nearest edge
    may be a neighbour of it, so the search walks along the edges in the direction that Eq. 17's
    d points to (d < 0: towards v_R, d > 1: towards v_L) until d falls in [0, 1] or turns, which
    ends on the nearest edge or vertex. The walk is bounded by the vertex count.
    """
    poly = _as_jax(poly)
    valid = validity(poly) == POLY_OK
    start = wedge_edge(poly, p)
    a, b = vertex(poly, start), vertex(poly, start + 1)
    inside = (_cross(b - a, p - a) >= 0.0) & valid

    d0, ok0 = _edge_param(poly, start, p)
    direction = jnp.where(ok0 & (d0 < 0.0), -1, 1).astype(jnp.int32)

    def keep_walking(d, ok):
        return ~ok | jnp.where(direction < 0, d < 0.0, d > 1.0)

    def step(steps, state):  # one edge further; a no-op once done or after count steps
        i, done = state
        walk = ~done & (steps < poly.count)
        i_next = i + direction
        d, ok = _edge_param(poly, i_next, p)
        return jnp.where(walk, i_next, i), done | (walk & ~keep_walking(d, ok))

    state0 = (start, inside | ~valid | ~keep_walking(d0, ok0))
    if unrolled_loops():  # N_MAX masked steps
        i, _ = jax.lax.fori_loop(0, poly.n_max, step, state0, unroll=True)
    else:  # until done
        _, (i, _) = jax.lax.while_loop(
            lambda c: ~c[1][1] & (c[0] < poly.count),
            lambda c: (c[0] + 1, step(*c)),
            (jnp.int32(0), state0),
        )
    i = jnp.mod(i, _safe_count(poly))

    d, _ = _edge_param(poly, i, p)
    va, vb = vertex(poly, i), vertex(poly, i + 1)
    proj = va + jnp.clip(d, 0.0, 1.0) * (vb - va)  # Eq. 16
    # At a vertex, report the adjacent edge whose line p violates most (the binding line).
    other = jnp.where(d <= 0.0, i - 1, i + 1)
    n_i, c_i = edge_line(poly, i)
    n_o, c_o = edge_line(poly, other)
    at_vertex = (d <= 0.0) | (d >= 1.0)
    use_other = at_vertex & (dot(n_o, p) - c_o > dot(n_i, p) - c_i)
    edge = jnp.mod(jnp.where(use_other, other, i), _safe_count(poly))

    point = jnp.where(inside | ~valid, p, proj)
    dist = jnp.where(inside, 0.0, jnp.sqrt(dot(proj - p, proj - p)))
    dist = jnp.where(valid, dist, jnp.inf)
    edge = jnp.where(inside | ~valid, start, edge).astype(jnp.int32)
    return Projection(point_m=point, inside=inside, edge=edge, distance_m=dist, valid=valid)


def distance(poly: Polygon, p):
    """Distance [m] from p to the polygon (0 inside, +inf if not valid), over all edges at once.

    Equals `project(poly, p).distance_m` without its search: O(N_MAX) but loop-free, for
    bookkeeping that runs every tick and needs neither the nearest point nor the edge.
    """
    poly = _as_jax(poly)
    a = poly.vertices_m
    ab = cyclic_neighbours(a, poly.count, 1) - a
    ap = p[None, :] - a
    ee = dot(ab, ab)
    t = jnp.clip(dot(ap, ab) / jnp.where(ee > 0, ee, 1.0), 0.0, 1.0)
    off = ap - t[:, None] * ab
    gap = jnp.sqrt(dot(off, off))
    rows = _valid_rows(poly)
    inside = jnp.all(jnp.where(rows, _cross(ab, ap) >= 0.0, True))
    dist = jnp.where(inside, 0.0, jnp.min(jnp.where(rows, gap, jnp.inf)))
    return jnp.where(validity(poly) == POLY_OK, dist, jnp.inf)


def _compact(points, keep, capacity: int):
    """Move the kept rows of points (K, 2) to the front of a (capacity, 2) array; pad with the last.

    Row r is points[j_r], j_r the index of the r-th kept row: the number of rows whose running
    count of kept rows is <= r, a masked sum over (capacity, K) comparisons, so the rows are
    one gather (no scatter) and exact. The running count is a cumsum, linear in K (a masked
    (K, K) count was the controller's costliest GPU kernel: docs/performance.md).
    """
    k = points.shape[0]
    running = jnp.cumsum(keep.astype(jnp.int32))  # (K,)
    row = jnp.sum(running[None, :] <= jnp.arange(capacity)[:, None], axis=1)  # (capacity,) j_r
    out = points[jnp.minimum(row, k - 1)]
    count = jnp.minimum(jnp.sum(keep), capacity).astype(jnp.int32)
    last = out[jnp.maximum(count - 1, 0)]
    out = jnp.where((jnp.arange(capacity) < count)[:, None], out, last)
    return out, count


def _clip_halfplane(verts, count, normal, offset):
    """Sutherland-Hodgman: keep the part of a convex polygon with normal . x <= offset.

    A polygon clipped by the line of one of its edges (shrink by 0, intersect with itself) has
    that edge's ends on the line only up to rounding, so the clip may yield a near-duplicate or
    a collinear point besides the real vertices: one row more than the polygon holds. Hence
    the near-duplicates (within MERGE_EPS_M of the previous kept candidate) go before the rows
    are compacted, into one row more than the capacity, and a polygon that still fills that
    row loses the vertex spanning the least area with its neighbours (the collinear one), not
    its last vertex. Within the capacity the result is that of compacting first and merging
    after, bit for bit.
    """
    capacity = verts.shape[0]
    cand, keep = _clip_candidates(verts, count, normal, offset)
    step = cand - cand[_previous_kept(keep)]
    keep = keep & ((dot(step, step) > MERGE_EPS_M**2) | (jnp.sum(keep) == 1))
    out, n = _compact(cand, keep, capacity + 1)
    # Only read when all capacity + 1 rows are vertices, which makes the rolls cyclic.
    turn = jnp.abs(_cross(out - jnp.roll(out, 1, axis=0), jnp.roll(out, -1, axis=0) - out))
    idx = jnp.arange(capacity)
    rows = jnp.where((n > capacity) & (idx >= jnp.argmin(turn)), idx + 1, idx)
    return out[rows], jnp.minimum(n, capacity)


def _previous_kept(keep):
    """Index of the previous kept row of each row of keep (K,), cyclic over the kept rows."""
    k = keep.shape[0]
    idx = jnp.arange(k)
    last = jax.lax.cummax(jnp.where(keep, idx, -1))  # last kept row <= i
    prev = jnp.concatenate([jnp.full((1,), -1, last.dtype), last[:-1]])
    return jnp.clip(jnp.where(prev < 0, last[-1], prev), 0, k - 1)


def _clip_candidates(verts, count, normal, offset):
    """The clip's candidate rows (2 * capacity, 2), each vertex then its edge's crossing of the
    line, and which of them the clipped polygon keeps (2 * capacity,), in order."""
    capacity = verts.shape[0]
    idx = jnp.arange(capacity)
    cur = verts
    nxt = cyclic_neighbours(verts, count, 1)
    s_cur = dot(cur, normal) - offset
    s_nxt = dot(nxt, normal) - offset
    in_cur, in_nxt = s_cur <= 0.0, s_nxt <= 0.0
    denom = s_cur - s_nxt
    t = jnp.where(denom != 0.0, s_cur / jnp.where(denom != 0.0, denom, 1.0), 0.0)
    crossing = cur + t[:, None] * (nxt - cur)
    valid = idx < count
    cand = jnp.stack([cur, crossing], axis=1).reshape(2 * capacity, 2)
    keep = jnp.stack([valid & in_cur, valid & (in_cur != in_nxt)], axis=1).reshape(-1)
    return cand, keep


def _finish(verts, count) -> Polygon:
    poly = Polygon(vertices_m=verts, count=count)
    ok = validity(poly) == POLY_OK
    return Polygon(vertices_m=jnp.where(ok, verts, 0.0), count=jnp.where(ok, count, 0))


def intersect(a: Polygon, b: Polygon) -> Polygon:
    """Intersection of two convex polygons, with N_MAX = a.n_max + b.n_max (Section IV-B).

    Clips a by each edge line of b. An empty, degenerate or zero-area result has count 0;
    so does the intersection with an invalid polygon.
    """
    a, b = _as_jax(a), _as_jax(b)
    capacity = a.n_max + b.n_max
    verts = jnp.concatenate([a.vertices_m, jnp.broadcast_to(a.vertices_m[-1:], (b.n_max, 2))])
    verts = jnp.where((jnp.arange(capacity) < a.count)[:, None], verts, vertex(a, -1))
    count = jnp.where(validity(a) == POLY_OK, a.count, 0)
    count = jnp.where(validity(b) == POLY_OK, count, 0)

    def body(j, vc):
        v, c = vc
        n, off = edge_line(b, j)
        v2, c2 = _clip_halfplane(v, c, n, off)
        use = (j < b.count) & jnp.any(n != 0)
        return jnp.where(use, v2, v), jnp.where(use, c2, c)

    verts, count = jax.lax.fori_loop(0, b.n_max, body, (verts, count), unroll=unrolled_loops())
    return _finish(verts, count)


def shrink(poly: Polygon, margin_m) -> Polygon:
    """Erode a convex polygon by margin_m >= 0 (Fig. 3): every edge moved inward by the margin.

    The result is the intersection of the inward-shifted edge half-planes; it has count 0 when
    the margin exceeds the polygon's inradius. Same N_MAX as the input.
    """
    poly = _as_jax(poly)
    count = jnp.where(validity(poly) == POLY_OK, poly.count, 0)

    def body(j, vc):
        v, c = vc
        n, off = edge_line(poly, j)
        v2, c2 = _clip_halfplane(v, c, n, off - margin_m)
        use = (j < poly.count) & jnp.any(n != 0)
        return jnp.where(use, v2, v), jnp.where(use, c2, c)

    verts, count = jax.lax.fori_loop(
        0, poly.n_max, body, (poly.vertices_m, count), unroll=unrolled_loops()
    )
    return _finish(verts, count)


def hull_of_translates(a_m, b_m, n_max: int) -> Polygon:
    """Convex hull of a convex polygon and its translate, in closed form: a padded CCW Polygon.

    a_m (N, 2): the polygon's vertices, CCW; b_m (N, 2): the same moved by d = b_m[0] - a_m[0]
    (e.g. both safe soles of double support, the support polygon of Sec. III-B). The hull is
    the Minkowski sum of a_m and the segment [0, d]: a_m's vertex i, between edges i-1 and i
    (outward normals n_{i-1}, n_i), is a vertex of it where d . n < 0 for some n strictly
    between the two normals, i.e. min(d . n_{i-1}, d . n_i) < 0, and b_m's vertex i where the
    max is > 0; where both are, a_m's comes first if d . n_{i-1} <= 0 (the hull arrives along
    a_m's edge). A d . n within 1e-5 |d| |n| of 0 counts as 0, so nearly collinear vertices are
    dropped (and d ~ 0 gives a_m). No loop, so it costs a few kernels on a GPU. The vertices
    start at the lowest x * 1e6 + y (the order the controller's committed results were made
    with; the start does not change the polygon). 2 N <= n_max.
    """
    n = a_m.shape[0]
    if 2 * n > n_max:
        raise ValueError(f"hull_of_translates: 2 x {n} vertices exceed n_max={n_max}")
    d = b_m[0] - a_m[0]
    edge = jnp.roll(a_m, -1, axis=0) - a_m  # edge i: a_i -> a_{i+1}
    d_n = d[0] * edge[:, 1] - d[1] * edge[:, 0]  # d . (outward normal x |e|)
    tol = 1e-5 * jnp.sqrt(dot(d, d) * jnp.sum(edge * edge, axis=1))
    d_n = jnp.where(jnp.abs(d_n) <= tol, 0.0, d_n)
    before = jnp.roll(d_n, 1)  # d . n_{i-1}
    lo, hi = jnp.minimum(before, d_n), jnp.maximum(before, d_n)
    use_a = (lo < 0) | ((lo == 0) & (hi == 0))
    use_b = hi > 0
    a_first = (before <= 0)[:, None]
    points = jnp.stack([jnp.where(a_first, a_m, b_m), jnp.where(a_first, b_m, a_m)], axis=1)
    keep = jnp.stack(
        [jnp.where(a_first[:, 0], use_a, use_b), jnp.where(a_first[:, 0], use_b, use_a)], axis=1
    )
    verts, count = _compact(points.reshape(2 * n, 2), keep.reshape(2 * n), n_max)
    idx = jnp.arange(n_max)
    start = jnp.argmin(jnp.where(idx < count, verts[:, 0] * 1e6 + verts[:, 1], jnp.inf))
    order = (start + jnp.minimum(idx, count - 1)) % count
    return Polygon(vertices_m=verts[order], count=count)


def transform(poly: Polygon, rotation, translation_m) -> Polygon:
    """Rigid transform x -> R x + t of the vertices (R (2, 2), t (2,)); keeps CCW order."""
    poly = _as_jax(poly)
    verts = poly.vertices_m @ rotation.T
    verts = verts + jnp.broadcast_to(translation_m, verts.shape)
    return Polygon(vertices_m=verts, count=poly.count)
