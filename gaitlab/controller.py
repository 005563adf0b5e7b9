"""One control tick of the capture-point walking controller: sensors -> actuator targets.

    estimate (COM, COM velocity, CP, contacts, ZMP)                      estimate.py
    -> gait phase and nominal footstep plan                               gait.py
    -> footstep decision: landing point, step time, COG torque (Sec. V)   footstep.py
       recomputed every tick of single support
    -> ZMP of Eq. 10 from the measured CP, projected onto the support
       polygon (Sec. III-B, Eq. 15-17)                                    zmp.py, polygon.py
    -> COM reference from the LIPM (Eq. 1) driven by that ZMP             lipm.py
    -> ZMP tracking feedback (COM compliance) and swing-foot trajectory
    -> leg IK, upright torso, arm motion for the COG torque              wholebody.py
    -> position-servo targets (ctrl)

`tick` is pure and single-instance: jit it, vmap it over robots. It reads only `sensordata`
(identical in MuJoCo C and MJX), so the same function drives both simulators.

The ZMP tracking feedback a position-controlled robot needs: the COM reference is integrated
from the desired ZMP, and the commanded COM is shifted by an offset that integrates the
measured-minus-desired ZMP error (a COM-ZMP regulator in the spirit of Kajita et al. 2010, the
paper's ref. [1]): when the measured ZMP lags behind the desired one, the commanded COM moves
ahead, which accelerates the COM and moves the real ZMP back. The offset leaks to zero.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from gaitlab import batch_cond, estimate as est_mod
from gaitlab import footstep, gait, lipm, polygon, regions, robot, wholebody, zmp

SUPPORT_N_MAX = 8  # vertices of the support polygon (hull of two rectangles)
# JAXON's safe sole (Sec. "Numbers"): +-0.075 x +-0.055 m around the sole centre. The desired
# ZMP is projected onto it rather than onto the full sole, to keep a margin for tracking errors.
SAFE_SOLE_HALF_M = (0.075, 0.055)


@struct.dataclass
class Footholds:
    """Where the robot may step (world frame).

    regions: Polygon set, vertices (M, N, 2) [m], count (M,) (0 = unused slot).
    top_z_m: (M,) height of each region's surface under its centroid [m].
    normal: (M, 3) upward unit normal of each region's surface; with top_z_m it gives the
      plane a step into the region lands on (height and tilt, Sec. VI).
    """

    regions: polygon.Polygon
    top_z_m: jnp.ndarray
    normal: jnp.ndarray

    @classmethod
    def flat(cls, half_extent_m: float = 50.0, n_max: int = 8, dtype=np.float32) -> "Footholds":
        """One square region around the origin at height 0 (a flat floor)."""
        sq = polygon.rectangle(-half_extent_m, half_extent_m, -half_extent_m, half_extent_m,
                               n_max=n_max, dtype=dtype)
        regions = polygon.stack([sq], m_max=1, n_max=n_max, dtype=dtype)
        return cls(regions=regions, top_z_m=jnp.zeros((1,), dtype),
                   normal=jnp.asarray([[0.0, 0.0, 1.0]], dtype))


@struct.dataclass
class ControllerParams:
    """Parameters of the controller (pytree of scalars, so sweeps may vary them).

    gait, arm: see gait.GaitParams, wholebody.ArmParams.
    step: footstep.StepParams of the step modification.
    reach: regions.ReachableRect, where the swing foot can land relative to the support foot.
    strategy: footstep.Strategy as int32 (traced, so one compiled tick serves all strategies).
    com_height_m: COM height above the sole plane used in Eq. 2 [m].
    pelvis_height_m: pelvis origin above the support sole plane [m].
    zmp_feedback_gain_per_s: COM-compliance gain, d(offset)/dt = k (zmp_meas - zmp_des) [1/s].
    zmp_feedback_leak_per_s: leak of that offset [1/s].
    zmp_feedback_limit_m: bound of that offset [m].
    min_horizon_s: lower bound on T_d in Eq. 10 [s]. Eq. 10's CP gain 2 / (1 - e^{-2 w T_d})
      grows without bound as the double support ends (T_d -> 0); bounding T_d keeps the ZMP from
      jumping between the polygon's edges at every lift-off.
    sync_pos_per_s, sync_vel_per_s: rates at which the COM reference position and velocity are
      pulled towards the measured ones [1/s].
    min_step_time_s: least time from the swing foot's lift-off to the support foot's lift-off.
    max_step_time_s: the same, largest.
    min_remaining_s: below this remaining swing time the step decision is frozen [s].
    ground_filter_s: time constant of the pelvis height following the support height [s].
    liftoff_hold_max_s: longest extension of a double support while the CP has not reached the
      next support foot (hold_liftoff, Eq. 7) [s]; 0 disables it.
    swing_speed_max_mps: mean horizontal speed the swing foot can still make: the step time of
      a landing d metres from the swing foot is at least d / this (footstep.StepState's reach
      limit) [m/s]; 0 disables it.
    landing_tail_s: the swing foot's horizontal motion ends this long before its landing, so it
      comes down vertically onto the target (gait.swing_update); the reach limit adds it, and the
      decision is frozen at least this long before the landing (decision_open), so the target
      does not move once the foot has arrived above it [s].
    swing_pelvis_feedback: how much (0-1) of the measured pelvis pose the swing leg's IK uses in
      place of the reference pose (the COM's pelvis position, upright): its position and its
      roll and pitch, not its yaw; the stance leg's IK keeps the reference. At 0 (off) a body
      leaning forward 4.5 deg after a push lowers a swing foot 0.45 m ahead by about 3.5 cm,
      and crossing a ditch the toe caught the far edge; at 1 the swing foot follows its world
      reference.
    pelvis_reach_margin_m: reach-aware pelvis height (pelvis_drop); 0 (the default) disables
      it. When > 0, in double support the commanded pelvis is lowered below pelvis_height_m
      (at most pelvis_drop_max_m, at pelvis_drop_rate_mps) so that the rear foot, the one to
      lift off next, stays within thigh + shank - this margin of its hip; and the LIPM's omega
      (Eq. 2) wherever the tick uses it (CP, step decision, Eq. 10 ZMP, COM reference, and so
      the lift-off hold) is that of the COM height commanded, com_height_m - the lowering [m].
    pelvis_drop_max_m: the largest such lowering [m].
    pelvis_drop_rate_mps: the speed at which the lowering follows what the reach needs, down
      and back up [m/s].
    arm_momentum_drive: how the arms realize the COG torque of Eq. 35 (wholebody.arm_step):
      0 (the default) the constant-inertia drive of the committed results (wrong sign near the
      idle posture, ~10x too large: wholebody's docstring); 1 the momentum drive, joint
      accelerations solved from the arms' centroidal momentum matrix at the current arm
      reference, rotated into the world with the measured pelvis orientation, within the arm
      actuators' force limits and the joint ranges (the paper's "whole-body IK with
      constraints on angular momentum", Sec. V-A(2)); 2 the same solve over the arms and the
      waist pitch (wholebody.torso_momentum_matrix), the waist_p target then following the
      drive's waist reference (otherwise it is 0, upright, as is waist_y always).  The waist
      pitch moves the whole-body COM (hip strategy); the COM tracking keeps it: the pelvis is
      placed at com_cmd + (measured pelvis - measured COM), the COM read from the sensors
      (estimate.py: subtreecom of the root), so the legs shift the pelvis against the torso's
      COM shift one tick later.
    """

    gait: gait.GaitParams
    arm: wholebody.ArmParams
    step: footstep.StepParams
    strategy: jnp.ndarray
    reach: regions.ReachableRect = regions.ReachableRect()
    com_height_m: float = 0.98
    pelvis_height_m: float = robot.NOMINAL_PELVIS_HEIGHT_M
    zmp_feedback_gain_per_s: float = 15.0
    zmp_feedback_leak_per_s: float = 2.0
    zmp_feedback_limit_m: float = 0.05
    min_horizon_s: float = 0.3
    sync_pos_per_s: float = 2.0
    sync_vel_per_s: float = 2.0
    min_step_time_s: float = 0.5
    max_step_time_s: float = 2.0
    min_remaining_s: float = 0.2
    ground_filter_s: float = 0.2
    liftoff_hold_max_s: float = 0.0
    swing_speed_max_mps: float = 0.0
    landing_tail_s: float = 0.0
    swing_pelvis_feedback: float = 0.0
    pelvis_reach_margin_m: float = 0.0
    pelvis_drop_max_m: float = 0.1
    pelvis_drop_rate_mps: float = 0.1
    arm_momentum_drive: float = 0.0

    @classmethod
    def make(cls, strategy: str = "full", dtype=jnp.float32, **overrides) -> "ControllerParams":
        """Defaults for the gaitlab humanoid with a named strategy (footstep.STRATEGY_NAMES).

        Raises ValueError, naming the field, for parameters that do not fit together (check).
        """
        return cls(
            gait=overrides.pop("gait", gait.GaitParams()),
            arm=overrides.pop("arm", wholebody.ArmParams()),
            step=overrides.pop("step", footstep.step_params(mass_kg=robot.MASS_KG, dtype=dtype)),
            strategy=jnp.int32(footstep.strategy_from_name(strategy)),
            **overrides,
        ).check()

    def check(self) -> "ControllerParams":
        """self, after checking (on concrete values) that the step times fit together: the
        shortest swing, min_step_time_s - gait.double_support_s, must be > 0, max_step_time_s
        >= min_step_time_s, swing_pelvis_feedback in [0, 1], pelvis_reach_margin_m and
        pelvis_drop_max_m >= 0, pelvis_drop_rate_mps > 0, arm_momentum_drive 0, 1 or 2, and
        landing_tail_s shorter than the shortest swing (else the foot would reach its target's
        x-y at lift-off). ValueError naming the field otherwise."""
        ds_s = float(self.gait.double_support_s)
        min_s, max_s = float(self.min_step_time_s), float(self.max_step_time_s)
        if min_s <= ds_s:
            raise ValueError(f"min_step_time_s: must be > gait.double_support_s = {ds_s:g} s "
                             f"(the step time includes the double support), got {min_s:g}")
        if max_s < min_s:
            raise ValueError(f"max_step_time_s: must be >= min_step_time_s = {min_s:g} s, "
                             f"got {max_s:g}")
        if not 0.0 <= float(self.swing_pelvis_feedback) <= 1.0:
            raise ValueError(f"swing_pelvis_feedback: must be in [0, 1], got "
                             f"{float(self.swing_pelvis_feedback):g}")
        for name in ("pelvis_reach_margin_m", "pelvis_drop_max_m"):
            if not float(getattr(self, name)) >= 0.0:
                raise ValueError(f"{name}: must be >= 0, got {float(getattr(self, name)):g}")
        if not float(self.pelvis_drop_rate_mps) > 0.0:
            raise ValueError(f"pelvis_drop_rate_mps: must be > 0, got "
                             f"{float(self.pelvis_drop_rate_mps):g}")
        if float(self.arm_momentum_drive) not in (0.0, 1.0, 2.0):
            raise ValueError(f"arm_momentum_drive: must be 0 (constant-inertia arm drive), 1 "
                             f"(momentum drive) or 2 (arms and waist), got "
                             f"{float(self.arm_momentum_drive):g}")
        if float(self.landing_tail_s) >= min_s - ds_s:
            raise ValueError(f"landing_tail_s: must be < the shortest swing, min_step_time_s - "
                             f"gait.double_support_s = {min_s - ds_s:g} s, got "
                             f"{float(self.landing_tail_s):g}")
        return self


@struct.dataclass
class ControllerState:
    """Everything the controller carries from one tick to the next.

    gait: gait.GaitState.  arm: wholebody.ArmState.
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
    """

    gait: gait.GaitState
    arm: wholebody.ArmState
    com_ref_m: jnp.ndarray
    com_ref_vel_mps: jnp.ndarray
    com_offset_m: jnp.ndarray
    ground_z_m: jnp.ndarray
    nominal_landing_m: jnp.ndarray
    nominal_duration_s: jnp.ndarray
    reachable: polygon.Polygon
    pelvis_drop_m: jnp.ndarray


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


def sole_polygon(ankle_pos_m: jnp.ndarray, half_m=SAFE_SOLE_HALF_M) -> jnp.ndarray:
    """(4, 2) CCW corners of a rectangle around the sole centre of a foot facing +x [m]."""
    c = gait.sole_center(ankle_pos_m)
    hx, hy = half_m
    return c + jnp.asarray([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]], ankle_pos_m.dtype)


def support_polygon(g: gait.GaitState) -> polygon.Polygon:
    """Support polygon for the ZMP projection: the stance safe sole in single support, the
    hull of both safe soles otherwise (skipped in single support, under vmap when no env of the
    batch is in double support: batch_cond)."""
    return batch_cond.when(g.phase != gait.PHASE_SINGLE, _double_support_hull,
                           stance_polygon(g), g)


def _double_support_hull(g: gait.GaitState) -> polygon.Polygon:
    return polygon.hull_of_translates(sole_polygon(g.foot_pos_m[0]), sole_polygon(g.foot_pos_m[1]),
                                      SUPPORT_N_MAX)


def stance_polygon(g: gait.GaitState) -> polygon.Polygon:
    """The stance foot's safe sole as a Polygon padded to SUPPORT_N_MAX vertices."""
    sole = sole_polygon(g.foot_pos_m[g.stance_side])
    return polygon.Polygon(
        vertices_m=jnp.concatenate([sole, jnp.repeat(sole[-1:], SUPPORT_N_MAX - 4, axis=0)]),
        count=jnp.int32(4))


def reachable_regions(g: gait.GaitState, footholds: Footholds, params: ControllerParams):
    """Steppable regions = regions within the reachable rectangle of g's support foot (Fig. 4)."""
    stance = g.foot_pos_m[g.stance_side]
    return regions.reachable_regions(footholds.regions, gait.sole_center(stance), 0.0,
                                     gait.swing_side(g) == 0, params.reach)


def init_state(sensordata: jnp.ndarray, params: ControllerParams,
               footholds: Footholds) -> ControllerState:
    """Controller state for a robot standing on both feet, from its sensors."""
    omega = lipm.omega(params.com_height_m)
    e = est_mod.estimate(sensordata, omega)
    dtype = e.com_m.dtype
    g = gait.GaitState.standing(e.ankle_pos_m)
    return ControllerState(
        gait=g, arm=wholebody.ArmState.nominal(dtype), com_ref_m=e.com_m[:2],
        com_ref_vel_mps=jnp.zeros(2, dtype), com_offset_m=jnp.zeros(2, dtype),
        ground_z_m=jnp.min(e.ankle_pos_m[:, 2]) - robot.ANKLE_HEIGHT_M,
        nominal_landing_m=g.landing_m, nominal_duration_s=jnp.asarray(0.0, dtype),
        reachable=reachable_regions(g, footholds, params),
        pelvis_drop_m=jnp.asarray(0.0, dtype),
    )


def landing_pose(footholds: Footholds, region, sole_xy_m: jnp.ndarray):
    """Ankle landing point (3,) [m] and foot tilt (2,) [rad] of a sole centred above sole_xy_m
    (2,) [m] on a region's plane (Sec. VI): the sole centre on the plane, the sole normal along
    the plane's, zero yaw, the ankle robot.ANKLE_HEIGHT_M along that normal above the sole.

    Level regions (normal (0, 0, 1)) give exactly the ankle above the point at top_z_m + height.
    """
    dtype = sole_xy_m.dtype
    n = footholds.normal[region]
    vertices = footholds.regions.vertices_m[region]
    count = footholds.regions.count[region]
    valid = (jnp.arange(vertices.shape[0]) < count)[:, None]
    centroid = jnp.sum(jnp.where(valid, vertices, 0.0), axis=0) / jnp.maximum(count, 1)
    d = sole_xy_m - centroid
    sole_z = footholds.top_z_m[region] - (n[0] * d[0] + n[1] * d[1]) / n[2]
    tilt = gait.tilt_from_normal(n)
    sole_in_foot = jnp.asarray([robot.SOLE_CENTER_M[0], robot.SOLE_CENTER_M[1], -robot.ANKLE_HEIGHT_M], dtype)
    ankle = jnp.concatenate([sole_xy_m, sole_z[None]]) - gait.foot_rotation(tilt) @ sole_in_foot
    return ankle, tilt


def decision_open(g: gait.GaitState, params: ControllerParams):
    """Whether this tick makes a footstep decision: single support, more than
    params.min_remaining_s (and params.landing_tail_s) before the landing (the decision is
    frozen after that)."""
    frozen_s = jnp.maximum(params.min_remaining_s, params.landing_tail_s)
    return (g.phase == gait.PHASE_SINGLE) & (g.phase_duration_s - g.phase_time_s > frozen_s)


def _decide(state: ControllerState, g: gait.GaitState, e: est_mod.Estimate, omega,
            footholds: Footholds, params: ControllerParams):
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
        cp_m=e.cp_m, omega_per_s=jnp.asarray(omega, dtype), foot_pos_m=gait.sole_center(stance),
        foot_yaw_rad=jnp.asarray(0.0, dtype),
        nominal_landing_m=gait.sole_center(state.nominal_landing_m),
        time_to_liftoff_s=jnp.maximum(state.nominal_duration_s - elapsed, 0.0) + ds,
        t_min_s=jnp.maximum(params.min_step_time_s - elapsed, params.min_remaining_s + ds),
        t_max_s=jnp.maximum(params.max_step_time_s - elapsed, params.min_remaining_s + ds),
        swing_foot_m=gait.sole_center(g.foot_pos_m[gait.swing_side(g)]),
        swing_s_per_m=jnp.where(params.swing_speed_max_mps > 0,
                                1.0 / jnp.maximum(params.swing_speed_max_mps, 1e-6), 0.0).astype(dtype),
        lead_s=jnp.asarray(ds + params.landing_tail_s, dtype),
    )
    d = footstep.decide_footstep(params.strategy, s, support, state.reachable, params.step)
    on_plane, tilt = landing_pose(footholds, jnp.maximum(d.region, 0), d.landing_m)
    nominal_z = state.nominal_landing_m[2] - robot.ANKLE_HEIGHT_M
    off_region = jnp.concatenate([d.landing_m - jnp.asarray(robot.SOLE_CENTER_M, dtype),
                                  (nominal_z + robot.ANKLE_HEIGHT_M)[None]])
    in_region = d.region >= 0
    landing = jnp.where(in_region, on_plane, off_region)
    tilt = jnp.where(in_region, tilt, 0.0)
    new_duration = elapsed + d.time_to_liftoff_s - ds
    g = g.replace(landing_m=jnp.where(active, landing, g.landing_m),
                  landing_tilt_rad=jnp.where(active, tilt, g.landing_tilt_rad),
                  phase_duration_s=jnp.where(active, new_duration, g.phase_duration_s))
    torque = jnp.where(active, d.cog_torque_nm, 0.0)
    return g, torque, jnp.where(active, d.case, -1)


def hold_liftoff(g: gait.GaitState, cp_m: jnp.ndarray, params: ControllerParams,
                 dt_s: float) -> gait.GaitState:
    """Delay the support foot's lift-off while the CP has not yet reached the next support foot.

    The ZMP pattern (Eq. 3-12) and the step decision (Sec. V) both assume that at T_d, the
    lift-off of the current support foot, the CP is at x_f, the next support foot's ZMP point
    (Eq. 7). After a long step the real robot can lag: across a ditch the CP was still 0.1 m
    behind the new support foot's safe sole when the rear foot lifted, so no landing point on
    the far side could capture it (Sec. V's regions and torque at its clamp) and it tipped
    backwards. In double support with a lift-off due, if the measured CP lies inside the
    double-support polygon (so the ZMP can still move it forward, Eq. 13) but behind the back
    edge of the next support foot's safe sole, the double support is extended by one tick, at
    most to double_support_s + liftoff_hold_max_s (0 disables the hold, the default). The
    first lift-off (after the initial weight shift) is not held.
    """
    nxt = gait.sole_center(g.foot_pos_m[g.stance_side])
    behind = cp_m[0] < nxt[0] - SAFE_SOLE_HALF_M[0]
    due = (g.phase == gait.PHASE_DOUBLE) & (g.phase_time_s + dt_s >= g.phase_duration_s)
    room = g.phase_duration_s < params.gait.double_support_s + params.liftoff_hold_max_s
    candidate = due & behind & room & (g.steps_done > 0)
    # The support polygon (a convex hull) only when it can matter (under vmap: for some env).
    inside = batch_cond.when(candidate, lambda g, cp: polygon.contains(support_polygon(g), cp),
                             jnp.asarray(False), g, cp_m)
    hold = candidate & inside
    # advance() lifts off once phase_time + dt >= duration; two ticks ahead keeps the phase.
    return g.replace(phase_duration_s=jnp.where(hold, g.phase_time_s + 2 * dt_s,
                                                g.phase_duration_s))


def commanded_omega(drop_m, params: ControllerParams):
    """LIPM omega of Eq. 2, omega = sqrt(g / z), for the COM height commanded with a pelvis
    lowered by drop_m (pelvis_drop): z = com_height_m - drop_m. The pelvis carries the trunk,
    most of the mass, so the COM is taken to go down with it (as push.Scenario's crouch_m
    does)."""
    return lipm.omega(params.com_height_m - drop_m)


def pelvis_drop(pelvis_xy_m: jnp.ndarray, pelvis_z_m: jnp.ndarray, g: gait.GaitState,
                drop_prev_m: jnp.ndarray, params: ControllerParams, dt_s: float) -> jnp.ndarray:
    """How far to lower the commanded pelvis below pelvis_z_m [m] (0 when disabled).

    With the pelvis at a fixed height, a leg reaches a foot on the ground at most
    sqrt((thigh + shank)^2 - h^2) away horizontally from its hip (0.38 m at h = 0.75 m): after
    a long step the rear leg loses the ground as the COM moves over the front foot, its load
    goes to 0, the ZMP stays on the front heel and the CP stops short of where the lift-off
    hold (Eq. 7) waits for it. In double support the rear foot (the next to lift off, whose
    load lets the ZMP move the CP forward, Eq. 13) is kept within thigh + shank -
    params.pelvis_reach_margin_m of its hip (the hip of an upright pelvis, as the stance legs'
    IK takes it) by lowering the pelvis, at most params.pelvis_drop_max_m. The lowering moves
    towards what is needed at params.pelvis_drop_rate_mps, down and back up: applied at once
    it brought the rear leg back onto the ground within 40 ms (1.85 kN, the ZMP thrown onto the
    rear foot and the CP past the next landing), and the front (landing) leg, stretched at a
    long step's touch-down, is left as it is for the same reason.
    """
    dtype = pelvis_xy_m.dtype
    hip = jnp.asarray(robot.HIP_OFFSET_M, dtype)
    reach = robot.THIGH_LENGTH_M + robot.SHANK_LENGTH_M - params.pelvis_reach_margin_m
    rear = (g.phase == gait.PHASE_DOUBLE) & (jnp.arange(2) == gait.swing_side(g))
    dh = jnp.linalg.norm(pelvis_xy_m[None] + hip[:, :2] - g.foot_pos_m[:, :2], axis=1)
    z_max = g.foot_pos_m[:, 2] + jnp.sqrt(jnp.maximum(reach ** 2 - dh ** 2, 0.0)) - hip[:, 2]
    need = jnp.max(jnp.where(rear, jnp.maximum(pelvis_z_m - z_max, 0.0), 0.0))
    need = jnp.minimum(need, params.pelvis_drop_max_m)
    step = params.pelvis_drop_rate_mps * dt_s
    drop = drop_prev_m + jnp.clip(need - drop_prev_m, -step, step)
    return jnp.where(params.pelvis_reach_margin_m > 0, drop, 0.0).astype(dtype)


def tick(state: ControllerState, sensordata: jnp.ndarray, command: gait.Command,
         footholds: Footholds, params: ControllerParams, dt_s: float = robot.TIMESTEP_S):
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
    omega = jnp.where(params.pelvis_reach_margin_m > 0,
                      commanded_omega(state.pelvis_drop_m, params),
                      lipm.omega(params.com_height_m))
    e = est_mod.estimate(sensordata, omega)
    dtype = e.com_m.dtype

    # Gait phase; on a new lift-off remember the nominal step.
    g = gait.advance(hold_liftoff(state.gait, e.cp_m, params, dt_s), command, params.gait, dt_s)
    lifted = (g.phase == gait.PHASE_SINGLE) & (state.gait.phase != gait.PHASE_SINGLE)
    nominal_landing = jnp.where(lifted, g.landing_m, state.nominal_landing_m)
    nominal_duration = jnp.where(lifted, g.phase_duration_s, state.nominal_duration_s)
    # Fig. 4's clip once per lift-off (under vmap: on ticks where some env lifts off, for
    # those envs alone where they are few).
    reachable = batch_cond.when(lifted, reachable_regions, state.reachable, g, footholds, params,
                                sparse=True)
    state = state.replace(nominal_landing_m=nominal_landing, nominal_duration_s=nominal_duration,
                          reachable=reachable)

    # Footstep decision (Sec. V), every tick of single support (skipped outside it; under
    # vmap, skipped on ticks where no env of the batch decides).
    g, cog_torque, case = batch_cond.when(
        decision_open(g, params), _decide, (g, jnp.zeros(2, dtype), jnp.asarray(-1, jnp.int32)),
        state, g, e, omega, footholds, params)

    # ZMP of Eq. 10 from the measured CP, projected onto the support polygon (Sec. III-B).
    pat = gait.zmp_pattern(g, command, params.gait)
    zmp_raw = zmp.analytic_zmp(e.cp_m, pat.zmp_cur_m, pat.zmp_next_m, pat.landing_m,
                               pat.time_to_land_s,
                               jnp.maximum(pat.time_to_liftoff_s, params.min_horizon_s), omega)
    zmp_des = polygon.project(support_polygon(g), zmp_raw).point_m

    # COM reference: its acceleration is the LIPM's (Eq. 1) evaluated at the measured COM under
    # the desired ZMP, so that the real robot, tracking the reference, realizes that ZMP; the
    # reference is pulled towards the measured state so that it adopts disturbances.
    acc = omega**2 * (e.com_m[:2] - zmp_des)
    com_ref_vel = state.com_ref_vel_mps + dt_s * (
        acc + params.sync_vel_per_s * (e.com_vel_mps[:2] - state.com_ref_vel_mps))
    com_ref = state.com_ref_m + dt_s * (com_ref_vel + params.sync_pos_per_s * (e.com_m[:2] - state.com_ref_m))
    # COM compliance: integrate the ZMP tracking error into a COM offset.
    offset = state.com_offset_m + dt_s * (
        params.zmp_feedback_gain_per_s * (e.zmp_m - zmp_des)
        - params.zmp_feedback_leak_per_s * state.com_offset_m)
    offset = jnp.clip(offset, -params.zmp_feedback_limit_m, params.zmp_feedback_limit_m)
    com_cmd = com_ref + offset

    # Swing foot towards the (possibly modified) landing point and time.
    g = gait.swing_update(g, params.gait, dt_s, params.landing_tail_s)

    # Support height followed by the pelvis.
    support_z = g.foot_pos_m[g.stance_side, 2] - robot.ANKLE_HEIGHT_M
    support_z = jnp.where(g.phase == gait.PHASE_STAND, jnp.min(g.foot_pos_m[:, 2]) - robot.ANKLE_HEIGHT_M,
                          support_z)
    ground_z = state.ground_z_m + (dt_s / (params.ground_filter_s + dt_s)) * (support_z - state.ground_z_m)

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
    swinging = ((g.phase == gait.PHASE_SINGLE) & (gait.swing_side(g) == jnp.arange(2))
                & (w > 0))   # at 0 the reference exactly, whatever the measured pose holds
    pelvis_at = [jnp.where(swinging[s], pelvis + w * (e.pelvis_pos_m - pelvis), pelvis)
                 for s in range(2)]
    pelvis_rot = [jnp.where(swinging[s], lean, eye) for s in range(2)]
    legs = [wholebody.leg_ik(pelvis_at[s], pelvis_rot[s], g.foot_pos_m[s],
                             gait.foot_rotation(g.foot_tilt_rad[s]), s) for s in range(2)]
    arm = wholebody.arm_step(state.arm, cog_torque, params.arm, dt_s,
                             momentum_drive=params.arm_momentum_drive,
                             base_rot=pelvis_rot_meas)

    ctrl = jnp.zeros(robot.NU, dtype)
    ctrl = ctrl.at[robot.LEG_ACT_ID[0]].set(legs[0]).at[robot.LEG_ACT_ID[1]].set(legs[1])
    ctrl = ctrl.at[robot.ARM_ACT_ID].set(arm.q_rad)
    drive = wholebody.concrete_float(params.arm_momentum_drive)  # 0 and 1 leave the waist at 0
    if drive is None:
        ctrl = ctrl.at[robot.WAIST_ACT_ID[1]].set(
            jnp.where(params.arm_momentum_drive > 1.5, arm.waist_q_rad, 0.0))
    elif drive > 1.5:
        ctrl = ctrl.at[robot.WAIST_ACT_ID[1]].set(arm.waist_q_rad)
    lo, hi = jnp.asarray(robot.ACT_CTRL_RANGE[:, 0], dtype), jnp.asarray(robot.ACT_CTRL_RANGE[:, 1], dtype)
    ctrl = jnp.clip(ctrl, lo, hi)

    new_state = state.replace(gait=g, arm=arm, com_ref_m=com_ref, com_ref_vel_mps=com_ref_vel,
                              com_offset_m=offset, ground_z_m=ground_z, pelvis_drop_m=drop)
    telemetry = Telemetry(
        com_m=e.com_m, cp_m=e.cp_m, zmp_des_m=zmp_des, zmp_raw_m=zmp_raw, zmp_meas_m=e.zmp_m,
        landing_m=g.landing_m, time_to_land_s=jnp.where(g.phase == gait.PHASE_SINGLE,
                                                        g.phase_duration_s - g.phase_time_s, 0.0),
        phase=g.phase, stance_side=g.stance_side, steps_done=g.steps_done, cog_torque_nm=cog_torque,
        case=case, foot_force_n=e.foot_force_n,
    )
    return ctrl, new_state, telemetry
