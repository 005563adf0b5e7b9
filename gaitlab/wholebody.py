"""Whole-body targets: analytic leg IK, torso orientation, arm motion for a COG torque.

Single-instance pure JAX functions; batch with vmap at the edge.

Leg IK: for the hip yaw (z) - roll (x) - pitch (y), knee (y), ankle pitch (y) - roll (x) leg of
envs/humanoid.xml, with hip axes meeting at the hip point and ankle axes at the ankle point, the
joint angles follow in closed form from the pose of the pelvis and the pose of the foot
(Kajita et al., "Introduction to Humanoid Robotics", Sec. 2.5, re-derived for this chain).

Arm motion (paper Sec. V-A(2), Eq. 35): the COG torque tau is realized by accelerating the arms.
A torque tau about the COG is a rate of change of centroidal angular momentum; swinging both
arms in pitch (about y) with angular acceleration qdd gives dL_y/dt ~ I_arm qdd, and swinging
them sideways in roll (about x) gives dL_x/dt ~ I_arm qdd.  The arm reference is a damped
spring back to the idle posture driven by that acceleration, kept inside the joint limits.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from flax import struct

from gaitlab import robot


def rot_x(angle_rad: jnp.ndarray) -> jnp.ndarray:
    """Rotation matrix (3, 3) about x."""
    c, s = jnp.cos(angle_rad), jnp.sin(angle_rad)
    z, o = jnp.zeros_like(c), jnp.ones_like(c)
    return jnp.stack([jnp.stack([o, z, z]), jnp.stack([z, c, -s]), jnp.stack([z, s, c])])


def rot_y(angle_rad: jnp.ndarray) -> jnp.ndarray:
    """Rotation matrix (3, 3) about y."""
    c, s = jnp.cos(angle_rad), jnp.sin(angle_rad)
    z, o = jnp.zeros_like(c), jnp.ones_like(c)
    return jnp.stack([jnp.stack([c, z, s]), jnp.stack([z, o, z]), jnp.stack([-s, z, c])])


def rot_z(angle_rad: jnp.ndarray) -> jnp.ndarray:
    """Rotation matrix (3, 3) about z."""
    c, s = jnp.cos(angle_rad), jnp.sin(angle_rad)
    z, o = jnp.zeros_like(c), jnp.ones_like(c)
    return jnp.stack([jnp.stack([c, -s, z]), jnp.stack([s, c, z]), jnp.stack([z, z, o])])


def leg_ik(
    pelvis_pos_m: jnp.ndarray,
    pelvis_rot: jnp.ndarray,
    ankle_pos_m: jnp.ndarray,
    foot_rot: jnp.ndarray,
    side: int,
) -> jnp.ndarray:
    """Joint angles (6,) [rad] of one leg that put the ankle at a pose relative to the pelvis.

    Args:
      pelvis_pos_m: (3,) pelvis origin, world frame [m].
      pelvis_rot: (3, 3) pelvis orientation (world from pelvis).
      ankle_pos_m: (3,) ankle point, world frame [m].
      foot_rot: (3, 3) foot orientation (world from foot).
      side: 0 left, 1 right (static).
    Returns:
      (6,) hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll [rad]. Targets beyond
      reach are clamped to a nearly straight knee; angles are not clipped to joint limits here.
    """
    a, b = robot.THIGH_LENGTH_M, robot.SHANK_LENGTH_M
    hip_m = pelvis_pos_m + pelvis_rot @ jnp.asarray(robot.HIP_OFFSET_M[side], pelvis_pos_m.dtype)
    r = foot_rot.T @ (hip_m - ankle_pos_m)  # hip seen from the ankle, foot frame
    c = jnp.clip(jnp.linalg.norm(r), abs(a - b) + 1e-3, a + b - 1e-4)
    cos_knee = (c * c - a * a - b * b) / (2.0 * a * b)
    knee = jnp.arccos(jnp.clip(cos_knee, -1.0, 1.0))
    ankle_r = jnp.arctan2(r[1], r[2])
    w = jnp.sqrt(r[1] ** 2 + r[2] ** 2)
    ankle_p = -jnp.arctan2(r[0], w) - jnp.arctan2(a * jnp.sin(knee), b + a * jnp.cos(knee))
    hip_rot = pelvis_rot.T @ foot_rot @ rot_x(-ankle_r) @ rot_y(-(knee + ankle_p))
    hip_y = jnp.arctan2(-hip_rot[0, 1], hip_rot[1, 1])
    hip_r = jnp.arctan2(hip_rot[2, 1], jnp.sqrt(hip_rot[0, 1] ** 2 + hip_rot[1, 1] ** 2))
    hip_p = jnp.arctan2(-hip_rot[2, 0], hip_rot[2, 2])
    return jnp.stack([hip_y, hip_r, hip_p, knee, ankle_p, ankle_r])


@struct.dataclass
class ArmState:
    """Reference state of the arm joints used for the COG torque.

    q_rad: (2, 4) arm joint reference per side, robot.ARM_JOINTS order [rad].
    qd_rad_s: (2, 4) its rate [rad/s].
    """

    q_rad: jnp.ndarray
    qd_rad_s: jnp.ndarray

    @classmethod
    def nominal(cls, dtype=jnp.float32) -> "ArmState":
        q = jnp.asarray(robot.NOMINAL_ARM_Q, dtype)
        return cls(q_rad=q, qd_rad_s=jnp.zeros_like(q))


@struct.dataclass
class ArmParams:
    """Arm motion for the COG torque.

    inertia_pitch_kgm2: effective inertia of both arms swinging in pitch about the shoulders,
      seen from the COG [kg m^2]; converts a torque about y into a shoulder pitch acceleration.
    inertia_roll_kgm2: the same for both arms swinging in roll (torque about x).
    return_freq_hz: natural frequency of the spring pulling the arms back to the idle posture.
    damping_ratio: damping of that spring.
    limit_margin_rad: distance kept from the joint limits [rad].
    """

    inertia_pitch_kgm2: float = 3.0
    inertia_roll_kgm2: float = 3.0
    return_freq_hz: float = 0.8
    damping_ratio: float = 1.0
    limit_margin_rad: float = 0.1


def arm_step(
    state: ArmState, cog_torque_nm: jnp.ndarray, params: ArmParams, dt_s: float
) -> ArmState:
    """Advance the arm reference by one tick so that the arms produce a torque about the COG.

    The robot's body receives the reaction of the arms' angular acceleration: to make the
    centroidal angular momentum change at rate -tau (so that the rest of the body feels +tau,
    the torque that shifts the effective ZMP in Eq. 35), both shoulder pitch joints accelerate
    together by tau_y / I_pitch and both shoulder roll joints by -/+ tau_x / I_roll
    (mirrored per side so the arms swing in the same world direction).

    Args:
      state: current arm reference.
      cog_torque_nm: (2,) commanded torque about the COG, (tau_x, tau_y) [N m].
      params: arm parameters.
      dt_s: control period [s].
    Returns:
      The next ArmState; references stay within the joint limits minus a margin and the rate is
      zeroed where a limit is reached.
    """
    dtype = state.q_rad.dtype
    tau = jnp.asarray(cog_torque_nm, dtype)
    # Shoulder pitch axis is +y on both arms; shoulder roll axis is +x on both arms.
    drive = jnp.zeros((2, 4), dtype)
    drive = drive.at[:, 0].set(tau[1] / params.inertia_pitch_kgm2)
    drive = drive.at[:, 1].set(tau[0] / params.inertia_roll_kgm2)
    wn = 2.0 * np.pi * params.return_freq_hz
    q0 = jnp.asarray(robot.NOMINAL_ARM_Q, dtype)
    qdd = drive - wn * wn * (state.q_rad - q0) - 2.0 * params.damping_ratio * wn * state.qd_rad_s
    qd = state.qd_rad_s + dt_s * qdd
    q = state.q_rad + dt_s * qd
    lo = jnp.asarray(robot.ARM_RANGE[..., 0], dtype) + params.limit_margin_rad
    hi = jnp.asarray(robot.ARM_RANGE[..., 1], dtype) - params.limit_margin_rad
    q_clipped = jnp.clip(q, lo, hi)
    qd = jnp.where(q_clipped != q, 0.0, qd)
    return ArmState(q_rad=q_clipped, qd_rad_s=qd)
