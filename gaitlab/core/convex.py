"""Loop-free operations on one convex polygon (the Polygon layout of gaitlab.core.polygon), for the
step-adjustment methods that call them for every region of every robot and tick: a half-plane
clip in one pass and the nearest point over all edges at once. Both batch as elementwise
operations, where polygon.intersect clips every edge with near-duplicate merging and compaction
and polygon.project walks the edges in a loop.
"""

import jax.numpy as jnp

from gaitlab.core import polygon


def clip(verts, count, normal, offset, use=True):
    """The part n . x <= c of a convex polygon, in one pass (no sorting or compaction).

    verts (K, 2) CCW with `count` < K valid rows (a clip adds at most one vertex); the kept
    vertices of a convex polygon are one cyclic run, so the result is the entry crossing, that
    run, the exit crossing. Returns (verts (K, 2), count), count 0 when nothing is kept. A
    vertex on the line is kept, so a crossing may repeat it (a zero-length edge). use False:
    unchanged.
    """
    cap = verts.shape[0]
    idx = jnp.arange(cap)
    valid = idx < count
    nxt = polygon.cyclic_neighbours(verts, count, 1)
    side = polygon.dot(verts, jnp.broadcast_to(normal, (cap, 2))) - offset
    side_nxt = polygon.dot(nxt, jnp.broadcast_to(normal, (cap, 2))) - offset
    inside = (side <= 0.0) & valid
    inside_nxt = (side_nxt <= 0.0) & valid
    kept = jnp.sum(inside)
    enter = jnp.argmax(valid & ~inside & inside_nxt)  # edge out -> in
    leave = jnp.argmax(inside & ~inside_nxt)  # edge in -> out

    def crossing(i):
        den = side[i] - side_nxt[i]
        t = side[i] / jnp.where(den != 0.0, den, 1.0)
        return verts[i] + t * (nxt[i] - verts[i])

    run = verts[jnp.mod(enter + idx, jnp.maximum(count, 1))]
    out = jnp.where(
        (idx == 0)[:, None],
        crossing(enter),
        jnp.where((idx <= kept)[:, None], run, crossing(leave)),
    )
    whole = (kept == count) | ~jnp.asarray(use, bool)
    verts_out = jnp.where(whole, verts, out)
    count_out = jnp.where(whole, count, jnp.where(kept == 0, 0, kept + 2))
    return verts_out, count_out.astype(jnp.int32)


def nearest_point(poly: polygon.Polygon, p):
    """(point (2,), distance ()): the point of a convex polygon nearest to p, p itself inside.

    Over all edges at once (loop-free, as polygon.distance): the same point as polygon.project
    for a valid polygon, zero-length edges allowed; distance +inf for an invalid one (the
    point is then p).
    """
    a = poly.vertices_m
    n = poly.n_max
    idx = jnp.arange(n)
    rows = idx < poly.count
    nxt = polygon.cyclic_neighbours(a, poly.count, 1)
    ab = nxt - a
    ap = jnp.broadcast_to(p, (n, 2)) - a
    ee = polygon.dot(ab, ab)
    t = jnp.clip(polygon.dot(ap, ab) / jnp.where(ee > 0, ee, 1.0), 0.0, 1.0)
    foot = a + t[:, None] * ab
    off = foot - jnp.broadcast_to(p, (n, 2))
    gap = jnp.where(rows, polygon.dot(off, off), jnp.inf)
    inside = jnp.all(jnp.where(rows, ab[:, 0] * ap[:, 1] - ab[:, 1] * ap[:, 0] >= 0.0, True))
    valid = polygon.validity(poly) == polygon.POLY_OK
    point = jnp.where(inside | ~valid, p, foot[jnp.argmin(gap)])
    dist = jnp.where(inside, 0.0, jnp.sqrt(jnp.min(gap)))
    return point, jnp.where(valid, dist, jnp.inf)
