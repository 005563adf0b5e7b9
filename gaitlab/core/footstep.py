"""Modification of landing position, step time and COG torque on steppable regions.

Kojio et al. Section V: for one convex region, Eq. 18 (inside test), the circular capture region
CCR (Eq. 19-30), the rectangular capture region RCR step time (Eq. 31-34) and the COG torque for
the deficient length (Eq. 35); for a set of regions, the dot-product choice of Eq. 36-37.
Strategies `capture-region` and `dcm-timing` are two other published step-adjustment methods
(gaitlab.core.capture_region, gaitlab.core.dcm_timing) behind the same call, for comparison.
Optionally the lower limit of the step time depends on how far the swing foot still has to go
(StepState's reach limit): the paper sets that limit so that the hardware can make the step.

Frames: inputs and outputs are in the world frame; the computation runs, as in the paper, in the
support-foot frame (origin at the support foot, x along its heading). Time: t = 0 is now;
`time_to_liftoff_s` is T_d, the time at which the CP must reach the landing point (Eq. 7).

Sign convention of the torque (Eq. 35): the paper's tau_y = M g (x_des - x_hat)/(1 - e^{w T}) is
negative for a forward deficiency. Here the output `cog_torque_nm` is the physical rate of
centroidal angular momentum dL/dt about world x and y, which moves the centroidal moment pivot
(CMP) to ZMP + cmp_offset with dL/dt = M g (-offset_y, offset_x); the paper's tau_y equals
-dL_y/dt in the foot frame. tests/test_footstep.py checks it on a simulated LIPM with a flywheel.
"""

import enum

import flax.struct
import jax
import jax.numpy as jnp
import numpy as np

from gaitlab.core import batch_cond, paper, polygon
from gaitlab.core.lipm import GRAVITY_MPS2


class Strategy(enum.IntEnum):
    """What the step modification may change (the strategy switch of the sweeps)."""

    NONE = 0  # nominal landing point and time kept
    POSITION = 1  # CP-based landing point (RCR at the nominal time), regions ignored
    POSITION_REGION = 2  # ... projected onto the best region, time fixed
    POSITION_TIME = 3  # CCR + RCR: position and time, no COG torque
    FULL = 4  # the paper: position, time and COG torque
    CAPTURE_REGION = 5  # IHMC's one-step capture region and swing speed-up (capture_region)
    DCM_TIMING = 6  # Khadiv et al.'s step location and timing QP (dcm_timing)


STRATEGY_NAMES = {
    "none": Strategy.NONE,
    "position": Strategy.POSITION,
    "position+region": Strategy.POSITION_REGION,
    "position+time": Strategy.POSITION_TIME,
    "full": Strategy.FULL,
    "capture-region": Strategy.CAPTURE_REGION,
    "dcm-timing": Strategy.DCM_TIMING,
}


def strategy_from_name(name: str) -> Strategy:
    """Strategy for its name; ValueError listing the valid names otherwise."""
    try:
        return STRATEGY_NAMES[name]
    except KeyError:
        raise ValueError(
            f"strategy: unknown {name!r}; expected one of {', '.join(STRATEGY_NAMES)}"
        ) from None


class Case(enum.IntEnum):
    """Which parameters were modified, Fig. 5 (a)-(f)."""

    A_NOTHING = 0  # landing point already in a region (Eq. 18)
    B_POSITION = 1  # CCR meets the region at the nominal time (Eq. 21): position only
    C_POSITION_TIME = 2  # CCR moved to touch the edge line (Eq. 25-28)
    D_LIMITED = 3  # tangent point limited to the edge (Eq. 30)
    E_RCR_TIME = 4  # RCR step time (Eq. 31-32), within its limits
    F_TORQUE = 5  # time at its limit; deficient length compensated by torque (Eq. 33-35)


CASE_LABELS = ("a", "b", "c", "d", "e", "f")


class StepStatus(enum.IntFlag):
    """Bit flags of a decision's status (int32 inside jit; 0 = nothing to report)."""

    NO_REGION = 1  # no valid region: the balance landing point is kept
    NO_TANGENT = 2  # Eq. 25 failed: Eq. 29 applied
    TIME_AT_MIN = 4  # step time limited from below
    TIME_AT_MAX = 8  # step time limited from above
    TORQUE_CLAMPED = 16  # COG torque clamped to torque_max_nm
    BAD_INPUT = 32  # non-finite state: nominal step returned
    BAD_SUPPORT = 64  # degenerate support polygon: nominal step returned
    NOT_CAPTURABLE = 128  # capture-region: no region meets the one-step capture region
    QP_INACCURATE = 256  # dcm-timing: the chosen QP did not converge to its tolerance


# The flags by their module names (the members themselves).
STATUS_NO_REGION = StepStatus.NO_REGION
STATUS_NO_TANGENT = StepStatus.NO_TANGENT
STATUS_TIME_AT_MIN = StepStatus.TIME_AT_MIN
STATUS_TIME_AT_MAX = StepStatus.TIME_AT_MAX
STATUS_TORQUE_CLAMPED = StepStatus.TORQUE_CLAMPED
STATUS_BAD_INPUT = StepStatus.BAD_INPUT
STATUS_BAD_SUPPORT = StepStatus.BAD_SUPPORT
STATUS_NOT_CAPTURABLE = StepStatus.NOT_CAPTURABLE
STATUS_QP_INACCURATE = StepStatus.QP_INACCURATE

MAX_OMEGA_T = 30.0  # e^{w T} is evaluated with w T clamped here (float32-safe)
ROUNDING_ULPS = 16.0  # lengths closer than this many ulps of their scale count as equal


@flax.struct.dataclass
class StepParams:
    """Parameters of the step modification (arrays, so that sweeps may vary them).

    ccr_radius_m: r, the circular sole of the CCR (Fig. 6).
    mass_kg, gravity_mps2: M and g of Eq. 35.
    torque_max_nm: clamp of each COG torque component about the support foot's axes [N m]: ()
      for both axes and signs, (2,) per axis (tau_x, tau_y), or (2, 2) per axis and sign
      ((-tau_x, +tau_x), (-tau_y, +tau_y)) as magnitudes, since a body's arms and waist reach
      further one way than the other (authors' code: 1000 N m).
    safety_weight: w_sf of Eq. 37 (0 gives Eq. 36).
    distance_weight: w_d [1], weight of the squared distance between a region's landing point
      and the balance landing point in the region choice (0 gives Eq. 36-37 as the paper
      writes them). Eq. 36's inner product chooses by direction alone, so with a sideways
      balance point two regions level with it and behind it score alike; w_d > 0 prefers the
      nearer one.
    region_cosine: 1 to compare the regions by the cosine of the angle between their landing
      point and the balance landing point (Eq. 36 with both directions normalized, "as close
      to the desired walking direction as possible"), 0 for the inner product as the paper
      writes it. Eq. 37's safety term is then added to a cosine, not to an area.
    """

    ccr_radius_m: jax.Array
    mass_kg: jax.Array
    torque_max_nm: jax.Array
    safety_weight: jax.Array
    gravity_mps2: jax.Array
    distance_weight: jax.Array
    region_cosine: jax.Array


def step_params(
    ccr_radius_m=0.055,
    mass_kg=paper.JAXON_MASS_KG,
    torque_max_nm=paper.TORQUE_MAX_NM,
    safety_weight=0.0,
    gravity_mps2=GRAVITY_MPS2,
    distance_weight=0.0,
    region_cosine=0.0,
    dtype=jnp.float32,
) -> StepParams:
    """StepParams with validation (host side). Defaults: JAXON's mass, the authors' clamp.

    torque_max_nm may be (), (2,) or (2, 2) (StepParams); it is stored as (2, 2)
    (torque_bounds_nm), so that every StepParams of one dtype has one shape and jitted
    decisions compile once whichever form a caller gives.
    """
    for name, value in [
        ("ccr_radius_m", ccr_radius_m),
        ("mass_kg", mass_kg),
        ("torque_max_nm", torque_max_nm),
        ("gravity_mps2", gravity_mps2),
    ]:
        if not (np.all(np.asarray(value, np.float64) > 0.0)):
            raise ValueError(f"{name}: must be > 0, got {value}")
    if np.shape(torque_max_nm) not in ((), (2,), (2, 2)):
        raise ValueError(
            f"torque_max_nm: must be a number, (tau_x, tau_y) or ((-tau_x, +tau_x), (-tau_y, "
            f"+tau_y)), got shape {np.shape(torque_max_nm)}"
        )
    if not (float(safety_weight) >= 0.0):
        raise ValueError(f"safety_weight: must be >= 0, got {safety_weight}")
    if not (float(distance_weight) >= 0.0 and np.isfinite(float(distance_weight))):
        raise ValueError(f"distance_weight: must be a finite number >= 0, got {distance_weight}")
    if float(region_cosine) not in (0.0, 1.0):
        raise ValueError(f"region_cosine: must be 0 or 1, got {region_cosine}")
    arr = lambda v: jnp.asarray(v, dtype)  # noqa: E731
    return StepParams(
        ccr_radius_m=arr(ccr_radius_m),
        mass_kg=arr(mass_kg),
        torque_max_nm=torque_bounds_nm(arr(torque_max_nm)),
        safety_weight=arr(safety_weight),
        gravity_mps2=arr(gravity_mps2),
        distance_weight=arr(distance_weight),
        region_cosine=arr(region_cosine),
    )


def torque_bounds_nm(torque_max_nm) -> jax.Array:
    """StepParams.torque_max_nm, () or (2,) or (2, 2), as (2, 2) magnitudes per axis and sign
    ((-tau_x, +tau_x), (-tau_y, +tau_y)) [N m]."""
    bound = jnp.asarray(torque_max_nm)
    return jnp.broadcast_to(bound[:, None] if bound.ndim == 1 else bound, (2, 2))


@flax.struct.dataclass
class StepState:
    """One robot's state for the decision (world frame, shapes in brackets).

    cp_m (2,): measured capture point (Eq. 8).
    omega_per_s (): LIPM omega (Eq. 2).
    foot_pos_m (2,), foot_yaw_rad (): support-foot frame.
    nominal_landing_m (2,): landing point of the nominal footstep plan.
    time_to_liftoff_s (): nominal T_d.
    t_min_s, t_max_s (): limits of T_d (e.g. max(min step time - elapsed, min remaining time)).
    swing_foot_m (2,), swing_s_per_m (), lead_s () (optional, together): where the swing foot
      is now, the least swing time per metre it still has to travel [s/m] and T_d - T_s [s].
      With them the lower limit of T_d depends on the landing point: a landing at distance d
      from the swing foot needs T_d >= lead_s + swing_s_per_m d (the paper sets its lower limit
      "such that joint velocities and torques do not exceed the hardware specification").
    """

    cp_m: jax.Array
    omega_per_s: jax.Array
    foot_pos_m: jax.Array
    foot_yaw_rad: jax.Array
    nominal_landing_m: jax.Array
    time_to_liftoff_s: jax.Array
    t_min_s: jax.Array
    t_max_s: jax.Array
    swing_foot_m: jax.Array | None = None
    swing_s_per_m: jax.Array | None = None
    lead_s: jax.Array | None = None


@flax.struct.dataclass
class FootstepDecision:
    """Output of `decide_footstep` (world frame).

    landing_m (2,), time_to_liftoff_s (): the modified landing point and T_d.
    cog_torque_nm (2,): dL/dt about the COG, world x and y (see the module docstring).
    cmp_offset_m (2,): CMP minus ZMP realized by that torque.
    deficient_length_m (2,): x_des - x_hat of Eq. 34 (foot frame), before any torque.
    case (): Fig. 5 case (Case). region (): index of the chosen region, -1 for none.
    status (): bit flags STATUS_*.
    """

    landing_m: jax.Array
    time_to_liftoff_s: jax.Array
    cog_torque_nm: jax.Array
    cmp_offset_m: jax.Array
    deficient_length_m: jax.Array
    case: jax.Array
    region: jax.Array
    status: jax.Array


def rotate(x, cos, sin):
    """Points x (..., 2) rotated by the angle of the given cosine and sine: R x.

    Written as products, not x @ R.T: XLA's CPU backend hands the regions' (M N, 2) x (2, 2)
    product to a library call (YNNPACK), about 9 of one robot's 80 us decision tick on a
    2-core CPU; as products it fuses with its neighbours. The same products and sums in the
    same order (the controller's outputs bit-identical to the matrix product's, 2000 ticks)."""
    return jnp.stack(
        [cos * x[..., 0] - sin * x[..., 1], sin * x[..., 0] + cos * x[..., 1]], axis=-1
    )


def rcr_bounds(cp, zmp_min, zmp_max, u):
    """Capture region at e^{w T} = u for a rectangular sole, from Eq. 14 (RCR, Fig. 6).

    With the ZMP anywhere in [zmp_min, zmp_max] (per axis, foot frame), the CP at T lies in
    [u (cp - zmp_max) + zmp_max, u (cp - zmp_min) + zmp_min]. Returns (low, high), each (2,).
    """
    return u * (cp - zmp_max) + zmp_max, u * (cp - zmp_min) + zmp_min


def ccr_tangent_u(n, c, cp, r, u0):
    """CCR of Eq. 19-26 against the edge line n . x = c (unit n), in the implicit form.

    The CCR at u = e^{w T} is the circle of centre u cp and radius (u - 1) r. It meets the line
    iff A u^2 + B u + C >= 0 (Eq. 21) with, for the unit normal (the paper's A, B, C over a^2+1):
    A = r^2 - (n.cp)^2 (Eq. 22), B = 2 (n.cp) c - 2 r^2 (Eq. 23), C = r^2 - c^2 (Eq. 24).
    Returns (meets_now, has_tangent, u_tangent): whether Eq. 21 holds at u0, whether Eq. 25
    holds, and, of the tangency roots u > 1, the one nearest u0 in time (Eq. 26 as intended:
    the bound of the set of meeting times on the side of the nominal time).
    """
    s = jnp.dot(n, cp)
    a = r * r - s * s
    b = 2.0 * s * c - 2.0 * r * r
    cc = r * r - c * c
    meets_now = a * u0 * u0 + b * u0 + cc >= 0.0
    disc = b * b - 4.0 * a * cc  # Eq. 25
    has = disc >= 0.0
    sq = jnp.sqrt(jnp.maximum(disc, 0.0))
    q = -0.5 * (b + jnp.where(b >= 0.0, sq, -sq))  # stable quadratic roots
    safe = lambda x: jnp.where(jnp.abs(x) > 1e-30, x, 1e-30)  # noqa: E731
    roots = jnp.stack([q / safe(a), cc / safe(q)])
    ok = (roots > 1.0) & jnp.isfinite(roots) & (jnp.abs(jnp.stack([a, q])) > 1e-30)
    gap = jnp.abs(jnp.log(jnp.where(ok, roots, 1.0)) - jnp.log(u0))
    pick = jnp.argmin(jnp.where(ok, gap, jnp.inf))
    return meets_now, has & jnp.any(ok), roots[pick]


def rcr_rounding_m(p, cp, bound, u):
    """Rounding [m] of a point's offset from the RCR bound u (cp - bound) + bound (Eq. 14), per
    axis: ROUNDING_ULPS eps (|p| + |bound| + (1 + ln u) u |cp - bound|), eps of p's dtype.

    A point clipped to the RCR and projected onto a region lands on the bound only up to this
    rounding (e^{w T} alone carries a relative error of about eps (1 + w T)); offsets below it
    say nothing about which side of the bound the point is on.
    """
    eps = jnp.finfo(jnp.result_type(p)).eps
    u = jnp.maximum(u, 1.0)
    return (
        ROUNDING_ULPS
        * eps
        * (jnp.abs(p) + jnp.abs(bound) + (1.0 + jnp.log(u)) * u * jnp.abs(cp - bound))
    )


def rcr_step_time(p_hat, cp, zmin, zmax, w, u0):
    """Unlimited RCR step time over both axes, Eq. 31-32; the lower time wins [19].

    An axis needs a new time where p_hat violates its bound at u0 (Eq. 31) by more than
    `rcr_rounding_m`: a point on the bound up to rounding needs none, so that the choice of the
    lower time does not flip with the last bit of p_hat.
    Returns (modified, t_unlim): whether an axis needed a new time and the time (+-inf when
    no time can satisfy that axis, i.e. it must go to a limit).
    """
    lo, hi = rcr_bounds(cp, zmin, zmax, u0)
    below = p_hat < lo - rcr_rounding_m(p_hat, cp, zmax, u0)
    above = p_hat > hi + rcr_rounding_m(p_hat, cp, zmin, u0)
    bound = jnp.where(below, zmax, zmin)
    denom = cp - bound
    u_star = (p_hat - bound) / jnp.where(jnp.abs(denom) > 1e-12, denom, 1e-12)  # Eq. 32
    # Needs a shorter time when the violated bound grows with u (cp beyond that bound).
    shorter = jnp.where(below, cp > zmax, cp < zmin)
    t_axis = jnp.where(
        u_star > 1.0, jnp.log(jnp.maximum(u_star, 1.0)) / w, jnp.where(shorter, -jnp.inf, jnp.inf)
    )
    modified_axis = below | above
    t_unlim = jnp.min(jnp.where(modified_axis, t_axis, jnp.inf))
    return jnp.any(modified_axis), t_unlim


def reach_time(landing, swing_foot, s_per_m, lead):
    """Least T_d at which the swing foot, now at swing_foot, can land at landing (StepState's
    reach limit): lead + s_per_m |landing - swing_foot| [s]."""
    return lead + s_per_m * jnp.sqrt(jnp.sum((landing - swing_foot) ** 2) + 1e-18)


def _modify_one_region(
    region, p_bal, cp, w, t0, t_min, t_max, zmin, zmax, r, use_time, swing_foot, s_per_m, lead
):
    """Section V-A for one region (foot frame). Returns (landing, t, case, status, inside).

    T_d's lower limit is t_min raised to the reach_time of the candidate landing point
    (lead = -inf gives the paper's fixed limit)."""
    u0 = jnp.exp(jnp.minimum(w * t0, MAX_OMEGA_T))
    first = polygon.project(region, p_bal)
    inside = first.inside  # Eq. 18, Fig. 5(a)

    # CCR (Eq. 19-29).
    n, c = polygon.edge_line(region, first.edge)
    meets_now, has_tangent, u_tan = ccr_tangent_u(n, c, cp, r, u0)
    centre_tan = u_tan * cp
    foot_tan = centre_tan - (jnp.dot(n, centre_tan) - c) * n  # Eq. 27-28
    # Fig. 5(b): the CCR's centre u0 cp projected onto the region. The projection is
    # idempotent, so that case needs no second one: p_tmp holds the centre itself.
    p_tmp = jnp.where(meets_now, u0 * cp, jnp.where(has_tangent, foot_tan, p_bal))
    # Eq. 30: limit to the region. On the edge line this is the paper's clamp to the edge's
    # x and y range; off it (Eq. 29's point) it is the projection onto the region.
    p_hat = polygon.project(region, p_tmp).point_m
    limited = jnp.sum((p_hat - p_tmp) ** 2) > 1e-12
    case = jnp.where(
        meets_now, Case.B_POSITION, jnp.where(limited, Case.D_LIMITED, Case.C_POSITION_TIME)
    )
    status = jnp.where(meets_now | has_tangent, 0, STATUS_NO_TANGENT)

    # RCR (Eq. 31-32) with limits; a nominal time too short for the swing is raised to its limit.
    reach = jnp.minimum(reach_time(p_hat, swing_foot, s_per_m, lead), t_max)
    t_min_hat = jnp.maximum(t_min, reach)
    rcr_modified, t_unlim = rcr_step_time(p_hat, cp, zmin, zmax, w, u0)
    too_soon = ~rcr_modified & (t0 < reach)
    t_new = jnp.where(rcr_modified, jnp.clip(t_unlim, t_min_hat, t_max), jnp.maximum(t0, reach))
    modified = rcr_modified | too_soon
    case = jnp.where(modified, Case.E_RCR_TIME, case)
    status = status | jnp.where(
        (rcr_modified & (t_unlim < t_min_hat)) | too_soon, STATUS_TIME_AT_MIN, 0
    )
    status = status | jnp.where(rcr_modified & (t_unlim > t_max), STATUS_TIME_AT_MAX, 0)

    # Strategy position+region: the projection, time kept.
    landing = jnp.where(use_time, p_hat, first.point_m)
    t_out = jnp.where(use_time, t_new, t0)
    case = jnp.where(use_time, case, Case.B_POSITION)
    status = jnp.where(use_time, status, 0)

    # Fig. 5(a): the balance point is already in the region; its time is kept unless the swing
    # cannot reach it by then (raised to the limit, case (e)).
    t_min_bal = jnp.minimum(reach_time(p_bal, swing_foot, s_per_m, lead), t_max)
    late = use_time & (t0 < t_min_bal)
    landing = jnp.where(inside, p_bal, landing)
    t_out = jnp.where(inside, jnp.where(late, t_min_bal, t0), t_out)
    case = jnp.where(inside, jnp.where(late, Case.E_RCR_TIME, Case.A_NOTHING), case)
    status = jnp.where(inside, jnp.where(late, STATUS_TIME_AT_MIN, 0), status)
    return landing, t_out, case.astype(jnp.int32), status.astype(jnp.int32), inside


def decide_footstep(
    strategy,
    state: StepState,
    support: polygon.Polygon,
    regions: polygon.Polygon,
    params: StepParams,
    region_safety=None,
) -> FootstepDecision:
    """Landing point, step time and COG torque for one robot (Section V).

    Args:
      strategy: a Strategy (Python int or traced int32 scalar).
      state: the robot's StepState (world frame).
      support: the support polygon (world frame); its extent in the foot frame gives the ZMP
        limits x_Z^min/max, y_Z^min/max of the RCR.
      regions: region set, Polygon with vertices (M, N, 2) in the world frame, count 0 = unused.
      params: StepParams.
      region_safety: optional (M,) foothold safety C_sf of Eq. 37.
    Returns a FootstepDecision. Never NaN: bad input gives the nominal step and a status flag.
    Strategies capture-region and dcm-timing are other published methods, computed by
    gaitlab.core.capture_region and gaitlab.core.dcm_timing (`_other_methods`).
    """
    dtype = state.cp_m.dtype
    chosen = strategy
    strategy = jnp.asarray(strategy, jnp.int32)
    m = regions.count.shape[0]
    safety = jnp.zeros((m,), dtype) if region_safety is None else jnp.asarray(region_safety, dtype)

    finite = jnp.array(True)
    for leaf in jax.tree_util.tree_leaves(state):
        finite = finite & jnp.all(jnp.isfinite(leaf))
    clean = jax.tree_util.tree_map(lambda x: jnp.where(jnp.isfinite(x), x, 0.0), state)
    w = jnp.maximum(clean.omega_per_s, 1e-6)
    t0 = jnp.maximum(clean.time_to_liftoff_s, 0.0)

    cos, sin = jnp.cos(clean.foot_yaw_rad), jnp.sin(clean.foot_yaw_rad)
    foot = clean.foot_pos_m
    # R^T (x - p) and R x + p, R the support foot's yaw.
    to_foot = lambda x: rotate(x - jnp.broadcast_to(foot, x.shape), cos, -sin)  # noqa: E731
    to_world = lambda x: rotate(x, cos, sin) + jnp.broadcast_to(foot, x.shape)  # noqa: E731
    cp = to_foot(clean.cp_m)
    p_nom = to_foot(clean.nominal_landing_m)

    support_ok = polygon.validity(support) == polygon.POLY_OK
    sup_foot = to_foot(support.vertices_m)
    rows = (jnp.arange(support.n_max) < support.count)[:, None]
    zmin = jnp.min(jnp.where(rows, sup_foot, jnp.inf), axis=0)
    zmax = jnp.max(jnp.where(rows, sup_foot, -jnp.inf), axis=0)
    zmin = jnp.where(support_ok, zmin, 0.0)
    zmax = jnp.where(support_ok, zmax, 0.0)

    # Balance landing point: the nominal one limited to the RCR at the nominal time (Eq. 14).
    u0 = jnp.exp(jnp.minimum(w * t0, MAX_OMEGA_T))
    lo, hi = rcr_bounds(cp, zmin, zmax, u0)
    p_bal = jnp.where(strategy >= Strategy.POSITION, jnp.clip(p_nom, lo, hi), p_nom)
    bal_case = jnp.where(jnp.sum((p_bal - p_nom) ** 2) > 1e-12, Case.B_POSITION, Case.A_NOTHING)

    # Each region in the foot frame (Section V-A), then the choice of Eq. 36-37.
    regions_foot = polygon.Polygon(vertices_m=to_foot(regions.vertices_m), count=regions.count)
    use_time = strategy >= Strategy.POSITION_TIME
    if clean.swing_foot_m is None:  # no reach limit: the paper's fixed lower limit
        swing_foot, s_per_m, lead = cp, jnp.zeros((), dtype), jnp.asarray(-jnp.inf, dtype)
    else:
        swing_foot, s_per_m, lead = to_foot(clean.swing_foot_m), clean.swing_s_per_m, clean.lead_s
    per_region = jax.vmap(
        _modify_one_region,
        in_axes=(0,) + (None,) * 13,
    )(
        regions_foot,
        p_bal,
        cp,
        w,
        t0,
        clean.t_min_s,
        clean.t_max_s,
        zmin,
        zmax,
        params.ccr_radius_m,
        use_time,
        swing_foot,
        s_per_m,
        lead,
    )
    land_k, t_k, case_k, status_k, inside_k = per_region
    valid_k = jax.vmap(polygon.validity)(regions_foot) == polygon.POLY_OK
    direction = land_k @ p_bal  # Eq. 36, or its cosine
    lengths = jnp.linalg.norm(land_k, axis=-1) * jnp.linalg.norm(p_bal)
    cosine = direction / jnp.maximum(lengths, jnp.finfo(dtype).tiny)
    direction = jnp.where(params.region_cosine > 0.5, cosine, direction)
    score = direction + params.safety_weight * safety  # Eq. 36-37
    score = score - params.distance_weight * jnp.sum((land_k - p_bal[None, :]) ** 2, axis=-1)
    score = jnp.where(valid_k, score, -jnp.inf)
    first_inside = jnp.argmax(inside_k & valid_k)
    best = jnp.where(jnp.any(inside_k & valid_k), first_inside, jnp.argmax(score))
    any_region = jnp.any(valid_k)
    use_regions = (strategy >= Strategy.POSITION_REGION) & any_region

    landing = jnp.where(use_regions, land_k[best], p_bal)
    t_out = jnp.where(use_regions, t_k[best], t0)
    case = jnp.where(use_regions, case_k[best], bal_case)
    status = jnp.where(use_regions, status_k[best], 0)
    status = status | jnp.where(
        (strategy >= Strategy.POSITION_REGION) & ~any_region, STATUS_NO_REGION, 0
    )
    region = jnp.where(use_regions, best, -1)

    # Deficient length at the final time (Eq. 33-34), both axes; torque for it (Eq. 35).
    u = jnp.exp(jnp.minimum(w * t_out, MAX_OMEGA_T))
    lo_t, hi_t = rcr_bounds(cp, zmin, zmax, u)
    deficient = jnp.where(use_regions & use_time, jnp.clip(landing, lo_t, hi_t) - landing, 0.0)
    mg = params.mass_kg * params.gravity_mps2
    offset = deficient / jnp.maximum(u - 1.0, 1e-6)  # = -tau / (M g) with tau of Eq. 35
    # tau = M g (-offset_y, offset_x): tau_y's bounds limit offset x, tau_x's offset y, the
    # negative tau_x's bound the positive offset y.
    bound = torque_bounds_nm(params.torque_max_nm)
    lo = -jnp.stack([bound[1, 0], bound[0, 1]]) / mg
    hi = jnp.stack([bound[1, 1], bound[0, 0]]) / mg
    clamped = jnp.any((offset < lo) | (offset > hi))
    offset = jnp.clip(offset, lo, hi)
    # A deficient length within the rounding of the bound it comes from is none (case (e)).
    rounding = jnp.where(
        deficient > 0, rcr_rounding_m(landing, cp, zmax, u), rcr_rounding_m(landing, cp, zmin, u)
    )
    use_torque = (strategy == Strategy.FULL) & jnp.any(jnp.abs(deficient) > rounding)
    offset = jnp.where(use_torque, offset, 0.0)
    case = jnp.where(use_torque, Case.F_TORQUE, case)
    status = status | jnp.where(use_torque & clamped, STATUS_TORQUE_CLAMPED, 0)
    offset_world = rotate(offset, cos, sin)
    torque = mg * jnp.stack([-offset_world[1], offset_world[0]])

    ok = finite & support_ok
    nominal = jnp.where(
        jnp.isfinite(state.nominal_landing_m), state.nominal_landing_m, clean.foot_pos_m
    )
    status = status | jnp.where(finite, 0, STATUS_BAD_INPUT)
    status = status | jnp.where(support_ok, 0, STATUS_BAD_SUPPORT)
    zeros2 = jnp.zeros((2,), dtype)
    paper_decision = FootstepDecision(
        landing_m=jnp.where(ok, to_world(landing), nominal).astype(dtype),
        time_to_liftoff_s=jnp.where(ok, t_out, t0).astype(dtype),
        cog_torque_nm=jnp.where(ok, torque, zeros2).astype(dtype),
        cmp_offset_m=jnp.where(ok, offset_world, zeros2).astype(dtype),
        deficient_length_m=jnp.where(ok, deficient, zeros2).astype(dtype),
        case=jnp.where(ok, case, Case.A_NOTHING).astype(jnp.int32),
        region=jnp.where(ok, region, -1).astype(jnp.int32),
        status=status.astype(jnp.int32),
    )
    return _other_methods(chosen, paper_decision, state, support, regions, params, region_safety)


def _other_methods(
    strategy,
    paper_decision: FootstepDecision,
    state: StepState,
    support: polygon.Polygon,
    regions: polygon.Polygon,
    params: StepParams,
    region_safety,
) -> FootstepDecision:
    """The decision of strategy capture-region or dcm-timing, else `paper_decision`.

    A Python int picks one method at trace time. A traced strategy picks by batch_cond.when,
    so that a method runs only when some robot of a batch uses it and the paper's strategies
    keep their values bit for bit.
    """
    # Imported here: both modules build on this one's types.
    from gaitlab.core import capture_region, dcm_timing

    methods = (
        (Strategy.CAPTURE_REGION, capture_region.decide),
        (Strategy.DCM_TIMING, dcm_timing.decide),
    )
    operands = (state, support, regions, params, region_safety)
    if isinstance(strategy, (int, np.integer)):
        for code, fn in methods:
            if int(strategy) == code:
                return fn(*operands)
        return paper_decision
    strategy = jnp.asarray(strategy, jnp.int32)
    out = paper_decision
    for code, fn in methods:
        out = batch_cond.when(strategy == code, fn, out, *operands)
    return out
