"""Gait timing, nominal footstep plan and swing-foot trajectory.

Phases: PHASE_STAND (both feet down, no step pending), PHASE_DOUBLE (both feet down, a lift-off
pending) and PHASE_SINGLE (one foot swinging). In single support `stance_side` is the foot on
the ground; in double support it is the foot that will carry the next single support (the foot
that just landed, or for the first step the foot that does not swing first).

The ZMP pattern of Section III-A needs, at every tick, the constant ZMP references of the
current and next steps (Eq. 4), the landing point x_f and the times T_s (landing) and T_d
(lift-off of the current support foot), with the current time t = 0; `zmp_pattern` gives them.

The swing foot is re-planned every tick as a quintic from its current reference position,
velocity and acceleration to the landing point with zero velocity and acceleration at the
remaining time, so the landing point and time may move every tick and the foot still lands at
rest. Its height goes to an apex first and then to the landing height the same way, and its
tilt (roll, pitch; zero yaw, R = Ry(pitch) Rx(roll)) goes from the lift-off tilt to the landing
surface's the same way as the horizontal position (Sec. VI: the landing foot's inclination).
"""

from __future__ import annotations

import enum

import jax.numpy as jnp
from flax import struct

from gaitlab import terrain
from gaitlab.humanoid import robot


class Phase(enum.IntEnum):
    """The gait's phase (GaitState.phase, int32 inside jit)."""

    STAND = 0
    DOUBLE = 1
    SINGLE = 2


class Mode(enum.IntEnum):
    """What a Command asks for (Command.mode, int32 inside jit)."""

    STAND = 0  # keep standing
    STEP = 1  # take num_steps steps of step_length_m (0 = step in place), the last closes the feet


# The codes by their module names (the members themselves).
PHASE_STAND, PHASE_DOUBLE, PHASE_SINGLE = Phase.STAND, Phase.DOUBLE, Phase.SINGLE
MODE_STAND, MODE_STEP = Mode.STAND, Mode.STEP


@struct.dataclass
class Command:
    """What to walk.

    mode: MODE_STAND or MODE_STEP (int32).
    step_length_m: forward distance between consecutive footholds [m]; 0 steps in place.
      Either a scalar (every step), or a (P,) nominal footstep plan: step k (0-based, from the
      first lift-off) is step_length_m[min(k, P - 1)] long, e.g. long steps across the gaps of
      a stepping-stone path and short ones on the stones (push.path_step_plan).
    num_steps: number of steps including the final one that brings the feet together (int32).
    first_swing_side: 0 left, 1 right (int32).
    """

    mode: jnp.ndarray
    step_length_m: jnp.ndarray
    num_steps: jnp.ndarray
    first_swing_side: jnp.ndarray

    @classmethod
    def make(
        cls,
        mode: int,
        step_length_m: float = 0.0,
        num_steps: int = 0,
        first_swing_side: int = 1,
        dtype=jnp.float32,
    ) -> Command:
        return cls(
            mode=jnp.int32(mode),
            step_length_m=jnp.asarray(step_length_m, dtype),
            num_steps=jnp.int32(num_steps),
            first_swing_side=jnp.int32(first_swing_side),
        )


@struct.dataclass
class GaitParams:
    """Timing and geometry of the nominal gait (paper: 0.7 s step cycle, 0.15 m steps).

    single_support_s: nominal swing duration [s].
    double_support_s: double support between two single supports [s].
    initial_shift_s: double support before the first lift-off, moving the CP onto the first
      support foot [s].
    swing_height_m: apex of the swing foot above the higher of lift-off and landing [m].
    foot_spacing_m: lateral distance between the ankles of a nominal step [m].
    stand_horizon_s: T_d used in Eq. 10 while standing (no lift-off pending) [s].
    zmp_inward_m: the constant ZMP reference of a single-support foot (x_Z^cur, x_Z^next of
      Eq. 4) and the CP target at lift-off (x_f of Eq. 7) lie this far inside the sole centre,
      towards the other foot [m]. It shrinks the lateral CP swing of every step by twice this,
      which keeps the ZMP of Eq. 10 away from the outer sole edge at a 0.7 s step cycle.
    """

    single_support_s: float = 0.6
    double_support_s: float = 0.1
    initial_shift_s: float = 0.5
    swing_height_m: float = 0.06
    foot_spacing_m: float = robot.NOMINAL_FOOT_SPACING_M
    stand_horizon_s: float = 1.0
    zmp_inward_m: float = 0.02


@struct.dataclass
class GaitState:
    """Gait phase and foot references (world frame).

    phase: PHASE_* (int32).
    phase_time_s: time since the phase began [s].
    phase_duration_s: planned duration of the current phase [s]; in single support this is the
      step time, which the footstep decision may change every tick.
    stance_side: see module docstring (int32).
    steps_done: landings so far (int32).
    foot_pos_m: (2, 3) ankle references of both feet [m]; the swing foot's entry moves.
    swing_vel_mps, swing_acc_mps2: (3,) swing-foot reference velocity and acceleration.
    landing_m: (3,) ankle landing target of the swing foot [m].
    foot_tilt_rad: (2, 2) roll, pitch of both feet [rad] (foot_rotation); the swing foot's moves.
    swing_tilt_vel_rad_s, swing_tilt_acc_rad_s2: (2,) swing-foot tilt rate and acceleration.
    landing_tilt_rad: (2,) roll, pitch target of the swing foot at landing [rad].
    liftoff_z_m: ankle height of the swing foot at lift-off [m].
    zmp_from_m: (2,) ZMP reference at the start of the double-support ramp (Eq. 3) [m].
    """

    phase: jnp.ndarray
    phase_time_s: jnp.ndarray
    phase_duration_s: jnp.ndarray
    stance_side: jnp.ndarray
    steps_done: jnp.ndarray
    foot_pos_m: jnp.ndarray
    swing_vel_mps: jnp.ndarray
    swing_acc_mps2: jnp.ndarray
    landing_m: jnp.ndarray
    foot_tilt_rad: jnp.ndarray
    swing_tilt_vel_rad_s: jnp.ndarray
    swing_tilt_acc_rad_s2: jnp.ndarray
    landing_tilt_rad: jnp.ndarray
    liftoff_z_m: jnp.ndarray
    zmp_from_m: jnp.ndarray

    @classmethod
    def standing(cls, ankle_pos_m: jnp.ndarray) -> GaitState:
        """Both feet down at ankle_pos_m (2, 3), no step pending."""
        dtype = ankle_pos_m.dtype
        z3, z2 = jnp.zeros(3, dtype), jnp.zeros(2, dtype)
        return cls(
            phase=jnp.int32(PHASE_STAND),
            phase_time_s=jnp.asarray(0.0, dtype),
            phase_duration_s=jnp.asarray(0.0, dtype),
            stance_side=jnp.int32(0),
            steps_done=jnp.int32(0),
            foot_pos_m=ankle_pos_m,
            swing_vel_mps=z3,
            swing_acc_mps2=z3,
            landing_m=ankle_pos_m[0],
            foot_tilt_rad=jnp.zeros((2, 2), dtype),
            swing_tilt_vel_rad_s=z2,
            swing_tilt_acc_rad_s2=z2,
            landing_tilt_rad=z2,
            liftoff_z_m=ankle_pos_m[0, 2],
            zmp_from_m=sole_center(ankle_pos_m).mean(axis=0),
        )


def sole_center(ankle_pos_m: jnp.ndarray) -> jnp.ndarray:
    """(..., 2) centre of the sole rectangle below ankle positions (..., 3) (feet facing +x) [m]."""
    return ankle_pos_m[..., :2] + jnp.asarray(robot.SOLE_CENTER_M, ankle_pos_m.dtype)


def foot_rotation(tilt_rad: jnp.ndarray) -> jnp.ndarray:
    """(3, 3) world-from-foot rotation Ry(pitch) Rx(roll) of a foot tilt (2,) = (roll, pitch) [rad]
    (terrain.rotation_matrix with zero yaw, the stones' convention)."""
    return terrain.rotation_matrix(
        jnp.concatenate([tilt_rad, jnp.zeros_like(tilt_rad[:1])]), xp=jnp
    )


def tilt_from_normal(normal: jnp.ndarray) -> jnp.ndarray:
    """(2,) roll, pitch [rad] of the zero-yaw foot whose sole normal is the unit normal (3,).

    Inverse of foot_rotation's third column (sin p cos r, -sin r, cos p cos r); (0, 0, 1) -> (0, 0).
    """
    roll = jnp.arctan2(-normal[1], jnp.sqrt(normal[0] ** 2 + normal[2] ** 2))
    return jnp.stack([roll, jnp.arctan2(normal[0], normal[2])])


def zmp_point(ankle_pos_m: jnp.ndarray, side, params: GaitParams) -> jnp.ndarray:
    """(2,) ZMP reference point of one foot: the sole centre moved zmp_inward_m inwards [m]."""
    inward = jnp.where(side == 0, -1.0, 1.0) * params.zmp_inward_m
    return sole_center(ankle_pos_m) + jnp.stack([jnp.zeros_like(inward), inward]).astype(
        ankle_pos_m.dtype
    )


def swing_side(state: GaitState) -> jnp.ndarray:
    """The foot that swings now (single support) or next (double support)."""
    return 1 - state.stance_side


def is_last_step(state: GaitState, command: Command) -> jnp.ndarray:
    """The step under way (single support) or about to start is the one that closes the feet."""
    return state.steps_done >= command.num_steps - 1


def nominal_landing(state: GaitState, command: Command, params: GaitParams) -> jnp.ndarray:
    """(3,) nominal ankle landing position of the swing foot, relative to the stance foot.

    Each step lands step_length_m ahead of the stance foot (step k: entry min(k, P - 1) of a
    (P,) plan), the last one beside it.
    """
    stance = state.foot_pos_m[state.stance_side]
    sign = jnp.where(state.stance_side == 0, -1.0, 1.0)  # the swing foot is on the other side
    lengths = jnp.atleast_1d(command.step_length_m)
    length = lengths[jnp.minimum(state.steps_done, lengths.shape[0] - 1)]
    dx = jnp.where(is_last_step(state, command), 0.0, length)
    return stance + jnp.stack([dx, sign * params.foot_spacing_m, jnp.zeros_like(dx)])


def advance(state: GaitState, command: Command, params: GaitParams, dt_s: float) -> GaitState:
    """Advance time by dt_s and make the phase transitions that are due.

    STAND -> DOUBLE when a step is commanded; DOUBLE -> SINGLE at the end of double support
    (the landing target set to the nominal step); SINGLE -> DOUBLE at the end of the step time
    (the swing foot's reference position and tilt snap to their targets), or -> STAND after the
    last step.
    """
    dtype = state.phase_time_s.dtype
    t = state.phase_time_s + dt_s
    stepping = (command.mode == MODE_STEP) & (state.steps_done < command.num_steps)

    # STAND -> DOUBLE (initial weight shift onto the foot that does not swing first).
    start = (state.phase == PHASE_STAND) & stepping
    # DOUBLE -> SINGLE.
    liftoff = (state.phase == PHASE_DOUBLE) & (t >= state.phase_duration_s)
    # SINGLE -> DOUBLE / STAND.
    land = (state.phase == PHASE_SINGLE) & (t >= state.phase_duration_s)
    last = land & is_last_step(state, command)

    s = state
    mid_zmp = sole_center(s.foot_pos_m).mean(axis=0)
    landed_side = swing_side(s)
    foot_landed = s.foot_pos_m.at[landed_side].set(s.landing_m)
    feet = jnp.where(land, foot_landed, s.foot_pos_m)
    tilts = jnp.where(
        land, s.foot_tilt_rad.at[landed_side].set(s.landing_tilt_rad), s.foot_tilt_rad
    )
    z3, z2 = jnp.zeros(3, dtype), jnp.zeros(2, dtype)

    phase = jnp.select(
        [start, liftoff, last, land],
        [PHASE_DOUBLE, PHASE_SINGLE, PHASE_STAND, PHASE_DOUBLE],
        s.phase,
    ).astype(jnp.int32)
    stance = jnp.select(
        [start, land], [1 - command.first_swing_side, landed_side], s.stance_side
    ).astype(jnp.int32)
    duration = jnp.select(
        [start, liftoff, land],
        [
            jnp.asarray(params.initial_shift_s, dtype),
            jnp.asarray(params.single_support_s, dtype),
            jnp.asarray(params.double_support_s, dtype),
        ],
        s.phase_duration_s,
    )
    zmp_from = jnp.select(
        [start, land],
        [mid_zmp, zmp_point(s.foot_pos_m[s.stance_side], s.stance_side, params)],
        s.zmp_from_m,
    )
    new = s.replace(
        phase=phase,
        phase_time_s=jnp.where(start | liftoff | land, 0.0, t).astype(dtype),
        phase_duration_s=duration,
        stance_side=stance,
        steps_done=s.steps_done + land.astype(jnp.int32),
        foot_pos_m=feet,
        foot_tilt_rad=tilts,
        swing_tilt_vel_rad_s=jnp.where(land | liftoff, z2, s.swing_tilt_vel_rad_s),
        swing_tilt_acc_rad_s2=jnp.where(land | liftoff, z2, s.swing_tilt_acc_rad_s2),
        swing_vel_mps=jnp.where(land | liftoff, z3, s.swing_vel_mps),
        swing_acc_mps2=jnp.where(land | liftoff, z3, s.swing_acc_mps2),
        zmp_from_m=zmp_from,
    )
    # On lift-off, target the nominal step, flat.
    nominal = nominal_landing(new, command, params)
    swing_now = new.foot_pos_m[swing_side(new)]
    return new.replace(
        landing_m=jnp.where(liftoff, nominal, new.landing_m),
        landing_tilt_rad=jnp.where(liftoff, z2, new.landing_tilt_rad),
        liftoff_z_m=jnp.where(liftoff, swing_now[2], new.liftoff_z_m),
    )


@struct.dataclass
class ZmpPattern:
    """Inputs of Eq. 10 at the current tick (t = 0).

    zmp_cur_m, zmp_next_m: (2,) constant ZMP references of the current and next step (Eq. 4).
    landing_m: (2,) x_f, where the CP must be at lift-off (Eq. 7).
    time_to_land_s: T_s (<= 0 once landed). time_to_liftoff_s: T_d.
    """

    zmp_cur_m: jnp.ndarray
    zmp_next_m: jnp.ndarray
    landing_m: jnp.ndarray
    time_to_land_s: jnp.ndarray
    time_to_liftoff_s: jnp.ndarray


def zmp_pattern(state: GaitState, command: Command, params: GaitParams) -> ZmpPattern:
    """The ZMP references and times of Eq. 3-12 for the current phase.

    STAND: both references at the midpoint of the soles, T_d = stand_horizon_s.
    DOUBLE: ramp from zmp_from_m to the ZMP point of the next support foot; T_s = -elapsed,
      T_d = remaining double support.
    SINGLE: from the stance foot's ZMP point to the landing foot's (to the midpoint of both
      soles for the last step); T_s = remaining step time, T_d = T_s + double_support_s.
    The landing point x_f of Eq. 7 is the next reference itself (x_f^Z = 0 in Eq. 12).
    """
    dtype = state.phase_time_s.dtype
    mid = sole_center(state.foot_pos_m).mean(axis=0)
    remaining = jnp.maximum(state.phase_duration_s - state.phase_time_s, 0.0)
    stance_zmp = zmp_point(state.foot_pos_m[state.stance_side], state.stance_side, params)
    landing_zmp = zmp_point(state.landing_m, swing_side(state), params)
    last = is_last_step(state, command)
    landing_mid = 0.5 * (
        sole_center(state.foot_pos_m[state.stance_side]) + sole_center(state.landing_m)
    )
    next_ss = jnp.where(last, landing_mid, landing_zmp)

    is_ss = state.phase == PHASE_SINGLE
    is_ds = state.phase == PHASE_DOUBLE
    cur = jnp.where(is_ss, stance_zmp, jnp.where(is_ds, state.zmp_from_m, mid))
    nxt = jnp.where(is_ss, next_ss, jnp.where(is_ds, stance_zmp, mid))
    t_s = jnp.where(is_ss, remaining, jnp.where(is_ds, -state.phase_time_s, 0.0))
    t_d = jnp.where(
        is_ss,
        remaining + params.double_support_s,
        jnp.where(is_ds, remaining, jnp.asarray(params.stand_horizon_s, dtype)),
    )
    return ZmpPattern(
        zmp_cur_m=cur,
        zmp_next_m=nxt,
        landing_m=nxt,
        time_to_land_s=t_s.astype(dtype),
        time_to_liftoff_s=t_d.astype(dtype),
    )


def quintic_step(pos, vel, acc, target, time_left_s, dt_s):
    """One tick along the quintic from (pos, vel, acc) to (target, 0, 0) in time_left_s.

    Re-planned from the current state every tick, so target and time may change between ticks
    and the motion stays continuous in position and velocity. With time_left_s <= dt_s the
    state snaps to the target at rest. Shapes broadcast; returns (pos, vel, acc) after dt_s.
    """
    tf = jnp.maximum(time_left_s, dt_s)
    d = target - pos
    # Coefficients of p(t) = pos + vel t + acc/2 t^2 + c3 t^3 + c4 t^4 + c5 t^5 with
    # p(tf) = target, p'(tf) = 0, p''(tf) = 0.
    c3 = (20 * d - 12 * vel * tf - 3 * acc * tf**2) / (2 * tf**3)
    c4 = (-30 * d + 16 * vel * tf + 3 * acc * tf**2) / (2 * tf**4)
    c5 = (12 * d - 6 * vel * tf - acc * tf**2) / (2 * tf**5)
    t = dt_s
    p = pos + vel * t + 0.5 * acc * t**2 + c3 * t**3 + c4 * t**4 + c5 * t**5
    v = vel + acc * t + 3 * c3 * t**2 + 4 * c4 * t**3 + 5 * c5 * t**4
    a = acc + 6 * c3 * t + 12 * c4 * t**2 + 20 * c5 * t**3
    snap = time_left_s <= dt_s
    zero = jnp.zeros_like(p)
    return jnp.where(snap, target, p), jnp.where(snap, zero, v), jnp.where(snap, zero, a)


def swing_update(
    state: GaitState, params: GaitParams, dt_s: float, landing_tail_s: float = 0.0
) -> GaitState:
    """Move the swing foot's reference one tick towards landing_m at the end of the step time.

    Horizontal: quintic to the landing point landing_tail_s [s] before the end of the step time
    (the foot then comes down vertically onto its target). Tilt: quintic to the landing tilt at
    the end.
    Vertical: quintic to the apex until half of the (current) step time, then to the landing
    height. No-op outside single support.
    """
    side = swing_side(state)
    pos = state.foot_pos_m[side]
    elapsed = state.phase_time_s
    remaining = jnp.maximum(state.phase_duration_s - elapsed, 0.0)
    half = 0.5 * (elapsed + remaining)
    going_up = elapsed < half
    apex = jnp.maximum(state.liftoff_z_m, state.landing_m[2]) + params.swing_height_m
    z_target = jnp.where(going_up, apex, state.landing_m[2])
    z_time = jnp.where(going_up, half - elapsed, remaining)
    p_xy, v_xy, a_xy = quintic_step(
        pos[:2],
        state.swing_vel_mps[:2],
        state.swing_acc_mps2[:2],
        state.landing_m[:2],
        remaining - landing_tail_s,
        dt_s,
    )
    p_z, v_z, a_z = quintic_step(
        pos[2], state.swing_vel_mps[2], state.swing_acc_mps2[2], z_target, z_time, dt_s
    )
    tilt, tilt_v, tilt_a = quintic_step(
        state.foot_tilt_rad[side],
        state.swing_tilt_vel_rad_s,
        state.swing_tilt_acc_rad_s2,
        state.landing_tilt_rad,
        remaining,
        dt_s,
    )
    p = jnp.concatenate([p_xy, p_z[None]])
    v = jnp.concatenate([v_xy, v_z[None]])
    a = jnp.concatenate([a_xy, a_z[None]])
    ss = state.phase == PHASE_SINGLE
    return state.replace(
        foot_pos_m=jnp.where(ss, state.foot_pos_m.at[side].set(p), state.foot_pos_m),
        swing_vel_mps=jnp.where(ss, v, state.swing_vel_mps),
        swing_acc_mps2=jnp.where(ss, a, state.swing_acc_mps2),
        foot_tilt_rad=jnp.where(ss, state.foot_tilt_rad.at[side].set(tilt), state.foot_tilt_rad),
        swing_tilt_vel_rad_s=jnp.where(ss, tilt_v, state.swing_tilt_vel_rad_s),
        swing_tilt_acc_rad_s2=jnp.where(ss, tilt_a, state.swing_tilt_acc_rad_s2),
    )
