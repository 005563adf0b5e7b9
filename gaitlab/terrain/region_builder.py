"""Steppable regions of box-stone layouts in JAX, vmapped over layouts (Kojio et al. Sec. IV).

The shapely pipeline of `gaitlab.regions` is the reference; this module gives the same region
sets for a batch of layouts at once, so that every rollout of a sweep can have its own layout.

A box stone's foothold (its top face projected on the ground, `terrain.footholds_m`) is a
parallelogram. A stone is *separated* when its foothold, dilated by the closing distance with
mitred corners, meets no other stone's: then the morphological closing leaves its foothold
as it is, the sole erosion and its corner test act on it alone (a rectangle, being connected,
lies on one component of the area), and its steppable region is the foothold with every
edge line moved inwards by the shrink margin plus the sole rectangle's support distance along
the edge's normal (Fig. 3; the rectangle faces +x, as in `regions.steppable_area`). That is
one convex piece of at most 4 vertices, computed here in closed form on the device.

Stones whose dilated footholds meet (closer than about 2 closing_m, or touching) form
*clusters* that the closing joins into non-convex footholds (Fig. 12). A layout with a
cluster, or with a stone whose corner is sharper than the mitre limit, is built whole by the
shapely pipeline on the host: the mitred erosions of a non-convex foothold leave spikes up to
regions.MITRE_LIMIT times the offset long, which can notch the regions of separated stones
nearby, so such a layout does not split into independent stones.

Everything the reference rounds is rounded the same way here (the 1e-9 m snap of the
footholds, the 12-decimal rounding of `polygon.from_points`, the float32 region vertices), so
computed in float64 the region sets agree with `regions.region_set` to the last bit but for
rounding ties; `surfaces` gives each region's height and normal as `sim.mjx.inputs.footholds_for`.
"""

import functools

import flax.struct
import jax
import jax.numpy as jnp
import numpy as np

from gaitlab import terrain
from gaitlab.core import polygon
from gaitlab.errors import GaitlabError
from gaitlab.terrain import Layout, regions

PIECE_VERTICES = 4  # vertices of a separated stone's region (a parallelogram)
SEPARATION_TOL_M = 1e-7  # dilated footholds closer than this count as meeting (host path)
MITRE_TOL = 1e-6  # relative margin below regions.MITRE_LIMIT for the device path
ROUND_DECIMALS = 12  # polygon.from_points rounds vertices to this many decimals
KEY_DECIMALS = 9  # regions.convex_pieces orders pieces by centroids rounded so
INSIDE_TOL_M = 1e-9  # inputs.footholds_for: tolerance of "centroid on the stone top"


@flax.struct.dataclass
class StoneRegions:
    """Separated stones' regions of one layout (batch axes may precede), in region-set order.

    vertices_m (K, 4, 2): each region's vertices, CCW from the lowest x (then y), rounded as
      `polygon.from_points` rounds them [m], ordered by centroid x then y as
      `regions.convex_pieces` orders them; rows at or beyond `pieces` are zero.
    pieces (): number of regions (those rows first).
    host (K,): stone k is in a cluster or has a corner past the mitre limit: the layout's
      region set is the shapely pipeline's (module docstring).
    close_pairs (): number of stone pairs whose dilated footholds meet.
    """

    vertices_m: jax.Array
    pieces: jax.Array
    host: jax.Array
    close_pairs: jax.Array


def _snap(x):
    """GEOS's fixed precision model of grid regions.SNAP_M: floor(x / g + 1/2) g (float64; in
    float32 the grid is below the rounding and x is kept)."""
    if x.dtype != jnp.float64:
        return x
    scale = 1.0 / regions.SNAP_M
    return jnp.floor(x * scale + 0.5) / scale


def foothold_corners(layout: Layout):
    """Footholds of one layout's K stones (JAX): (K, 4, 2) CCW [m], as `terrain.footholds_m`."""
    signs = jnp.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    half = jnp.asarray(layout.half_size_m)
    local = jnp.concatenate(
        [signs[None] * half[:, None, :2], jnp.zeros(half.shape[:1] + (4, 1), half.dtype)], axis=-1
    )
    rot = terrain.rotation_matrix(layout.rpy_rad, xp=jnp)  # (K, 3, 3)
    world = jnp.einsum("kij,kcj->kci", rot, local) + jnp.asarray(layout.top_center_m)[:, None]
    return world[..., :2]


def _edge_lines(corners):
    """Outward unit normals (K, 4, 2) and offsets (K, 4) of edges v_i -> v_{i+1}: n.x <= d."""
    e = jnp.roll(corners, -1, axis=-2) - corners
    length = jnp.sqrt(e[..., 0] ** 2 + e[..., 1] ** 2)
    n = jnp.stack([e[..., 1], -e[..., 0]], axis=-1) / jnp.maximum(length, 1e-30)[..., None]
    d = n[..., 0] * corners[..., 0] + n[..., 1] * corners[..., 1]
    return n, d


def _meet(n_a, d_a, n_b, d_b):
    """Intersection of the lines n_a.x = d_a and n_b.x = d_b (..., 2), and the determinant."""
    det = n_a[..., 0] * n_b[..., 1] - n_a[..., 1] * n_b[..., 0]
    safe = jnp.where(det != 0, det, 1.0)
    x = (d_a * n_b[..., 1] - d_b * n_a[..., 1]) / safe
    y = (n_a[..., 0] * d_b - n_b[..., 0] * d_a) / safe
    return jnp.stack([x, y], axis=-1), det


def _min_width(v):
    """`regions.min_width_m` of convex quadrilaterals (..., 4, 2) [m]."""
    e = jnp.roll(v, -1, axis=-2) - v  # (..., 4, 2)
    rel = v[..., None, :, :] - v[..., :, None, :]  # [edge i, vertex j]
    cross = e[..., :, None, 0] * rel[..., 1] - e[..., :, None, 1] * rel[..., 0]
    length = jnp.sqrt(e[..., 0] ** 2 + e[..., 1] ** 2)
    return jnp.min(jnp.max(jnp.abs(cross), axis=-1) / jnp.maximum(length, 1e-30), axis=-1)


def _shoelace(v):
    nxt = jnp.roll(v, -1, axis=-2)
    return 0.5 * jnp.sum(v[..., 0] * nxt[..., 1] - nxt[..., 0] * v[..., 1], axis=-1)


def _hull_order(v):
    """The vertices (..., 4, 2) of a CCW quadrilateral starting at the lowest x, then y."""
    x, y = v[..., 0], v[..., 1]
    first = x == jnp.min(x, axis=-1, keepdims=True)
    y_first = jnp.where(first, y, jnp.inf)
    start = jnp.argmax(first & (y == jnp.min(y_first, axis=-1, keepdims=True)), axis=-1)
    idx = (start[..., None] + jnp.arange(4)) % 4
    return jnp.take_along_axis(v, idx[..., None], axis=-2)


def stone_regions(
    layout: Layout, margin_m=regions.SHRINK_MARGIN_M, closing_m=regions.CLOSING_M, sole_half_m=None
) -> StoneRegions:
    """Regions of one layout's separated stones and which stones need the host (JAX).

    Same parameters as `regions.steppable_area`: margin_m, closing_m [m], sole_half_m (hx, hy)
    [m] or None (no sole erosion). Run in float64 to match the reference to the last bit; in
    float32 the regions move by float32 rounding and near-touching stones go to the host.
    """
    hx, hy = (0.0, 0.0) if sole_half_m is None else sole_half_m
    active = jnp.asarray(layout.active, bool)
    k = active.shape[0]
    corners = _snap(foothold_corners(layout))
    # Tolerances of the float64 tests, widened to float32 rounding where run in float32.
    wide = corners.dtype != jnp.float64
    sep_tol, slack_tol = (1e-5, 1e-5) if wide else (SEPARATION_TOL_M, 1e-12)
    flip = (_shoelace(corners) < 0)[:, None, None]  # footholds are CCW; be sure
    corners = jnp.where(flip, corners[:, ::-1], corners)
    n, d = _edge_lines(corners)
    n_prev = jnp.roll(n, 1, axis=-2)

    # Mitred dilation by closing_m (the closing's first half), and GEOS's mitre limit.
    cos_turn = n_prev[..., 0] * n[..., 0] + n_prev[..., 1] * n[..., 1]
    mitre_ratio = jnp.sqrt(2.0 / jnp.maximum(1.0 + cos_turn, 1e-30))
    sharp = jnp.any(mitre_ratio > regions.MITRE_LIMIT * (1.0 - MITRE_TOL), axis=-1)
    dilated = corners + closing_m * (n_prev + n) / jnp.maximum(1.0 + cos_turn, 1e-30)[..., None]

    # Separating axes of every pair of dilated footholds: the edge normals of both. proj[j, i, k]
    # spans stone k's dilated foothold along stone j's edge normal i.
    proj = jnp.einsum("jic,kvc->jikv", n, dilated)  # (K, 4, K, 4)
    lo, hi = jnp.min(proj, axis=-1), jnp.max(proj, axis=-1)  # (K, 4, K)
    own = jnp.arange(k)
    lo_own, hi_own = lo[own, :, own], hi[own, :, own]  # (K, 4)
    gap = jnp.maximum(lo - hi_own[:, :, None], lo_own[:, :, None] - hi)  # along j's normals
    by_own = jnp.any(gap > sep_tol, axis=1)  # (K, K)
    separated = by_own | by_own.T
    pair = active[:, None] & active[None, :] & ~jnp.eye(k, dtype=bool)
    close = pair & ~separated
    host = active & (jnp.any(close, axis=1) | sharp)

    # The reference's steps, each rounded to the snap grid as GEOS rounds its results: the
    # closing (out by closing_m, back in), the shrink, the sole erosion (every edge line in by
    # the rectangle's support distance along its normal).
    verts = corners
    ok = active & ~host
    steps = [(-closing_m, None), (closing_m, None), (margin_m, None), (0.0, (hx, hy))]
    for inward_m, rect in steps:
        if rect is None and inward_m == 0.0:
            continue
        if rect is not None and rect == (0.0, 0.0):
            continue
        nv, dv = _edge_lines(verts)
        offset = inward_m + (
            0.0 if rect is None else rect[0] * jnp.abs(nv[..., 0]) + rect[1] * jnp.abs(nv[..., 1])
        )
        offset = jnp.broadcast_to(offset, dv.shape)
        lines = dv - offset
        new, det = _meet(jnp.roll(nv, 1, axis=-2), jnp.roll(lines, 1, axis=-1), nv, lines)
        slack = lines[:, None, :] - jnp.einsum("kvc,kec->kve", new, nv)  # vertex v, edge e
        ok = ok & jnp.all(det > 0, axis=-1) & jnp.all(slack >= -slack_tol, axis=(1, 2))
        verts = _snap(new)
    area = _shoelace(verts)
    ok = ok & (area >= regions.MIN_AREA_M2) & (_min_width(verts) >= regions.SLIVER_WIDTH_M)

    key = jnp.round(jnp.mean(verts, axis=1), KEY_DECIMALS)  # (K, 2)
    key = jnp.where(ok[:, None], key, jnp.inf)
    order = jnp.lexsort((key[:, 1], key[:, 0]))
    rounded = _hull_order(jnp.round(verts, ROUND_DECIMALS))
    ok_sorted = ok[order]
    return StoneRegions(
        vertices_m=jnp.where(ok_sorted[:, None, None], rounded[order], 0.0),
        pieces=jnp.sum(ok).astype(jnp.int32),
        host=host,
        close_pairs=(jnp.sum(close) // 2).astype(jnp.int32),
    )


def surfaces(regions_set: polygon.Polygon, layout: Layout):
    """Height (M,) [m] and upward unit normal (M, 3) of the highest stone top under each
    region's centroid, level at 0 where none is: `sim.mjx.inputs.footholds_for`'s surfaces (JAX).

    regions_set: vertices (M, N, 2) float32, count (M,). The centroid is the float32 mean of a
    region's vertices; the heights are computed in the layout's precision, then cast to
    float32 (the Footholds of the controller).
    """
    verts = jnp.asarray(regions_set.vertices_m)
    count = jnp.asarray(regions_set.count)
    total = verts[:, 0]
    for i in range(1, verts.shape[1]):  # in vertex order, as NumPy's float32 mean sums
        total = total + jnp.where((i < count)[:, None], verts[:, i], 0.0)
    centroid = total / jnp.maximum(count, 1).astype(verts.dtype)[:, None]
    c = centroid.astype(jnp.asarray(layout.top_center_m).dtype)
    top = jnp.asarray(layout.top_center_m)
    rot = terrain.rotation_matrix(layout.rpy_rad, xp=jnp)  # (K, 3, 3)
    nrm = rot[..., :, 2]  # (K, 3)
    dxy = c[:, None, :] - top[None, :, :2]  # (M, K, 2)
    tilt = nrm[None, :, 0] * dxy[..., 0] + nrm[None, :, 1] * dxy[..., 1]
    z = top[None, :, 2] - tilt / nrm[None, :, 2]  # (M, K)
    rel = jnp.concatenate([dxy, (z - top[None, :, 2])[..., None]], axis=-1)  # (M, K, 3)
    local = jnp.einsum("kji,mkj->mki", rot, rel)
    inside = jnp.all(
        jnp.abs(local[..., :2]) <= jnp.asarray(layout.half_size_m)[None, :, :2] + INSIDE_TOL_M,
        axis=-1,
    )
    inside = inside & jnp.asarray(layout.active, bool)[None] & (count > 0)[:, None]
    score = jnp.where(inside, z, -jnp.inf)
    best = jnp.argmax(score, axis=1)
    found = jnp.any(inside, axis=1)
    top_z = jnp.where(found, jnp.take_along_axis(score, best[:, None], 1)[:, 0], 0.0)
    normal = jnp.where(found[:, None], nrm[best], jnp.array([0.0, 0.0, 1.0], nrm.dtype))
    return top_z.astype(jnp.float32), normal.astype(jnp.float32)


@functools.lru_cache(maxsize=16)
def _batched_stone_regions(margin_m, closing_m, sole_half_m):
    return jax.jit(
        jax.vmap(
            functools.partial(
                stone_regions, margin_m=margin_m, closing_m=closing_m, sole_half_m=sole_half_m
            )
        )
    )


_batched_surfaces = jax.jit(jax.vmap(surfaces))


@flax.struct.dataclass
class BuiltRegions:
    """Region sets of a batch of B layouts (host side, NumPy).

    regions: polygon.Polygon, vertices (B, M, N, 2) float32 [m], count (B, M).
    top_z_m (B, M) float32 [m], normal (B, M, 3) float32: each region's surface (`surfaces`).
    host_layouts (B,) bool: layouts with a cluster built by the shapely pipeline.
    """

    regions: polygon.Polygon
    top_z_m: np.ndarray
    normal: np.ndarray
    host_layouts: np.ndarray


def _layout(layouts: Layout, b: int) -> Layout:
    return Layout(
        *(
            np.asarray(getattr(layouts, f))[b]
            for f in ("top_center_m", "half_size_m", "rpy_rad", "active")
        )
    )


def _check_size(pieces: int, vertices, m_max: int, n_max: int, where: str):
    if pieces > m_max:
        raise GaitlabError(
            f"m_max: the layout's steppable area has {pieces} convex pieces, "
            f"more than m_max={m_max}{where}"
        )
    for i, v in enumerate(vertices):
        if v > n_max:
            raise GaitlabError(
                f"n_max: convex piece {i} has {v} vertices, more than n_max={n_max}{where}"
            )


def region_sets(
    layouts: Layout,
    *,
    m_max: int,
    n_max: int,
    margin_m=regions.SHRINK_MARGIN_M,
    closing_m=regions.CLOSING_M,
    sole_half_m=None,
    with_surfaces: bool = True,
) -> BuiltRegions:
    """`regions.region_set` of each of a batch of layouts (B, K), and their surfaces.

    Separated stones are built in float64 on the host's CPU device (there the builder equals
    the reference bit for bit, and a sweep's accelerator stays free for its rollouts),
    clustered stones by the shapely pipeline (module docstring). Raises GaitlabError, as
    regions.region_set does, when a layout needs more than m_max pieces or a piece more than
    n_max vertices.
    """
    if m_max < 1 or n_max < 3:
        raise GaitlabError(f"m_max, n_max: need >= 1 and >= 3, got {m_max}, {n_max}")
    sole = None if sole_half_m is None else (float(sole_half_m[0]), float(sole_half_m[1]))
    if np.ndim(layouts.active) != 2:
        raise GaitlabError(
            f"layouts: expected a batch (B, K), got active of shape {np.shape(layouts.active)}"
        )
    b_size = np.shape(layouts.active)[0]
    with jax.enable_x64(True), jax.default_device(jax.local_devices(backend="cpu")[0]):
        lay64 = Layout(
            *(
                np.asarray(getattr(layouts, f), np.float64)
                for f in ("top_center_m", "half_size_m", "rpy_rad")
            ),
            active=np.asarray(layouts.active, bool),
        )
        out = jax.device_get(_batched_stone_regions(float(margin_m), float(closing_m), sole)(lay64))
    k = lay64.k_stones
    verts = np.zeros((b_size, m_max, n_max, 2), np.float32)
    counts = np.zeros((b_size, m_max), np.int32)
    pieces = np.asarray(out.pieces)
    host_layouts = np.any(out.host, axis=1)
    simple = np.flatnonzero(~host_layouts)
    if simple.size:
        worst = simple[np.argmax(pieces[simple])]
        where = "" if b_size == 1 else f" (layout {worst} of the batch)"
        _check_size(int(pieces[worst]), [PIECE_VERTICES] * int(pieces[worst]), m_max, n_max, where)
        take, nv = min(m_max, k), min(n_max, PIECE_VERTICES)
        v = np.asarray(out.vertices_m[simple, :take, :nv], np.float32)  # (S, take, nv, 2)
        verts[simple, :take, :nv] = v
        verts[simple, :take, nv:] = v[:, :, -1:]
        counts[simple, :take] = np.where(np.arange(take) < pieces[simple, None], PIECE_VERTICES, 0)
    for b in np.flatnonzero(host_layouts):
        try:
            built = regions.region_set(
                _layout(lay64, b),
                m_max=m_max,
                n_max=n_max,
                margin_m=margin_m,
                closing_m=closing_m,
                sole_half_m=sole,
            )
        except ValueError as e:
            raise GaitlabError(
                f"{e}{'' if b_size == 1 else f' (layout {b} of the batch)'}"
            ) from None
        verts[b], counts[b] = built.vertices_m, built.count
    region_set = polygon.Polygon(vertices_m=verts, count=counts)
    if not with_surfaces:
        return BuiltRegions(
            regions=region_set, top_z_m=None, normal=None, host_layouts=host_layouts
        )
    with jax.enable_x64(True), jax.default_device(jax.local_devices(backend="cpu")[0]):
        top_z, normal = jax.device_get(_batched_surfaces(region_set, lay64))
    return BuiltRegions(
        regions=region_set,
        top_z_m=np.asarray(top_z),
        normal=np.asarray(normal),
        host_layouts=host_layouts,
    )


def region_set(
    layout: Layout,
    *,
    m_max: int,
    n_max: int,
    margin_m=regions.SHRINK_MARGIN_M,
    closing_m=regions.CLOSING_M,
    sole_half_m=None,
) -> polygon.Polygon:
    """`regions.region_set` of one layout (K stones), built as `region_sets` builds a batch."""
    batch = Layout(
        *(
            np.asarray(getattr(layout, f))[None]
            for f in ("top_center_m", "half_size_m", "rpy_rad", "active")
        )
    )
    built = region_sets(
        batch,
        m_max=m_max,
        n_max=n_max,
        margin_m=margin_m,
        closing_m=closing_m,
        sole_half_m=sole_half_m,
        with_surfaces=False,
    )
    return polygon.Polygon(vertices_m=built.regions.vertices_m[0], count=built.regions.count[0])
