"""Strategy `capture-region`: IHMC's one-step capture region and swing speed-up on regions.

After the walking controller of IHMC's open-source software (ihmc-open-robotics-software,
ihmc-common-walking-control-modules: captureRegion/OneStepCaptureRegionCalculator,
capturePoint/stepAdjustment/CaptureRegionStepAdjustmentController and
ErrorBasedStepAdjustmentController, capturePoint/SwingSpeedUpCalculator and
WalkingSingleSupportState.requestSwingSpeedUpIfNeeded), written anew as described here, for one
robot in the support-foot frame (see gaitlab.core.step_frame); x_CP the capture point, t the
remaining swing time, w omega, u = e^{w t}.

1. Swing speed-up. The plan puts the CMP at the support foot p0 (the foot frame's origin) and
   the CP on the nominal landing point x_nom at T_d, so the CP should now be at
   x_des = p0 + (x_nom - p0) e^{-w T_d}. When |x_CP - x_des| exceeds a threshold (IHMC's Atlas:
   0.05 m), or the nominal step has to move because it lies outside every region (IHMC's
   footstep adjustment also requests a speed-up), IHMC estimates how far along the plan the CP
   already is: x_CP projected onto the line x_des -> x_nom (onto the segment ahead of x_des),
   at distance d from p0, gives
       dt = ln(d / |x_des - p0|) / w,   t_est = max(T_d - dt, 0)
   (t_est = 0 for a degenerate plan, x_des = x_nom, as IHMC's estimate returns NaN there and
   its walking state then speeds the swing up to the limit). The swing is sped up, T_d ->
   t_est, only by a factor T_d / t_est above 1.1, never slowed down, and no further than to
   the lower limit: IHMC's minimum swing time for disturbance recovery caps the factor; here
   the limit is StepState's t_min_s (raised by its reach limit), the same limit the paper's
   strategies obey, so that the methods are compared under one hardware bound.
2. The one-step capture region for the remaining time t (OneStepCaptureRegionCalculator): the
   vertices v of the support polygon visible from x_CP (x_CP outside the polygon), each taken as
   a constant ZMP, give the CP at touchdown
       x_end(v) = v + (x_CP - v) e^{w t}                                    (Eq. 14 of the paper)
   and the region is the convex hull of these points and of points far out along the rays
   v -> x_end(v) (IHMC: at 100 x the step range): a step beyond the touchdown CP is capturable
   too, since the ZMP can hold the CP back until touchdown. The rays all pass through x_CP, so
   with the far points at infinity the region is the cone at x_CP between the outermost rays,
   beyond the chain x_end(v_a) .. x_end(v_b): a few half-planes, used as such here. With x_CP
   inside the support polygon the region is the whole plane (IHMC: the reachable region).
   IHMC intersects it with a reach circle; here the region set is already cut to the reachable
   rectangle (gaitlab.terrain.regions.reachable_regions), as for every strategy. IHMC shrinks
   the support polygon by 2 cm first; here it is used as given.
3. The landing point (CaptureRegionStepAdjustmentController: the footstep projected onto the
   capture region, then onto the reachable region and the planar region): the nominal landing
   point projected onto (capture region) n (region k) for every region, the nearest wins. When
   no region meets the capture region, the nominal point is projected onto the capture region
   and that point onto the nearest region (ErrorBasedStepAdjustmentController's two projections
   when the capture region is out of reach; status STATUS_NOT_CAPTURABLE). IHMC picks the
   planar region by the area of its intersection with the capture region, keeping the current
   one (CapturabilityBasedPlanarRegionDecider); this stateless decision takes the nearest.

No step-time lengthening, no angular momentum: the COG torque is zero.
"""

import dataclasses
import math

import flax.struct
import jax
import jax.numpy as jnp

from gaitlab.core import convex, footstep, polygon, step_frame
from gaitlab.errors import GaitlabError


@dataclasses.dataclass(frozen=True)
class CaptureRegionConfig:
    """Constants of the method (host side, static).

    icp_error_threshold_m: CP error that requests a swing speed-up (IHMC's Atlas: 0.05 m).
    min_speed_up_factor: a speed-up is applied only above this factor (IHMC: 1.1).
    """

    icp_error_threshold_m: float = 0.05
    min_speed_up_factor: float = 1.1

    def __post_init__(self):
        if not self.icp_error_threshold_m >= 0.0:
            raise GaitlabError(
                f"capture_region.icp_error_threshold_m: must be >= 0, got "
                f"{self.icp_error_threshold_m}"
            )
        if not (math.isfinite(self.min_speed_up_factor) and self.min_speed_up_factor >= 1.0):
            raise GaitlabError(
                f"capture_region.min_speed_up_factor: must be a finite number "
                f">= 1, got {self.min_speed_up_factor}"
            )


DEFAULT = CaptureRegionConfig()


def _line(a, b):
    """Outward unit normal and offset of the directed line a -> b (the inside on its left);
    zero for a = b."""
    e = b - a
    length = jnp.sqrt(polygon.dot(e, e))
    n = jnp.stack([e[..., 1], -e[..., 0]], axis=-1) / jnp.maximum(length, 1e-30)[..., None]
    n = jnp.where((length > 0)[..., None], n, 0.0)
    return n, polygon.dot(n, a)


@flax.struct.dataclass
class CaptureRegion:
    """The one-step capture region of one robot (module docstring, item 2), in the frame of
    the support polygon it was made from (N_MAX its vertex capacity).

    outside (): the CP lies outside the support polygon; if not, every landing is capturable
      and the rest is not used.
    chain_m (N_MAX, 2): x_end(v) of the visible vertices in the support's order, `chain` rows
      of them (the rest repeat the last); rays (N_MAX, 2): their unit directions away from x_CP.
    normals (N_MAX + 1, 2), offsets (N_MAX + 1,), active (N_MAX + 1,): the region as the
      half-planes n . x <= c (n outward, unit): the ray from the chain's last point and the
      one to its first, then the chain's edges; the active rows come first.
    """

    outside: jax.Array
    chain_m: jax.Array
    rays: jax.Array
    chain: jax.Array
    normals: jax.Array
    offsets: jax.Array
    active: jax.Array


def capture_region(cp_m, support: polygon.Polygon, omega_per_s, time_s) -> CaptureRegion:
    """One-step capture region for the remaining time t (module docstring, item 2).

    cp_m (2,); support: the support polygon (N_MAX vertices, CCW), same frame as cp_m;
    omega_per_s, time_s () >= 0.
    """
    n = support.n_max
    count = jnp.maximum(support.count, 1)
    idx = jnp.arange(n)
    normals, offsets = jax.vmap(polygon.edge_line, in_axes=(None, 0))(support, idx)
    violated = (
        (polygon.dot(normals, jnp.broadcast_to(cp_m, (n, 2))) - offsets > 0.0)
        & (idx < support.count)
        & jnp.any(normals != 0.0, axis=1)
    )
    prev = jnp.mod(idx - 1, count)
    visible = (violated | violated[prev]) & (idx < support.count)
    outside = jnp.any(violated) & (polygon.validity(support) == polygon.POLY_OK)
    start = jnp.argmax(visible & ~visible[prev])  # first vertex of the chain
    chain = jnp.maximum(jnp.sum(visible), 1).astype(jnp.int32)

    u = jnp.exp(jnp.minimum(omega_per_s * jnp.maximum(time_s, 0.0), footstep.MAX_OMEGA_T))
    order = jnp.mod(start + jnp.minimum(idx, chain - 1), count)  # the chain, in order
    verts = support.vertices_m[order]
    away = jnp.broadcast_to(cp_m, (n, 2)) - verts  # v -> x_CP
    chain_m = verts + u * away  # Eq. 14
    rays = away / jnp.maximum(jnp.sqrt(polygon.dot(away, away)), 1e-30)[:, None]
    edge_n, edge_c = _line(chain_m[:-1], chain_m[1:])
    last, first = chain_m[chain - 1], chain_m[0]
    last_n, last_c = _line(last, last + rays[chain - 1])  # from the last point, outwards
    first_n, first_c = _line(first + rays[0], first)  # inwards, to the first point
    return CaptureRegion(
        outside=outside,
        chain_m=chain_m,
        rays=rays,
        chain=chain,
        normals=jnp.concatenate([last_n[None], first_n[None], edge_n]),
        offsets=jnp.concatenate([last_c[None], first_c[None], edge_c]),
        active=jnp.concatenate([outside[None], outside[None], (idx[:-1] < chain - 1) & outside]),
    )


def region_polygon(region: CaptureRegion, cp_m, far_m: float) -> polygon.Polygon:
    """The capture region cut off far_m beyond its farthest touchdown point, for display: a CCW
    Polygon of 2 N_MAX vertices, the chain then its far points back from the chain's end
    (IHMC's polygon); count 0 when the CP is inside the support polygon."""
    n = region.chain_m.shape[0]
    k = region.chain
    off = region.chain_m - jnp.broadcast_to(cp_m, (n, 2))
    reach = jnp.max(jnp.sqrt(polygon.dot(off, off))) + far_m
    far = jnp.broadcast_to(cp_m, (n, 2)) + reach * region.rays
    rows = jnp.arange(2 * n)
    near = rows < k
    pick = jnp.clip(jnp.where(near, rows, 2 * k - 1 - rows), 0, n - 1)
    out = jnp.where(near[:, None], region.chain_m[pick], far[pick])
    out = jnp.where((rows < 2 * k)[:, None], out, far[0])
    return polygon.Polygon(
        vertices_m=out, count=jnp.where(region.outside, 2 * k, 0).astype(jnp.int32)
    )


def speed_up_time(
    cp_m, nominal_m, omega_per_s, time_s, t_min_s, config: CaptureRegionConfig, request=False
):
    """Swing speed-up (module docstring, item 1), support-foot frame (p0 at the origin).

    cp_m, nominal_m (2,); omega_per_s, time_s (nominal T_d), t_min_s (its lower limit) ().
    request: the nominal step has to move (also requests a speed-up, as in IHMC).
    Returns (t, sped_up, at_limit): T_d <= time_s, whether it was shortened, whether the lower
    limit stopped it.
    """
    w = omega_per_s
    desired = nominal_m * jnp.exp(-jnp.minimum(w * time_s, footstep.MAX_OMEGA_T))
    error = jnp.sqrt(polygon.dot(cp_m - desired, cp_m - desired))
    segment = nominal_m - desired
    seg2 = polygon.dot(segment, segment)
    degenerate = seg2 < 1e-20
    s = polygon.dot(cp_m - desired, segment) / jnp.where(degenerate, 1.0, seg2)
    s = jnp.where(s < 0.0, s, jnp.minimum(s, 1.0))  # the line behind, the segment ahead
    projected = desired + s * segment
    ratio = jnp.sqrt(
        polygon.dot(projected, projected) / jnp.maximum(polygon.dot(desired, desired), 1e-30)
    )
    dt = jnp.where(ratio < 1e-3, 0.0, jnp.log(jnp.maximum(ratio, 1e-3)) / w)
    t_est = jnp.where(degenerate, 0.0, jnp.maximum(time_s - dt, 0.0))
    requested = (error > config.icp_error_threshold_m) | request
    apply = requested & (t_est * config.min_speed_up_factor < time_s)
    t = jnp.minimum(jnp.maximum(t_est, t_min_s), time_s)
    sped_up = apply & (t < time_s)
    return jnp.where(sped_up, t, time_s), sped_up, sped_up & (t_est < t_min_s)


def intersect_region(region: CaptureRegion, poly: polygon.Polygon) -> polygon.Polygon:
    """A convex polygon (N, 2) cut by the capture region's half-planes, with N + N_MAX + 1
    rows; count 0 when empty or of no area; the polygon itself when the CP is inside the
    support polygon."""
    lines = region.normals.shape[0]
    last = polygon.vertex(poly, -1)
    verts = jnp.concatenate([poly.vertices_m, jnp.broadcast_to(last, (lines, 2))])
    n_active = jnp.sum(region.active)  # the active rows come first

    def body(state):
        j, verts, count = state
        verts, count = convex.clip(verts, count, region.normals[j], region.offsets[j])
        return j + 1, verts, count

    _, verts, count = jax.lax.while_loop(
        lambda state: state[0] < n_active, body, (jnp.int32(0), verts, poly.count.astype(jnp.int32))
    )
    out = polygon.Polygon(vertices_m=verts, count=count)
    return polygon.Polygon(
        vertices_m=verts, count=jnp.where(polygon.validity(out) == polygon.POLY_OK, count, 0)
    )


def nearest_in_region(region: CaptureRegion, p):
    """The point of the capture region nearest to p (p itself inside, or when the CP is
    inside the support polygon): the nearest feasible one of the projections onto each
    boundary line and of the lines' pairwise crossings (exact in the plane)."""
    n, c, use = region.normals, region.offsets, region.active
    lines = n.shape[0]
    scale = 1.0 + jnp.max(jnp.where(use, jnp.abs(c), 0.0)) + jnp.max(jnp.abs(p))
    tol = 100.0 * jnp.finfo(p.dtype).eps * scale

    def feasible(x):
        return jnp.all(
            jnp.where(use, polygon.dot(n, jnp.broadcast_to(x, (lines, 2))) - c <= tol, True)
        )

    on_line = (
        jnp.broadcast_to(p, (lines, 2))
        - (polygon.dot(n, jnp.broadcast_to(p, (lines, 2))) - c)[:, None] * n
    )
    i, j = jnp.triu_indices(lines, 1)
    det = n[i, 0] * n[j, 1] - n[i, 1] * n[j, 0]
    ok_det = jnp.abs(det) > 1e-12
    det = jnp.where(ok_det, det, 1.0)
    cross = jnp.stack(
        [(c[i] * n[j, 1] - c[j] * n[i, 1]) / det, (n[i, 0] * c[j] - n[j, 0] * c[i]) / det], axis=1
    )
    cand = jnp.concatenate([on_line, cross])
    cand_ok = jnp.concatenate([use, use[i] & use[j] & ok_det])
    cand_ok = cand_ok & jax.vmap(feasible)(cand)
    off = cand - jnp.broadcast_to(p, cand.shape)
    best = cand[jnp.argmin(jnp.where(cand_ok, polygon.dot(off, off), jnp.inf))]
    return jnp.where(~region.outside | feasible(p) | ~jnp.any(cand_ok), p, best)


def choose_landing(nominal_m, region: CaptureRegion, regions: polygon.Polygon, region_valid):
    """Landing point for a capture region (module docstring, item 3), one frame throughout.

    nominal_m (2,); regions (M, N, 2), region_valid (M,). Returns (landing (2,), region index
    () (-1: none valid), capturable ()): capturable False when no valid region meets the
    capture region.
    """
    inter = jax.vmap(intersect_region, in_axes=(None, 0))(region, regions)
    inter_ok = region_valid & (inter.count > 0)
    point_k, dist_k = jax.vmap(convex.nearest_point, in_axes=(0, None))(inter, nominal_m)
    near = jnp.argmin(jnp.where(inter_ok, dist_k, jnp.inf))
    # No region meets it: the nominal point onto the capture region, then onto the nearest region.
    target = nearest_in_region(region, nominal_m)
    back_k, back_dist_k = jax.vmap(convex.nearest_point, in_axes=(0, None))(regions, target)
    nearest = jnp.argmin(jnp.where(region_valid, back_dist_k, jnp.inf))
    capturable = jnp.any(inter_ok)
    any_valid = jnp.any(region_valid)
    landing = jnp.where(capturable, point_k[near], jnp.where(any_valid, back_k[nearest], target))
    index = jnp.where(capturable, near, jnp.where(any_valid, nearest, -1))
    return landing, index.astype(jnp.int32), capturable


def decide(
    state: footstep.StepState,
    support: polygon.Polygon,
    regions: polygon.Polygon,
    params: footstep.StepParams,
    region_safety=None,
    config: CaptureRegionConfig = DEFAULT,
) -> footstep.FootstepDecision:
    """Landing point and step time of strategy `capture-region` for one robot (world frame).

    Same inputs and outputs as footstep.decide_footstep (without its strategy); params and
    region_safety are not used (no torque, regions chosen by distance). The COG torque is
    zero; case: (a) nothing changed, (b) the landing point, (e) the step time.
    """
    del params, region_safety
    f = step_frame.prepare(state, support, regions)
    nominal = f.nominal_m
    # A nominal step outside every region has to move, which also requests a speed-up (IHMC).
    in_region = jnp.any(
        jax.vmap(convex.nearest_point, in_axes=(0, None))(f.regions, nominal)[1] <= 0.0
    )
    moves = jnp.any(f.region_valid) & ~in_region
    t, sped_up, _ = speed_up_time(
        f.cp_m, nominal, f.omega_per_s, f.t0_s, f.t_min_s, config, request=moves
    )
    region = capture_region(f.cp_m, f.support, f.omega_per_s, t)
    landing, index, capturable = choose_landing(nominal, region, f.regions, f.region_valid)
    # The swing must still reach the landing point: a sped-up T_d no shorter than the reach
    # limit, and never longer than the nominal one.
    low = jnp.maximum(f.t_min_s, step_frame.reach_time(f, landing))
    t = jnp.where(sped_up, jnp.minimum(jnp.maximum(t, low), f.t0_s), f.t0_s)
    at_min = sped_up & (t < f.t0_s) & (t <= low)
    any_valid = jnp.any(f.region_valid)
    status = (
        jnp.where(at_min, footstep.STATUS_TIME_AT_MIN, 0)
        | jnp.where(any_valid, 0, footstep.STATUS_NO_REGION)
        | jnp.where(capturable | ~any_valid, 0, footstep.STATUS_NOT_CAPTURABLE)
    )
    return step_frame.finish(
        f, state, landing, t, index, step_frame.change_case(f, landing, t), status
    )
