"""Capture statistics of an MJX rollout, accumulated per tick inside jit: landings after the
push (where, when, in a region), step changes, COG torque, the Fig. 5 cases and contacts, and
per landing the sole against its stone (`sole_on_stone`: tilt error, all corners on it)."""

import flax.struct
import jax
import jax.numpy as jnp

from gaitlab.core import polygon
from gaitlab.humanoid import robot
from gaitlab.sim.mjx import checks as mjx_checks

MAX_LANDINGS = 8


# A landing counts as inside a steppable region when its sole centre is this close to one. The
# landing is taken at the tick the gait switches feet, when the sole can still be a few mm short
# of (or past) its target; the regions are shrunk by regions.SHRINK_MARGIN_M = 3 cm, so a landing
# within 1 cm still has the whole sole at least 2 cm inside its stone.
LANDING_TOLERANCE_M = 0.01


@flax.struct.dataclass
class CaptureStats:
    """Per-rollout capture statistics; landing_* hold the landings after the push onset;
    landings_in_region counts those with the sole centre within LANDING_TOLERANCE_M of a region.
    contact_ticks / contacts_dropped: penetrating contacts and those the default caps would
    drop (`contacts_dropped`), summed over the ticks while running.
    landings_on_stone / landings_all_corners_on_stone / max_landing_tilt_error_rad: over every
    landing while running (`sole_on_stone` at the landing tick): those with a stone under the
    sole centre, those with all four sole corners on that stone, and the largest angle between
    the sole's normal and that stone's top (0 without a landing on a stone)."""

    landings: jax.Array
    landings_before_push: jax.Array
    landings_in_region: jax.Array
    landing_xy_m: jax.Array
    landing_time_s: jax.Array
    modified_steps: jax.Array
    max_step_time_change_s: jax.Array
    max_torque_nm: jax.Array
    torque_integral_nms: jax.Array
    max_landing_cp_error_m: jax.Array
    case_counts: jax.Array
    contact_ticks: jax.Array
    contacts_dropped: jax.Array
    landings_on_stone: jax.Array
    landings_all_corners_on_stone: jax.Array
    max_landing_tilt_error_rad: jax.Array

    @classmethod
    def zeros(cls, dtype):
        zi, zf = jnp.asarray(0, jnp.int32), jnp.asarray(0.0, dtype)
        return cls(landings=zi, landings_before_push=zi, landings_in_region=zi,
                   landing_xy_m=jnp.full((MAX_LANDINGS, 2), jnp.nan, dtype),
                   landing_time_s=jnp.full((MAX_LANDINGS,), jnp.nan, dtype), modified_steps=zi,
                   max_step_time_change_s=zf, max_torque_nm=zf, torque_integral_nms=zf,
                   max_landing_cp_error_m=zf, case_counts=jnp.zeros(6, jnp.int32),
                   contact_ticks=zi, contacts_dropped=zi, landings_on_stone=zi,
                   landings_all_corners_on_stone=zi, max_landing_tilt_error_rad=zf)


def sole_on_stone(corners_m, sole_normal, stone_center_m, stone_rot, stone_half_m,
                  stone_active):
    """The sole of a foot against the stone under its centre: (tilt_error_rad, all_corners_on,
    on_stone).

    corners_m (4, 3): the sole's corner points (world) [m]; sole_normal (3,): its unit normal.
    Stones: box centres (K, 3) [m], rotations (K, 3, 3) (columns: the box axes, the third its
    top's normal), half sizes (K, 3) [m], active (K,). The stone is the highest active one
    whose top face contains the sole centre (the corners' mean) projected along its normal;
    on_stone says whether there is one. tilt_error_rad: the angle between sole_normal and that
    top's normal (atan2 of their cross and dot products, exact near 0); all_corners_on: every
    corner projected along that normal lies on its top face. Both 0 / False without a stone.
    """
    top = stone_center_m + stone_rot[:, :, 2] * stone_half_m[:, 2:3]      # (K, 3) top centres
    centre = jnp.mean(corners_m, axis=0)
    local = jnp.einsum("kji,kj->ki", stone_rot, centre[None] - top)        # R^T (p - top)
    under = stone_active & jnp.all(jnp.abs(local[:, :2]) <= stone_half_m[:, :2], axis=-1)
    k = jnp.argmax(jnp.where(under, top[:, 2], -jnp.inf))
    on_stone = jnp.any(under)
    normal = stone_rot[k][:, 2]
    tilt = jnp.arctan2(jnp.linalg.norm(jnp.cross(sole_normal, normal)),
                       jnp.dot(sole_normal, normal))
    corner_local = (corners_m - top[k]) @ stone_rot[k]                     # (4, 3) R^T (c - top)
    corners_on = jnp.all(jnp.abs(corner_local[:, :2]) <= stone_half_m[k, None, :2])
    return (jnp.where(on_stone, tilt, 0.0).astype(corners_m.dtype), on_stone & corners_on,
            on_stone)


def update(m, env, ids, st, tel, stats, d_new, alive, t, dt) -> CaptureStats:
    """The capture statistics after a step of rollout.step: landings (steps_done goes up), the
    step changes, COG torque, the controller's cases and the contacts the caps would drop."""
    dtype = d_new.qpos.dtype
    landed = tel.steps_done > st.gait.steps_done
    side = 1 - st.gait.stance_side                       # the foot that was swinging
    ankle = d_new.site_xpos[jnp.asarray(ids.ankle_sites)][side]
    sole = ankle[:2] + jnp.asarray(robot.SOLE_CENTER_M, dtype)
    in_region = jnp.min(jax.vmap(polygon.distance, in_axes=(0, None))(
        env.footholds.regions, sole)) <= LANDING_TOLERANCE_M
    after = t >= env.push_onset_s
    count = alive & after
    n_after = stats.landings - stats.landings_before_push
    k = jnp.minimum(n_after, MAX_LANDINGS - 1)
    record = landed & count & (n_after < MAX_LANDINGS)
    moved = jnp.sqrt(jnp.sum((ankle[:2] - st.nominal_landing_m[:2]) ** 2)) > 0.02
    time_change = jnp.abs(st.gait.phase_time_s + dt - st.nominal_duration_s)
    torque = jnp.sqrt(jnp.sum(tel.cog_torque_nm ** 2))
    touching, dropped = mjx_checks.contacts_dropped(m, d_new)
    corners = d_new.geom_xpos[jnp.asarray(ids.sole_geoms).reshape(2, -1)[side]]
    sole_normal = d_new.site_xmat[jnp.asarray(ids.ankle_sites)][side][:, 2]
    tilt_error, all_on, on_stone = sole_on_stone(
        corners, sole_normal, env.stone_center_m, env.stone_rot, env.stone_half_m,
        env.stone_active)
    landing = landed & alive
    return CaptureStats(
        landings=stats.landings + (landed & alive),
        landings_before_push=stats.landings_before_push + (landed & alive & ~after),
        landings_in_region=stats.landings_in_region + (landed & alive & in_region),
        landing_xy_m=stats.landing_xy_m.at[k].set(
            jnp.where(record, sole, stats.landing_xy_m[k])),
        landing_time_s=stats.landing_time_s.at[k].set(
            jnp.where(record, d_new.time, stats.landing_time_s[k])),
        modified_steps=stats.modified_steps + (landed & count & moved),
        max_step_time_change_s=jnp.where(landed & count, jnp.maximum(
            stats.max_step_time_change_s, time_change), stats.max_step_time_change_s),
        max_torque_nm=jnp.where(count, jnp.maximum(stats.max_torque_nm, torque),
                                stats.max_torque_nm),
        torque_integral_nms=stats.torque_integral_nms + jnp.where(count, dt * torque, 0.0),
        max_landing_cp_error_m=jnp.where(landed & count, jnp.maximum(
            stats.max_landing_cp_error_m, jnp.sqrt(jnp.sum((tel.cp_m - sole) ** 2))),
            stats.max_landing_cp_error_m),
        case_counts=stats.case_counts + jnp.where(
            count & (tel.case >= 0), jax.nn.one_hot(tel.case, 6, dtype=jnp.int32), 0),
        contact_ticks=stats.contact_ticks + jnp.where(alive, touching, 0),
        contacts_dropped=stats.contacts_dropped + jnp.where(alive, dropped, 0),
        landings_on_stone=stats.landings_on_stone + (landing & on_stone),
        landings_all_corners_on_stone=stats.landings_all_corners_on_stone + (landing & all_on),
        max_landing_tilt_error_rad=jnp.where(landing & on_stone, jnp.maximum(
            stats.max_landing_tilt_error_rad, tilt_error), stats.max_landing_tilt_error_rad))
