"""One control tick of the capture-point walking controller: sensors -> actuator targets.

    estimate (COM, COM velocity, CP, contacts, ZMP)                      estimate.py
    -> gait phase and nominal footstep plan                               gait.py
    -> footstep decision: landing point, step time, COG torque (Sec. V)   core/footstep.py
       recomputed every tick of single support
    -> ZMP of Eq. 10 from the measured CP, projected onto the support
       polygon (Sec. III-B, Eq. 15-17)                                    core/zmp.py, support.py
    -> COM reference from the LIPM (Eq. 1) driven by that ZMP             core/lipm.py
    -> ZMP tracking feedback (COM compliance) and swing-foot trajectory
    -> leg IK, upright torso, arm motion for the COG torque              kinematics.py,
                                                                           arm_drive.py
    -> position-servo targets (ctrl)

`tick` is pure and single-instance: jit it, vmap it over robots. It reads only `sensordata`
(identical in MuJoCo C and MJX), so the same function drives both simulators.

The ZMP tracking feedback a position-controlled robot needs: the COM reference is integrated
from the desired ZMP, and the commanded COM is shifted by an offset that integrates the
measured-minus-desired ZMP error (a COM-ZMP regulator in the spirit of Kajita et al. 2010, the
paper's ref. [1]): when the measured ZMP lags behind the desired one, the commanded COM moves
ahead, which accelerates the COM and moves the real ZMP back. The offset leaks to zero."""

from __future__ import annotations

import jax.numpy as jnp
from flax import struct

from gaitlab.core import batch_cond, footstep, lipm, polygon, zmp
from gaitlab.humanoid import arm_drive, gait, kinematics, robot
from gaitlab.humanoid import estimate as est_mod
from gaitlab.humanoid.footholds import Footholds, landing_pose
from gaitlab.humanoid.liftoff_hold import hold_liftoff
from gaitlab.humanoid.params import ControllerParams
from gaitlab.humanoid.pelvis_drop import commanded_omega, pelvis_drop
from gaitlab.humanoid.support import reachable_regions, stance_polygon, support_polygon


@struct.dataclass
class ControllerState:
    """Everything the controller carries from one tick to the next.

    gait: gait.GaitState.  arm: arm_drive.ArmState.
    com_ref_m, com_ref_vel_mps: (2,) LIPM COM reference [m], [m/s].
    com_offset_m: (2,) COM-compliance offset added to the reference [m].
    ground_z_m: filtered height of the support surface [m].
    nominal_landing_m: (3,) the nominal plan's ankle landing point of the current step [m].
    nominal_duration_s: nominal swing duration of the current step [s].
    reachable: the footholds' regions within the reachable rectangle of the current support
      foot (Fig. 4), vertices (M, N + 4, 2): fixed while that foot supports, so computed at
      each lift-off (and at start) instead of every tick.
    pelvis_drop_m: how far the last tick lowered the commanded pelvis, and with it the COM,
      below their nominal heights (pelvis_drop; 0 unless params.pelvis_reach_margin_m > 0) [m].
    swing_impulse_nms: (2, 2) the angular impulse the decisions of the current swing have
      commanded so far, per axis and sign ((-tau_x, +tau_x), (-tau_y, +tau_y)), sums of the
      COG torque's negative and positive parts x dt as magnitudes [N m s]; 0 at each lift-off
      (impulse_bounded_step spends the drive's one-swing impulse against it).
    """

    gait: gait.GaitState
    arm: arm_drive.ArmState
    com_ref_m: jnp.ndarray
    com_ref_vel_mps: jnp.ndarray
    com_offset_m: jnp.ndarray
    ground_z_m: jnp.ndarray
    nominal_landing_m: jnp.ndarray
    nominal_duration_s: jnp.ndarray
    reachable: polygon.Polygon
    pelvis_drop_m: jnp.ndarray
    swing_impulse_nms: jnp.ndarray


@struct.dataclass
class Telemetry:
    """Per-tick signals for plots and statistics (world frame).

    com_m (3,), cp_m (2,), zmp_des_m (2,) projected Eq. 10 ZMP, zmp_raw_m (2,) before projection,
    zmp_meas_m (2,), landing_m (3,) current swing target, time_to_land_s (), phase (),
    stance_side (), steps_done (), cog_torque_nm (2,), case (), foot_force_n (2,).
    """

    com_m: jnp.ndarray
    cp_m: jnp.ndarray
    zmp_des_m: jnp.ndarray
    zmp_raw_m: jnp.ndarray
    zmp_meas_m: jnp.ndarray
    landing_m: jnp.ndarray
    time_to_land_s: jnp.ndarray
    phase: jnp.ndarray
    stance_side: jnp.ndarray
    steps_done: jnp.ndarray
    cog_torque_nm: jnp.ndarray
    case: jnp.ndarray
    foot_force_n: jnp.ndarray


def init_state(
    sensordata: jnp.ndarray, params: ControllerParams, footholds: Footholds
) -> ControllerState:
    """Controller state for a robot standing on both feet, from its sensors."""
    omega = lipm.omega(params.com_height_m)
    e = est_mod.estimate(sensordata, omega)
    dtype = e.com_m.dtype
    g = gait.GaitState.standing(e.ankle_pos_m)
    return ControllerState(
        gait=g,
        arm=arm_drive.ArmState.nominal(dtype),
        com_ref_m=e.com_m[:2],
        com_ref_vel_mps=jnp.zeros(2, dtype),
        com_offset_m=jnp.zeros(2, dtype),
        ground_z_m=jnp.min(e.ankle_pos_m[:, 2]) - robot.ANKLE_HEIGHT_M,
        nominal_landing_m=g.landing_m,
        nominal_duration_s=jnp.asarray(0.0, dtype),
        reachable=reachable_regions(g, footholds, params),
        pelvis_drop_m=jnp.asarray(0.0, dtype),
        swing_impulse_nms=jnp.zeros((2, 2), dtype),
    )


def decision_open(g: gait.GaitState, params: ControllerParams):
    """Whether this tick makes a footstep decision: single support, more than
    params.min_remaining_s (and params.landing_tail_s) before the landing (the decision is
    frozen after that)."""
    frozen_s = jnp.maximum(params.min_remaining_s, params.landing_tail_s)
    return (g.phase == gait.PHASE_SINGLE) & (g.phase_duration_s - g.phase_time_s > frozen_s)


def _decide(
    state: ControllerState,
    g: gait.GaitState,
    e: est_mod.Estimate,
    omega,
    footholds: Footholds,
    params: ControllerParams,
):
    """Footstep decision of Section V for the current tick (single support, before freezing).

    Returns the gait state with the modified landing point, tilt and step time, the COG torque
    and the Fig. 5 case (-1 when no decision was made this tick). A step into a region lands on
    its plane (landing_pose); one outside every region keeps the nominal height, flat.
    """
    dtype = g.phase_time_s.dtype
    ds = params.gait.double_support_s
    elapsed = g.phase_time_s
    active = decision_open(g, params)
    stance = g.foot_pos_m[g.stance_side]
    support = stance_polygon(g)
    s = footstep.StepState(
        cp_m=e.cp_m,
        omega_per_s=jnp.asarray(omega, dtype),
        foot_pos_m=gait.sole_center(stance),
        foot_yaw_rad=jnp.asarray(0.0, dtype),
        nominal_landing_m=gait.sole_center(state.nominal_landing_m),
        time_to_liftoff_s=jnp.maximum(state.nominal_duration_s - elapsed, 0.0) + ds,
        t_min_s=jnp.maximum(params.min_step_time_s - elapsed, params.min_remaining_s + ds),
        t_max_s=jnp.maximum(params.max_step_time_s - elapsed, params.min_remaining_s + ds),
        swing_foot_m=gait.sole_center(g.foot_pos_m[gait.swing_side(g)]),
        swing_s_per_m=jnp.where(
            params.swing_speed_max_mps > 0, 1.0 / jnp.maximum(params.swing_speed_max_mps, 1e-6), 0.0
        ).astype(dtype),
        lead_s=jnp.asarray(ds + params.landing_tail_s, dtype),
    )
    d = footstep.decide_footstep(
        params.strategy,
        s,
        support,
        state.reachable,
        impulse_bounded_step(
            params, g.phase_duration_s, g.phase_duration_s - elapsed, state.swing_impulse_nms
        ),
    )
    on_plane, tilt = landing_pose(footholds, jnp.maximum(d.region, 0), d.landing_m)
    nominal_z = state.nominal_landing_m[2] - robot.ANKLE_HEIGHT_M
    off_region = jnp.concatenate(
        [
            d.landing_m - jnp.asarray(robot.SOLE_CENTER_M, dtype),
            (nominal_z + robot.ANKLE_HEIGHT_M)[None],
        ]
    )
    in_region = d.region >= 0
    landing = jnp.where(in_region, on_plane, off_region)
    tilt = jnp.where(in_region, tilt, 0.0)
    new_duration = elapsed + d.time_to_liftoff_s - ds
    g = g.replace(
        landing_m=jnp.where(active, landing, g.landing_m),
        landing_tilt_rad=jnp.where(active, tilt, g.landing_tilt_rad),
        phase_duration_s=jnp.where(active, new_duration, g.phase_duration_s),
    )
    torque = jnp.where(active, d.cog_torque_nm, 0.0)
    return g, torque, jnp.where(active, d.case, -1)


def impulse_bounded_step(
    params: ControllerParams, swing_s, swing_left_s, spent_nms=None
) -> footstep.StepParams:
    """params.step, its torque bound lowered (when params.torque_impulse_bound > 0) so that the
    decisions of one swing together command at most torque_impulse_bound x the impulse the drive
    keeps at the end of a swing that long (arm_drive.DELIVERABLE, per axis and sign): the
    decision then plans no CMP shift the arms and waist cannot make.

    swing_s: () the decided swing's duration [s] (_decide passes the last decision's, so a
      lengthened step spreads a smaller budget, what the joints' travel allows over the longer
      swing, over its longer remaining time).
    swing_left_s: () the decided swing's remaining time [s].
    spent_nms: (2, 2) the impulse this swing's earlier decisions commanded, per axis and sign
      (ControllerState.swing_impulse_nms) [N m s]; None = none.
    Each tick the bound, per axis and sign, is (budget - spent) / max(swing_left_s,
    min_remaining_s): a torque held over the rest of the swing then spends no more than what
    is left of the budget. Returns step with torque_max_nm (2, 2).
    """
    if not params.torque_impulse_bound:
        return params.step
    step = params.step
    dtype = step.torque_max_nm.dtype
    deliverable = arm_drive.DELIVERABLE[params.arm_momentum_drive]
    budget_nms = params.torque_impulse_bound * deliverable.swing_impulse_nms(swing_s, dtype)
    if spent_nms is not None:
        budget_nms = jnp.maximum(budget_nms - spent_nms, 0.0)
    bound = budget_nms / jnp.maximum(swing_left_s, params.min_remaining_s)
    torque_max = footstep.torque_bounds_nm(step.torque_max_nm)
    return step.replace(torque_max_nm=jnp.minimum(torque_max, bound))


def tick(
    state: ControllerState,
    sensordata: jnp.ndarray,
    command: gait.Command,
    footholds: Footholds,
    params: ControllerParams,
    dt_s: float = robot.TIMESTEP_S,
):
    """One control tick.

    Args:
      state: ControllerState from the previous tick (or init_state).
      sensordata: (robot.NSENSORDATA,) the simulator's sensor vector.
      command: what to walk (gait.Command).
      footholds: steppable regions and their heights.
      params: ControllerParams.
      dt_s: control period = simulation step [s] (static).
    Returns:
      (ctrl (robot.NU,) joint targets [rad], next ControllerState, Telemetry).
    """
    # Eq. 2 at the COM height commanded (com_height_m unless pelvis_drop lowers it): the last
    # tick's command, which the robot is tracking now; used for the CP (Eq. 8), the step
    # decision, the ZMP of Eq. 10 and the COM reference alike. Disabled, the constant of
    # com_height_m as before (a select, so that a constant margin folds it away).
    omega = jnp.where(
        params.pelvis_reach_margin_m > 0,
        commanded_omega(state.pelvis_drop_m, params),
        lipm.omega(params.com_height_m),
    )
    e = est_mod.estimate(sensordata, omega)
    dtype = e.com_m.dtype

    # Gait phase; on a new lift-off remember the nominal step.
    g = gait.advance(hold_liftoff(state.gait, e.cp_m, params, dt_s), command, params.gait, dt_s)
    lifted = (g.phase == gait.PHASE_SINGLE) & (state.gait.phase != gait.PHASE_SINGLE)
    nominal_landing = jnp.where(lifted, g.landing_m, state.nominal_landing_m)
    nominal_duration = jnp.where(lifted, g.phase_duration_s, state.nominal_duration_s)
    # Fig. 4's clip once per lift-off (under vmap: on ticks where some env lifts off, for
    # those envs alone where they are few).
    reachable = batch_cond.when(
        lifted, reachable_regions, state.reachable, g, footholds, params, sparse=True
    )
    state = state.replace(
        nominal_landing_m=nominal_landing,
        nominal_duration_s=nominal_duration,
        reachable=reachable,
        swing_impulse_nms=jnp.where(lifted, 0.0, state.swing_impulse_nms),
    )

    # Footstep decision (Sec. V), every tick of single support (skipped outside it; under
    # vmap, skipped on ticks where no env of the batch decides).
    g, cog_torque, case = batch_cond.when(
        decision_open(g, params),
        _decide,
        (g, jnp.zeros(2, dtype), jnp.asarray(-1, jnp.int32)),
        state,
        g,
        e,
        omega,
        footholds,
        params,
    )

    # ZMP of Eq. 10 from the measured CP, projected onto the support polygon (Sec. III-B).
    pat = gait.zmp_pattern(g, command, params.gait)
    zmp_raw = zmp.analytic_zmp(
        e.cp_m,
        pat.zmp_cur_m,
        pat.zmp_next_m,
        pat.landing_m,
        pat.time_to_land_s,
        jnp.maximum(pat.time_to_liftoff_s, params.min_horizon_s),
        omega,
    )
    zmp_des = polygon.project(support_polygon(g), zmp_raw).point_m

    # COM reference: its acceleration is the LIPM's (Eq. 1) evaluated at the measured COM under
    # the desired ZMP, so that the real robot, tracking the reference, realizes that ZMP; the
    # reference is pulled towards the measured state so that it adopts disturbances.
    acc = omega**2 * (e.com_m[:2] - zmp_des)
    com_ref_vel = state.com_ref_vel_mps + dt_s * (
        acc + params.sync_vel_per_s * (e.com_vel_mps[:2] - state.com_ref_vel_mps)
    )
    com_ref = state.com_ref_m + dt_s * (
        com_ref_vel + params.sync_pos_per_s * (e.com_m[:2] - state.com_ref_m)
    )
    # COM compliance: integrate the ZMP tracking error into a COM offset.
    offset = state.com_offset_m + dt_s * (
        params.zmp_feedback_gain_per_s * (e.zmp_m - zmp_des)
        - params.zmp_feedback_leak_per_s * state.com_offset_m
    )
    offset = jnp.clip(offset, -params.zmp_feedback_limit_m, params.zmp_feedback_limit_m)
    com_cmd = com_ref + offset

    # Swing foot towards the (possibly modified) landing point and time.
    g = gait.swing_update(g, params.gait, dt_s, params.landing_tail_s)

    # Support height followed by the pelvis.
    support_z = g.foot_pos_m[g.stance_side, 2] - robot.ANKLE_HEIGHT_M
    support_z = jnp.where(
        g.phase == gait.PHASE_STAND, jnp.min(g.foot_pos_m[:, 2]) - robot.ANKLE_HEIGHT_M, support_z
    )
    ground_z = state.ground_z_m + (dt_s / (params.ground_filter_s + dt_s)) * (
        support_z - state.ground_z_m
    )

    # Whole body: pelvis placed so that the COM goes to com_cmd, legs by IK (feet at their
    # tilts: the swing foot's towards the landing surface's, the stance foot's as it landed),
    # torso upright.
    com_to_pelvis = e.pelvis_pos_m[:2] - e.com_m[:2]
    pelvis_xy = com_cmd + com_to_pelvis
    pelvis_z = ground_z + params.pelvis_height_m
    drop = pelvis_drop(pelvis_xy, pelvis_z, g, state.pelvis_drop_m, params, dt_s)
    pelvis = jnp.concatenate([pelvis_xy, (pelvis_z - drop)[None]])
    eye = jnp.eye(3, dtype=dtype)
    # The swing leg's IK from the pelvis pose blended towards the measured one (swing_pelvis_
    # feedback), so that the swing foot follows its world reference when the body leans or lags.
    w = params.swing_pelvis_feedback
    pelvis_rot_meas = est_mod.quat_to_mat(e.pelvis_quat)
    lean = gait.foot_rotation(w * gait.tilt_from_normal(pelvis_rot_meas[:, 2]))
    swinging = (
        (g.phase == gait.PHASE_SINGLE) & (gait.swing_side(g) == jnp.arange(2)) & (w > 0)
    )  # at 0 the reference exactly, whatever the measured pose holds
    pelvis_at = [
        jnp.where(swinging[s], pelvis + w * (e.pelvis_pos_m - pelvis), pelvis) for s in range(2)
    ]
    pelvis_rot = [jnp.where(swinging[s], lean, eye) for s in range(2)]
    legs = [
        kinematics.leg_ik(
            pelvis_at[s], pelvis_rot[s], g.foot_pos_m[s], gait.foot_rotation(g.foot_tilt_rad[s]), s
        )
        for s in range(2)
    ]
    arm = arm_drive.arm_step(
        state.arm,
        cog_torque,
        params.arm,
        dt_s,
        drive=params.arm_momentum_drive,
        base_rot=pelvis_rot_meas,
        measured=(e.drive_q_rad, e.drive_qd_rad_s),
    )
    arm_targets, waist_target = arm_drive.servo_targets(arm)

    ctrl = jnp.zeros(robot.NU, dtype)
    ctrl = ctrl.at[robot.LEG_ACT_ID[0]].set(legs[0]).at[robot.LEG_ACT_ID[1]].set(legs[1])
    ctrl = ctrl.at[robot.ARM_ACT_ID].set(arm_targets)
    if params.arm_momentum_drive == arm_drive.ArmDrive.ARMS_WAIST:  # else the waist upright
        ctrl = ctrl.at[robot.WAIST_ACT_ID[1]].set(waist_target)
    lo, hi = (
        jnp.asarray(robot.ACT_CTRL_RANGE[:, 0], dtype),
        jnp.asarray(robot.ACT_CTRL_RANGE[:, 1], dtype),
    )
    ctrl = jnp.clip(ctrl, lo, hi)

    new_state = state.replace(
        gait=g,
        arm=arm,
        com_ref_m=com_ref,
        com_ref_vel_mps=com_ref_vel,
        com_offset_m=offset,
        ground_z_m=ground_z,
        pelvis_drop_m=drop,
        swing_impulse_nms=state.swing_impulse_nms
        + dt_s * jnp.stack([jnp.maximum(-cog_torque, 0.0), jnp.maximum(cog_torque, 0.0)], -1),
    )
    telemetry = Telemetry(
        com_m=e.com_m,
        cp_m=e.cp_m,
        zmp_des_m=zmp_des,
        zmp_raw_m=zmp_raw,
        zmp_meas_m=e.zmp_m,
        landing_m=g.landing_m,
        time_to_land_s=jnp.where(
            g.phase == gait.PHASE_SINGLE, g.phase_duration_s - g.phase_time_s, 0.0
        ),
        phase=g.phase,
        stance_side=g.stance_side,
        steps_done=g.steps_done,
        cog_torque_nm=cog_torque,
        case=case,
        foot_force_n=e.foot_force_n,
    )
    return ctrl, new_state, telemetry
