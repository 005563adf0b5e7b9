"""The support-foot frame of a footstep decision, shared by the step-adjustment methods.

`footstep.decide_footstep` computes in the frame of the support foot (origin at the foot, x
along its heading) and answers bad input with the nominal step and a status flag; the other
published methods (gaitlab.core.capture_region, gaitlab.core.dcm_timing) take the same inputs
and give the same outputs, through `prepare` and `finish` here. One robot; vmap at the edge.
"""

import flax.struct
import jax
import jax.numpy as jnp

from gaitlab.core import footstep, polygon


@flax.struct.dataclass
class FootFrame:
    """A StepState, support polygon and region set in the support-foot frame.

    cp_m (2,), nominal_m (2,): CP and nominal landing point. omega_per_s () > 0.
    t0_s (): nominal T_d >= 0. t_min_s, t_max_s (): its limits.
    support: the support polygon. regions: the region set (M, N, 2); region_valid (M,).
    swing_foot_m (2,), swing_s_per_m (), lead_s (): the reach limit (lead -inf: none).
    cos, sin (): the foot's heading; foot_m (2,): its position (world).
    finite (), support_ok (): the input was finite; the support polygon is valid.
    """

    cp_m: jax.Array
    nominal_m: jax.Array
    omega_per_s: jax.Array
    t0_s: jax.Array
    t_min_s: jax.Array
    t_max_s: jax.Array
    support: polygon.Polygon
    regions: polygon.Polygon
    region_valid: jax.Array
    swing_foot_m: jax.Array
    swing_s_per_m: jax.Array
    lead_s: jax.Array
    cos: jax.Array
    sin: jax.Array
    foot_m: jax.Array
    finite: jax.Array
    support_ok: jax.Array


def to_world(frame: FootFrame, x):
    """Foot-frame points x (..., 2) in the world frame: R x + p."""
    return footstep.rotate(x, frame.cos, frame.sin) + jnp.broadcast_to(frame.foot_m, x.shape)


def prepare(
    state: footstep.StepState, support: polygon.Polygon, regions: polygon.Polygon
) -> FootFrame:
    """The inputs of a decision in the support-foot frame; non-finite state values are zeroed
    (and flagged by `finite`), as in footstep.decide_footstep."""
    dtype = state.cp_m.dtype
    finite = jnp.array(True)
    for leaf in jax.tree_util.tree_leaves(state):
        finite = finite & jnp.all(jnp.isfinite(leaf))
    clean = jax.tree_util.tree_map(lambda x: jnp.where(jnp.isfinite(x), x, 0.0), state)
    cos, sin = jnp.cos(clean.foot_yaw_rad), jnp.sin(clean.foot_yaw_rad)
    foot = clean.foot_pos_m
    local = lambda x: footstep.rotate(x - jnp.broadcast_to(foot, x.shape), cos, -sin)  # noqa: E731
    regions_foot = polygon.Polygon(vertices_m=local(regions.vertices_m), count=regions.count)
    if clean.swing_foot_m is None:  # no reach limit
        swing, s_per_m, lead = clean.cp_m, jnp.zeros((), dtype), jnp.asarray(-jnp.inf, dtype)
    else:
        swing, s_per_m, lead = clean.swing_foot_m, clean.swing_s_per_m, clean.lead_s
    return FootFrame(
        cp_m=local(clean.cp_m),
        nominal_m=local(clean.nominal_landing_m),
        omega_per_s=jnp.maximum(clean.omega_per_s, 1e-6),
        t0_s=jnp.maximum(clean.time_to_liftoff_s, 0.0),
        t_min_s=clean.t_min_s,
        t_max_s=clean.t_max_s,
        support=polygon.Polygon(vertices_m=local(support.vertices_m), count=support.count),
        regions=regions_foot,
        region_valid=jax.vmap(polygon.validity)(regions_foot) == polygon.POLY_OK,
        swing_foot_m=local(swing),
        swing_s_per_m=s_per_m,
        lead_s=lead,
        cos=cos,
        sin=sin,
        foot_m=foot,
        finite=finite,
        support_ok=polygon.validity(support) == polygon.POLY_OK,
    )


def reach_time(frame: FootFrame, landing_m):
    """Least T_d for a landing at landing_m (foot frame): StepState's reach limit, or -inf."""
    return footstep.reach_time(landing_m, frame.swing_foot_m, frame.swing_s_per_m, frame.lead_s)


def finish(
    frame: FootFrame, state: footstep.StepState, landing_m, time_to_liftoff_s, region, case, status
) -> footstep.FootstepDecision:
    """The FootstepDecision of a landing point (foot frame) and T_d, with no COG torque.

    Bad input (non-finite state, invalid support polygon) gives the nominal step, as
    footstep.decide_footstep does, with STATUS_BAD_INPUT / STATUS_BAD_SUPPORT.
    """
    dtype = state.cp_m.dtype
    ok = frame.finite & frame.support_ok
    nominal = jnp.where(
        jnp.isfinite(state.nominal_landing_m), state.nominal_landing_m, frame.foot_m
    )
    status = jnp.asarray(status, jnp.int32)
    status = status | jnp.where(frame.finite, 0, footstep.STATUS_BAD_INPUT)
    status = status | jnp.where(frame.support_ok, 0, footstep.STATUS_BAD_SUPPORT)
    zeros2 = jnp.zeros((2,), dtype)
    return footstep.FootstepDecision(
        landing_m=jnp.where(ok, to_world(frame, landing_m), nominal).astype(dtype),
        time_to_liftoff_s=jnp.where(ok, time_to_liftoff_s, frame.t0_s).astype(dtype),
        cog_torque_nm=zeros2,
        cmp_offset_m=zeros2,
        deficient_length_m=zeros2,
        case=jnp.where(ok, case, footstep.Case.A_NOTHING).astype(jnp.int32),
        region=jnp.where(ok, region, -1).astype(jnp.int32),
        status=status.astype(jnp.int32),
    )


def change_case(frame: FootFrame, landing_m, time_to_liftoff_s):
    """The Fig. 5 label nearest to what a method changed: (a) nothing, (b) the landing point
    only, (e) the step time (with or without the point). [int32]"""
    moved = jnp.sum((landing_m - frame.nominal_m) ** 2) > 1e-12
    retimed = jnp.abs(time_to_liftoff_s - frame.t0_s) > 1e-9
    return jnp.where(
        retimed,
        footstep.Case.E_RCR_TIME,
        jnp.where(moved, footstep.Case.B_POSITION, footstep.Case.A_NOTHING),
    ).astype(jnp.int32)
