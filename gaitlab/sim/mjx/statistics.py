"""Capture statistics of an MJX rollout, accumulated per tick inside jit: landings after the
push (where, when, in a region), step changes, COG torque, the Fig. 5 cases and contacts, and
the centroidal angular impulse the COG torque commands against the one the body realizes, and
per landing the sole against its stone (`sole_on_stone`: tilt error, all corners on it)."""

import functools

import flax.struct
import jax
import jax.numpy as jnp
import mujoco
import numpy as np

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

    Angular impulse over the ticks with a commanded COG torque (after the push onset, while
    running; angular_impulse_update): commanded_impulse_nms, the integral of |tau| [N m s];
    realized_impulse_nms, the change of the whole body's angular momentum about its COM
    (the com_angmom sensor) less the push's moment about the COM, projected tick by tick on
    the commanded direction (sign kept) [N m s]; drive_impulse_nms, the same for the part of
    that momentum carried by the drive joints' velocities (robot.DRIVE_JOINTS,
    drive_angular_momentum); commanded_impulse_xy_nms (2,) and drive_impulse_xy_nms (2,), the
    same per world axis (the torque integrated with its sign, the drive's momentum change
    about x and y, over the same ticks), which tell the axis a shortfall is on since the
    drive's x and y bounds differ. angmom_prev_nms (3,), drive_angmom_prev_nms (3,),
    torque_prev_nm (2,), push_moment_prev_nm (3,): the previous tick's values, which the next
    tick's change is attributed to.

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
    commanded_impulse_nms: jax.Array
    realized_impulse_nms: jax.Array
    drive_impulse_nms: jax.Array
    commanded_impulse_xy_nms: jax.Array
    drive_impulse_xy_nms: jax.Array
    angmom_prev_nms: jax.Array
    drive_angmom_prev_nms: jax.Array
    torque_prev_nm: jax.Array
    push_moment_prev_nm: jax.Array
    landings_on_stone: jax.Array
    landings_all_corners_on_stone: jax.Array
    max_landing_tilt_error_rad: jax.Array

    @classmethod
    def zeros(cls, dtype):
        zi, zf = jnp.asarray(0, jnp.int32), jnp.asarray(0.0, dtype)
        return cls(
            landings=zi,
            landings_before_push=zi,
            landings_in_region=zi,
            landing_xy_m=jnp.full((MAX_LANDINGS, 2), jnp.nan, dtype),
            landing_time_s=jnp.full((MAX_LANDINGS,), jnp.nan, dtype),
            modified_steps=zi,
            max_step_time_change_s=zf,
            max_torque_nm=zf,
            torque_integral_nms=zf,
            max_landing_cp_error_m=zf,
            case_counts=jnp.zeros(6, jnp.int32),
            contact_ticks=zi,
            contacts_dropped=zi,
            commanded_impulse_nms=zf,
            realized_impulse_nms=zf,
            drive_impulse_nms=zf,
            commanded_impulse_xy_nms=jnp.zeros(2, dtype),
            drive_impulse_xy_nms=jnp.zeros(2, dtype),
            angmom_prev_nms=jnp.zeros(3, dtype),
            drive_angmom_prev_nms=jnp.zeros(3, dtype),
            torque_prev_nm=jnp.zeros(2, dtype),
            push_moment_prev_nm=jnp.zeros(3, dtype),
            landings_on_stone=zi,
            landings_all_corners_on_stone=zi,
            max_landing_tilt_error_rad=zf,
        )


def sole_on_stone(corners_m, sole_normal, stone_center_m, stone_rot, stone_half_m, stone_active):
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
    top = stone_center_m + stone_rot[:, :, 2] * stone_half_m[:, 2:3]  # (K, 3) top centres
    centre = jnp.mean(corners_m, axis=0)
    local = jnp.einsum("kji,kj->ki", stone_rot, centre[None] - top)  # R^T (p - top)
    under = stone_active & jnp.all(jnp.abs(local[:, :2]) <= stone_half_m[:, :2], axis=-1)
    k = jnp.argmax(jnp.where(under, top[:, 2], -jnp.inf))
    on_stone = jnp.any(under)
    normal = stone_rot[k][:, 2]
    tilt = jnp.arctan2(
        jnp.linalg.norm(jnp.cross(sole_normal, normal)), jnp.dot(sole_normal, normal)
    )
    corner_local = (corners_m - top[k]) @ stone_rot[k]  # (4, 3) R^T (c - top)
    corners_on = jnp.all(jnp.abs(corner_local[:, :2]) <= stone_half_m[k, None, :2])
    return (jnp.where(on_stone, tilt, 0.0).astype(corners_m.dtype), on_stone & corners_on, on_stone)


@functools.cache
def drive_tables() -> dict:
    """Host-side constants of drive_angular_momentum for the humanoid's MJCF (the MJX scene
    adds only world geoms, so its body and dof ids are the robot's): dofs (J,) the drive
    joints' dof addresses; moves (nbody, J) whether dof j moves body b (j acts on b or an
    ancestor); mass_kg (nbody,); inertia (nbody, 3) principal inertias [kg m^2]."""
    m = robot.load_model()
    dofs = np.array(
        [
            m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]
            for n in robot.DRIVE_JOINTS
        ]
    )
    moves = np.zeros((m.nbody, len(dofs)))
    for b in range(m.nbody):
        a = b
        while a > 0:
            moves[b] += m.dof_bodyid[dofs] == a
            a = m.body_parentid[a]
    return dict(
        dofs=dofs, moves=moves, mass_kg=np.array(m.body_mass), inertia=np.array(m.body_inertia)
    )


def drive_angular_momentum(cdof, xipos, ximat, com_m, qvel) -> jax.Array:
    """(3,) the whole body's angular momentum about its COM [kg m^2/s, world] carried by the
    drive joints' velocities alone (every other velocity, the free joint's included, zero):
    sum over bodies of I_b w_b + m_b (x_b - c) x (v_o + w_b x (x_b - c)), (w_b, v_o) the
    bodies' com-based velocities from the drive dofs' motion axes (MuJoCo's cdof, about the
    tree's COM c).

    Args (one state, as mjx.Data holds it after its kinematics): cdof (nv, 6); xipos (nbody,
    3) and ximat (nbody, 3, 3) the bodies' inertial frames; com_m (3,) the robot's COM; qvel
    (nv,) the joint velocities of that state.
    """
    t = drive_tables()
    dtype = qvel.dtype
    dofs = jnp.asarray(t["dofs"])
    axes = cdof[dofs] * qvel[dofs][:, None]  # (J, 6)
    vel = jnp.asarray(t["moves"], dtype) @ axes  # (nbody, 6)
    w, v_o = vel[:, :3], vel[:, 3:]
    r = xipos - com_m[None]
    inert = jnp.asarray(t["inertia"], dtype)
    w_local = jnp.einsum("bji,bj->bi", ximat, w)  # R^T w
    spin = jnp.einsum("bij,bj->bi", ximat, inert * w_local)  # R diag(I) R^T w
    orbit = jnp.asarray(t["mass_kg"], dtype)[:, None] * jnp.cross(r, v_o + jnp.cross(w, r))
    return jnp.sum(spin + orbit, 0)


def angular_impulse_update(
    stats: CaptureStats, angmom_nms, drive_angmom_nms, torque_nm, push_moment_nm, counting, dt
) -> CaptureStats:
    """The angular impulse statistics after one tick (CaptureStats' fields).

    The change of the angular momenta since the previous tick, angmom_nms - angmom_prev_nms
    (3,), is attributed to the previous tick's torque_prev_nm (its control acted over that
    interval) less the push's moment then, dt * push_moment_prev_nm; its x-y part projected on
    torque_prev_nm's direction adds to the realized impulses, |torque_prev_nm| dt to the
    commanded one; per axis, torque_prev_nm dt and the drive's x-y change wherever
    torque_prev_nm is non-zero.  Then this tick's values become the previous ones: torque_nm
    (2,), zero unless `counting`; push_moment_nm (3,) the push's moment about the COM [N m].
    Integrated so (not from the torque's own samples), the realized impulse over an interval
    is exactly the change of the momentum over it, whatever the integrator.
    """
    dtype = stats.realized_impulse_nms.dtype
    tau = stats.torque_prev_nm
    norm = jnp.sqrt(jnp.sum(tau * tau))
    unit = jnp.where(norm > 0, tau / jnp.maximum(norm, 1e-30), 0.0)
    change = angmom_nms - stats.angmom_prev_nms - dt * stats.push_moment_prev_nm
    drive_change = drive_angmom_nms - stats.drive_angmom_prev_nms
    return stats.replace(
        commanded_impulse_nms=stats.commanded_impulse_nms + dt * norm,
        realized_impulse_nms=stats.realized_impulse_nms + jnp.sum(change[:2] * unit),
        drive_impulse_nms=stats.drive_impulse_nms + jnp.sum(drive_change[:2] * unit),
        commanded_impulse_xy_nms=stats.commanded_impulse_xy_nms + dt * tau,
        drive_impulse_xy_nms=stats.drive_impulse_xy_nms
        + jnp.where(norm > 0, drive_change[:2], 0.0),
        angmom_prev_nms=angmom_nms.astype(dtype),
        drive_angmom_prev_nms=drive_angmom_nms.astype(dtype),
        torque_prev_nm=jnp.where(counting, torque_nm, 0.0).astype(dtype),
        push_moment_prev_nm=push_moment_nm.astype(dtype),
    )


def update(m, env, ids, st, tel, stats, d, d_new, alive, t, dt) -> CaptureStats:
    """The capture statistics after a step of rollout.step: landings (steps_done goes up), the
    step changes, COG torque, the controller's cases, the contacts the caps would drop and the
    angular impulses (angular_impulse_update).

    d: the data the step started from (its qvel is the state whose kinematics and sensors
    mjx.step computed into d_new); d_new: the step's result (its xfrc_applied the push this
    step applied)."""
    dtype = d_new.qpos.dtype
    landed = tel.steps_done > st.gait.steps_done
    side = 1 - st.gait.stance_side  # the foot that was swinging
    ankle = d_new.site_xpos[jnp.asarray(ids.ankle_sites)][side]
    sole = ankle[:2] + jnp.asarray(robot.SOLE_CENTER_M, dtype)
    in_region = (
        jnp.min(jax.vmap(polygon.distance, in_axes=(0, None))(env.footholds.regions, sole))
        <= LANDING_TOLERANCE_M
    )
    after = t >= env.push_onset_s
    count = alive & after
    n_after = stats.landings - stats.landings_before_push
    k = jnp.minimum(n_after, MAX_LANDINGS - 1)
    record = landed & count & (n_after < MAX_LANDINGS)
    moved = jnp.sqrt(jnp.sum((ankle[:2] - st.nominal_landing_m[:2]) ** 2)) > 0.02
    time_change = jnp.abs(st.gait.phase_time_s + dt - st.nominal_duration_s)
    torque = jnp.sqrt(jnp.sum(tel.cog_torque_nm**2))
    touching, dropped = mjx_checks.contacts_dropped(m, d_new)
    # Angular momenta of the state this step started from (its sensors and kinematics are in
    # d_new), and the push's moment about the COM over the coming interval.
    sensors = d_new.sensordata
    angmom = sensors[slice(*robot.SENSOR_SLICES["com_angmom"])]
    com = sensors[slice(*robot.SENSOR_SLICES["com_pos"])]
    drive_angmom = drive_angular_momentum(d_new.cdof, d_new.xipos, d_new.ximat, com, d.qvel)
    push_moment = jnp.cross(d_new.xipos[ids.torso] - com, d_new.xfrc_applied[ids.torso, :3])
    impulse = angular_impulse_update(
        stats, angmom, drive_angmom, tel.cog_torque_nm, push_moment, count, dt
    )
    stats = jax.tree_util.tree_map(lambda new, old: jnp.where(alive, new, old), impulse, stats)
    corners = d_new.geom_xpos[jnp.asarray(ids.sole_geoms).reshape(2, -1)[side]]
    sole_normal = d_new.site_xmat[jnp.asarray(ids.ankle_sites)][side][:, 2]
    tilt_error, all_on, on_stone = sole_on_stone(
        corners, sole_normal, env.stone_center_m, env.stone_rot, env.stone_half_m, env.stone_active
    )
    landing = landed & alive
    return stats.replace(
        landings=stats.landings + (landed & alive),
        landings_before_push=stats.landings_before_push + (landed & alive & ~after),
        landings_in_region=stats.landings_in_region + (landed & alive & in_region),
        landing_xy_m=stats.landing_xy_m.at[k].set(jnp.where(record, sole, stats.landing_xy_m[k])),
        landing_time_s=stats.landing_time_s.at[k].set(
            jnp.where(record, d_new.time, stats.landing_time_s[k])
        ),
        modified_steps=stats.modified_steps + (landed & count & moved),
        max_step_time_change_s=jnp.where(
            landed & count,
            jnp.maximum(stats.max_step_time_change_s, time_change),
            stats.max_step_time_change_s,
        ),
        max_torque_nm=jnp.where(
            count, jnp.maximum(stats.max_torque_nm, torque), stats.max_torque_nm
        ),
        torque_integral_nms=stats.torque_integral_nms + jnp.where(count, dt * torque, 0.0),
        max_landing_cp_error_m=jnp.where(
            landed & count,
            jnp.maximum(stats.max_landing_cp_error_m, jnp.sqrt(jnp.sum((tel.cp_m - sole) ** 2))),
            stats.max_landing_cp_error_m,
        ),
        case_counts=stats.case_counts
        + jnp.where(count & (tel.case >= 0), jax.nn.one_hot(tel.case, 6, dtype=jnp.int32), 0),
        contact_ticks=stats.contact_ticks + jnp.where(alive, touching, 0),
        contacts_dropped=stats.contacts_dropped + jnp.where(alive, dropped, 0),
        landings_on_stone=stats.landings_on_stone + (landing & on_stone),
        landings_all_corners_on_stone=stats.landings_all_corners_on_stone + (landing & all_on),
        max_landing_tilt_error_rad=jnp.where(
            landing & on_stone,
            jnp.maximum(stats.max_landing_tilt_error_rad, tilt_error),
            stats.max_landing_tilt_error_rad,
        ),
    )
