"""Steppable regions, Kojio et al. Section IV (Figs. 3, 4, 9b, 12).

Host side, once per layout (the paper runs it online at about 15 Hz):
footholds -> union -> morphological closing, joining footholds closer than 2 closing_m so a
sole can stand on two stones at once (Fig. 12) -> shrink by the sole margin (Fig. 3) ->
erosion by the sole rectangle, each of its corner contacts on an unclosed foothold ->
convex partition: constrained Delaunay triangles (shapely/GEOS) merged greedily into few
convex pieces (Section IV-A) -> a padded region set, a batched `polygon.Polygon` with
vertices (M_MAX, N_MAX, 2) and counts (M_MAX,).

JAX side, every control tick: each region intersected with the reachable rectangle relative
to the support foot (Section IV-B, Fig. 4).

Offsets use mitred joins, so every region stays a polygon with straight edges: a convex
corner of a foothold stays a corner after shrinking, as in Fig. 3.
"""

import heapq
import itertools

import flax.struct
import jax
import jax.numpy as jnp
import numpy as np
import shapely
import shapely.affinity
import shapely.ops

from gaitlab.core import paper, polygon
from gaitlab.terrain import Layout, foothold_polygons

SHRINK_MARGIN_M = paper.SHRINK_MARGIN_M  # the authors' foothold shrink
CLOSING_M = 0.03  # footholds closer than 2 * CLOSING_M are joined
MITRE_LIMIT = 10.0  # mitred offsets keep corners sharper than ~11 deg as corners
SNAP_M = 1e-9  # foothold coordinates are snapped to this grid before the union
SIMPLIFY_M = 1e-6  # vertices this close to the line of their neighbours are dropped
COLLINEAR_TOL = 1e-9  # |cross| / (|a| |b|) below this counts as a straight angle
SLIVER_WIDTH_M = 0.01  # a convex piece narrower than this (minimum width) is a sliver
MIN_AREA_M2 = 1e-6  # polygons (and holes) of the shrunk foothold smaller than this vanish


def steppable_area(
    layout: Layout, *, margin_m=SHRINK_MARGIN_M, closing_m=CLOSING_M, sole_half_m=None
) -> shapely.MultiPolygon:
    """Union of the footholds, closed by closing_m and shrunk by margin_m [m] (Figs. 3, 12).

    With sole_half_m = (hx, hy) the area is also eroded by the sole rectangle (feet facing +x),
    so that a landing point inside it keeps the whole sole on the footholds (Section IV-A: "not
    only the point but also the whole sole are inside the region"), and each of the sole's four
    corners must lie on the shrunk footholds themselves, unclosed: the humanoid touches the
    ground only with a contact sphere at each corner (the humanoid's MJCF), so a sole straddling
    a gap the closing joined (Fig. 12) stands only with its heel on one side and its toe on the
    other, never with a corner over the gap.
    """
    if not (np.isfinite(margin_m) and margin_m >= 0):
        raise ValueError(f"margin_m: must be a finite number >= 0, got {margin_m}")
    if not (np.isfinite(closing_m) and closing_m >= 0):
        raise ValueError(f"closing_m: must be a finite number >= 0, got {closing_m}")
    # Snapping to a fine grid makes the edges of touching stones coincide, so they unite.
    footholds = shapely.union_all(shapely.set_precision(foothold_polygons(layout), SNAP_M))
    opts = dict(join_style="mitre", mitre_limit=MITRE_LIMIT)
    area = footholds
    if closing_m > 0:
        area = area.buffer(closing_m, **opts).buffer(-closing_m, **opts)
    if margin_m > 0:
        area = area.buffer(-margin_m, **opts)
        footholds = footholds.buffer(-margin_m, **opts)
    if sole_half_m is not None:
        area = erode_by_rectangle(area, *sole_half_m)
        hx, hy = sole_half_m
        for cx, cy in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)):
            area = area.intersection(shapely.affinity.translate(footholds, -cx, -cy))
    return _clean(area)


def dilate_by_rectangle(area, half_x_m: float, half_y_m: float):
    """Minkowski sum of a polygonal area with the rectangle [-hx, hx] x [-hy, hy] (exact).

    The sum of a polygon and a convex set is the polygon united with the sweep of the set along
    each boundary edge, and each sweep is the convex hull of the set at the edge's two ends.
    """
    corners = np.array(
        [[-half_x_m, -half_y_m], [half_x_m, -half_y_m], [half_x_m, half_y_m], [-half_x_m, half_y_m]]
    )
    pieces = [area]
    for poly in getattr(area, "geoms", [area]):
        for ring in [poly.exterior, *poly.interiors]:
            xy = np.asarray(ring.coords)
            for a, b in zip(xy[:-1], xy[1:]):
                pieces.append(
                    shapely.MultiPoint(np.concatenate([a + corners, b + corners])).convex_hull
                )
    return shapely.union_all(pieces)


def erode_by_rectangle(area, half_x_m: float, half_y_m: float):
    """Points whose rectangle [-hx, hx] x [-hy, hy] around them lies in the area (exact)."""
    if not (np.isfinite(half_x_m) and np.isfinite(half_y_m) and half_x_m >= 0 and half_y_m >= 0):
        raise ValueError(f"sole_half_m: need two finite numbers >= 0, got ({half_x_m}, {half_y_m})")
    if area.is_empty or (half_x_m == 0 and half_y_m == 0):
        return area
    pad = 2.0 * max(half_x_m, half_y_m) + 1.0
    x0, y0, x1, y1 = area.bounds
    outside = shapely.box(x0 - pad, y0 - pad, x1 + pad, y1 + pad).difference(area)
    return area.difference(dilate_by_rectangle(outside, half_x_m, half_y_m))


def _clean(area) -> shapely.MultiPolygon:
    """Drop tiny parts and holes, and vertices on straight lines."""
    area = shapely.simplify(area, SIMPLIFY_M, preserve_topology=True)
    parts = []
    for poly in getattr(area, "geoms", [area]):
        if not isinstance(poly, shapely.Polygon) or poly.area < MIN_AREA_M2:
            continue
        holes = [h for h in poly.interiors if shapely.Polygon(h).area >= MIN_AREA_M2]
        parts.append(shapely.Polygon(poly.exterior, holes))
    return shapely.MultiPolygon(parts)


def _cross2(a, b):
    return a[0] * b[1] - a[1] * b[0]


def _cross(o, a, b):
    return _cross2((a[0] - o[0], a[1] - o[1]), (b[0] - o[0], b[1] - o[1]))


def _turn(points, i, j, k):
    """Normalised turn of the path points[i] -> points[j] -> points[k]: > 0 left, ~0 straight."""
    a, b, c = points[i], points[j], points[k]
    scale = np.hypot(*(b - a)) * np.hypot(*(c - b))
    return _cross(a, b, c) / scale


def _is_convex(cycle, points) -> bool:
    n = len(cycle)
    return all(
        _turn(points, cycle[i - 1], cycle[i], cycle[(i + 1) % n]) >= -COLLINEAR_TOL
        for i in range(n)
    )


def _merge_cycles(a, b, u, v):
    """Join CCW cycles a (with edge u -> v) and b (with edge v -> u) across that edge."""
    ia, ib = a.index(v), b.index(u)
    path_a = a[ia:] + a[:ia]  # v ... u
    path_b = b[ib:] + b[:ib]  # u ... v
    return path_a[:-1] + path_b[:-1]  # v ... (u) ... before v


def _edges(cycle):
    return [(cycle[i], cycle[(i + 1) % len(cycle)]) for i in range(len(cycle))]


def _strip_straight(cycle, points):
    keep = [
        c
        for i, c in enumerate(cycle)
        if abs(_turn(points, cycle[i - 1], c, cycle[(i + 1) % len(cycle)])) > COLLINEAR_TOL
    ]
    return keep


def _area(cycle, points):
    p = points[cycle]
    return 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))


def _reflex_cuts(poly: shapely.Polygon) -> list[shapely.LineString]:
    """Diagonals that join two reflex vertices and make both convex, shortest first, pairwise
    disjoint: the cuts an optimal partition of a staircase or comb-shaped foothold makes."""
    poly = shapely.orient_polygons(poly)  # exterior CCW, holes CW: the interior is on the left
    reflex = []
    for ring in [poly.exterior, *poly.interiors]:
        pts = np.asarray(ring.coords[:-1], dtype=np.float64)
        for i in range(len(pts)):
            prev, cur, nxt = pts[i - 1], pts[i], pts[(i + 1) % len(pts)]
            if _cross(prev, cur, nxt) < 0:
                reflex.append((cur, nxt - cur, prev - cur))
    candidates = []
    for (p, pa, pb), (q, qa, qb) in itertools.combinations(reflex, 2):
        d = q - p
        # Splits p's angle (from edge direction pa round to pb) and q's into two convex angles.
        splits = (
            _cross2(pa, d) >= 0
            and _cross2(d, pb) >= 0
            and _cross2(qa, -d) >= 0
            and _cross2(-d, qb) >= 0
        )
        if not splits:
            continue
        inner = shapely.LineString([p + 1e-9 * d, q - 1e-9 * d])
        if poly.contains(inner):
            candidates.append((float(np.hypot(*d)), tuple(p), tuple(q)))
    cuts, used = [], set()
    for _, p, q in sorted(candidates):
        line = shapely.LineString([p, q])
        if p in used or q in used or any(line.crosses(c) or line.overlaps(c) for c in cuts):
            continue
        cuts.append(line)
        used |= {p, q}
    return cuts


def convex_partition(poly: shapely.Polygon) -> list[np.ndarray]:
    """Split a polygon (holes allowed) into few convex pieces, each (n, 2) CCW [m].

    First the polygon is cut along diagonals between pairs of reflex vertices that each make
    both ends convex; then each part is triangulated (constrained Delaunay) and its triangles
    are merged greedily across shared edges whenever the union stays convex (Hertel-Mehlhorn).
    """
    cuts = _reflex_cuts(poly)
    parts = shapely.ops.split(poly, shapely.MultiLineString(cuts)).geoms if cuts else [poly]
    return [piece for part in parts for piece in _merge_triangles(part)]


def _merge_triangles(poly: shapely.Polygon) -> list[np.ndarray]:
    """Hertel-Mehlhorn on a constrained Delaunay triangulation; the smallest piece is merged
    first, so thin triangles are absorbed before large pieces grow."""
    triangles = shapely.constrained_delaunay_triangles(poly).geoms
    index, points, pieces = {}, [], []
    for tri in triangles:
        coords = shapely.orient_polygons(tri).exterior.coords[:-1]
        cycle = []
        for xy in coords:
            if xy not in index:
                index[xy] = len(points)
                points.append(xy)
            cycle.append(index[xy])
        pieces.append(cycle)
    points = np.asarray(points, dtype=np.float64)
    areas = [_area(c, points) for c in pieces]
    owner = {}  # directed edge -> piece id
    for pid, cycle in enumerate(pieces):
        for e in _edges(cycle):
            owner[e] = pid
    alive = set(range(len(pieces)))
    heap = [(areas[p], p) for p in alive]
    heapq.heapify(heap)
    while heap:
        _, pid = heapq.heappop(heap)
        if pid not in alive:
            continue
        best = None
        for u, v in _edges(pieces[pid]):
            other = owner.get((v, u))
            if other is None or other == pid:
                continue
            merged = _merge_cycles(pieces[pid], pieces[other], u, v)
            if _is_convex(merged, points) and (best is None or areas[other] < best[0]):
                best = (areas[other], other, merged)
        if best is None:
            continue
        _, other, merged = best
        new = len(pieces)
        pieces.append(merged)
        areas.append(areas[pid] + areas[other])
        alive -= {pid, other}
        alive.add(new)
        for e in _edges(merged):
            owner[e] = new
        heapq.heappush(heap, (areas[new], new))
    return [points[_strip_straight(pieces[p], points)] for p in sorted(alive)]


def min_width_m(vertices) -> float:
    """Minimum width of a convex polygon (n, 2) [m]: the least, over its edges, of the
    largest distance of a vertex from that edge's line."""
    v = np.asarray(vertices, dtype=np.float64)
    widths = []
    for a, b in zip(v, np.roll(v, -1, axis=0)):
        e = b - a
        cross = e[0] * (v[:, 1] - a[1]) - e[1] * (v[:, 0] - a[0])
        widths.append(np.max(np.abs(cross)) / np.hypot(*e))
    return float(min(widths))


def convex_pieces(
    layout: Layout, *, margin_m=SHRINK_MARGIN_M, closing_m=CLOSING_M, sole_half_m=None
) -> list[np.ndarray]:
    """Convex pieces of a layout's shrunk steppable area, each (n, 2) CCW [m], ordered by
    centroid x then y (the order in which footstep.py tries them, Section V-B).

    Slivers, pieces narrower than SLIVER_WIDTH_M, are left out: they come from notches a few
    millimetres deep where footholds almost line up, and no landing point stays inside one.
    Leaving them out only removes steppable area, never adds any.
    """
    area = steppable_area(layout, margin_m=margin_m, closing_m=closing_m, sole_half_m=sole_half_m)
    pieces = [
        p for part in area.geoms for p in convex_partition(part) if min_width_m(p) >= SLIVER_WIDTH_M
    ]
    return sorted(pieces, key=lambda p: tuple(np.round(p.mean(axis=0), 9)))


def region_set(
    layout: Layout,
    *,
    m_max: int,
    n_max: int,
    margin_m=SHRINK_MARGIN_M,
    closing_m=CLOSING_M,
    sole_half_m=None,
) -> polygon.Polygon:
    """Padded region set of one layout: vertices (m_max, n_max, 2) [m], counts (m_max,).

    Raises ValueError if the layout needs more than m_max pieces or a piece has more than
    n_max vertices.
    """
    pieces = convex_pieces(layout, margin_m=margin_m, closing_m=closing_m, sole_half_m=sole_half_m)
    if len(pieces) > m_max:
        raise ValueError(
            f"m_max: the layout's steppable area has {len(pieces)} convex pieces, "
            f"more than m_max={m_max}"
        )
    polys = []
    for i, piece in enumerate(pieces):
        if len(piece) > n_max:
            raise ValueError(
                f"n_max: convex piece {i} has {len(piece)} vertices, more than n_max={n_max}"
            )
        polys.append(polygon.from_points(piece, n_max))
    return polygon.stack(polys, m_max, n_max)


@flax.struct.dataclass
class ReachableRect:
    """Reachable landing rectangle in the support foot's frame (Section IV-B, Fig. 4) [m].

    x is forward; y is towards the swing foot (mirrored for a right swing foot).
    """

    x_min_m: float = -0.3
    x_max_m: float = 0.6
    y_min_m: float = 0.15
    y_max_m: float = 0.45


def reachable_rect(support_xy_m, support_yaw_rad, swing_is_left, reach: ReachableRect):
    """The reachable rectangle in the world frame as a 4-vertex Polygon (JAX, one robot).

    support_xy_m (2,) [m], support_yaw_rad () [rad], swing_is_left () bool.
    """
    side = jnp.where(swing_is_left, 1.0, -1.0)
    y_a, y_b = side * reach.y_min_m, side * reach.y_max_m
    y_lo, y_hi = jnp.minimum(y_a, y_b), jnp.maximum(y_a, y_b)
    local = jnp.stack(
        [
            jnp.stack([reach.x_min_m, y_lo]),
            jnp.stack([reach.x_max_m, y_lo]),
            jnp.stack([reach.x_max_m, y_hi]),
            jnp.stack([reach.x_min_m, y_hi]),
        ]
    )
    c, s = jnp.cos(support_yaw_rad), jnp.sin(support_yaw_rad)
    rot = jnp.stack([jnp.stack([c, -s]), jnp.stack([s, c])])
    rect = polygon.Polygon(vertices_m=local, count=jnp.asarray(4, jnp.int32))
    return polygon.transform(rect, rot, support_xy_m)


def reachable_regions(
    regions: polygon.Polygon,
    support_xy_m,
    support_yaw_rad,
    swing_is_left,
    reach: ReachableRect = ReachableRect(),
) -> polygon.Polygon:
    """Each region intersected with the reachable rectangle (Section IV-B, Fig. 4; JAX).

    regions: vertices (M_MAX, N_MAX, 2), counts (M_MAX,). Returns vertices
    (M_MAX, N_MAX + 4, 2) and counts (M_MAX,); an empty intersection has count 0.
    """
    rect = reachable_rect(support_xy_m, support_yaw_rad, swing_is_left, reach)
    return jax.vmap(polygon.intersect, in_axes=(0, None))(regions, rect)
