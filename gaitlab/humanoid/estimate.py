"""State estimate from the simulator's sensor vector: COM, COM velocity, CP, contacts, ZMP.

Everything is read from `sensordata` of the humanoid's MJCF, which is the same vector in MuJoCo C
and in MJX, so one controller runs on both:
- COM: `subtreecom` of the root body (the whole robot's subtree_com);
- COM velocity: `subtreelinvel` of the root, i.e. the robot's linear momentum / total mass;
- CP: Eq. 8 with omega of Eq. 2;
- foot wrenches: force/torque sensors at the ankle sites, as on a real robot's 6-axis sensors;
  from them the vertical load per foot, contact flags and the measured ZMP;
- the arm and waist-pitch encoders (angle and rate), for the arm drive's momentum loop.
After mj_step, sensordata describes the state at the start of that step: the estimate lags the
simulator by one 2 ms step, like a real sensor pipeline.
"""

from __future__ import annotations

import jax.numpy as jnp
from flax import struct

from gaitlab.core import lipm
from gaitlab.humanoid import robot

CONTACT_FORCE_N = 30.0  # a foot carrying more vertical load than this is in contact


@struct.dataclass
class Estimate:
    """One robot's estimated state (world frame unless noted).

    com_m: (3,) centre of mass [m].
    com_vel_mps: (3,) COM velocity [m/s].
    cp_m: (2,) capture point, Eq. 8 [m].
    pelvis_pos_m: (3,) pelvis origin [m].
    pelvis_quat: (4,) pelvis orientation (w, x, y, z).
    ankle_pos_m: (2, 3) ankle points, left and right [m].
    foot_force_n: (2,) vertical ground reaction carried by each foot [N] (>= 0).
    contact: (2,) bool, foot_force_n > CONTACT_FORCE_N.
    zmp_m: (2,) measured ZMP on the sole plane from the ankle wrenches [m]; the midpoint of the
      ankles when no foot carries load.
    drive_q_rad: (9,) encoder angles of robot.DRIVE_JOINTS [rad].
    drive_qd_rad_s: (9,) their rates [rad/s].
    """

    com_m: jnp.ndarray
    com_vel_mps: jnp.ndarray
    cp_m: jnp.ndarray
    pelvis_pos_m: jnp.ndarray
    pelvis_quat: jnp.ndarray
    ankle_pos_m: jnp.ndarray
    foot_force_n: jnp.ndarray
    contact: jnp.ndarray
    zmp_m: jnp.ndarray
    drive_q_rad: jnp.ndarray
    drive_qd_rad_s: jnp.ndarray


def _sensor(sensordata: jnp.ndarray, key: str, side: int | None = None) -> jnp.ndarray:
    sl = robot.SENSOR_SLICES[key] if side is None else robot.SENSOR_SLICES[key][side]
    return sensordata[sl[0] : sl[1]]


def quat_to_mat(quat: jnp.ndarray) -> jnp.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = quat[0], quat[1], quat[2], quat[3]
    return jnp.stack(
        [
            jnp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)]),
            jnp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)]),
            jnp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]),
        ]
    )


def estimate(sensordata: jnp.ndarray, omega_per_s: jnp.ndarray) -> Estimate:
    """Estimate the robot's state from its sensor vector.

    Args:
      sensordata: (robot.NSENSORDATA,) MuJoCo / MJX sensordata.
      omega_per_s: LIPM omega of Eq. 2 used for the CP [1/s].
    Returns:
      Estimate.
    """
    com = _sensor(sensordata, "com_pos")
    com_vel = _sensor(sensordata, "com_vel")
    cp = lipm.capture_point(com[:2], com_vel[:2], omega_per_s)
    ankle = jnp.stack([_sensor(sensordata, "ankle_pos", s) for s in range(2)])
    fz, zmp_num = [], []
    for s in range(2):
        rot = quat_to_mat(_sensor(sensordata, "foot_quat", s))
        # The sensors give the wrench the shank applies to the foot, in the foot frame; the ground
        # reaction is its opposite (the foot's own weight is neglected).
        force_g = -(rot @ _sensor(sensordata, "ankle_force", s))
        torque_s = rot @ _sensor(sensordata, "ankle_torque", s)
        f = jnp.maximum(force_g[2], 0.0)
        h = robot.ANKLE_HEIGHT_M
        # Moment balance of the foot about the ankle with the reaction acting at the sole plane:
        # -tau = r x F, r = (px, py, -h)  =>  px = (tau_y - h Fx)/Fz, py = (-tau_x - h Fy)/Fz.
        px_fz = torque_s[1] - h * force_g[0]
        py_fz = -torque_s[0] - h * force_g[1]
        fz.append(f)
        zmp_num.append(
            jnp.stack(
                [
                    ankle[s, 0] * f + jnp.where(f > 0, px_fz, 0.0),
                    ankle[s, 1] * f + jnp.where(f > 0, py_fz, 0.0),
                ]
            )
        )
    fz = jnp.stack(fz)
    total = fz[0] + fz[1]
    mid = 0.5 * (ankle[0, :2] + ankle[1, :2])
    zmp = jnp.where(
        total > CONTACT_FORCE_N, (zmp_num[0] + zmp_num[1]) / jnp.maximum(total, 1e-6), mid
    )
    return Estimate(
        com_m=com,
        com_vel_mps=com_vel,
        cp_m=cp,
        pelvis_pos_m=_sensor(sensordata, "pelvis_pos"),
        pelvis_quat=_sensor(sensordata, "pelvis_quat"),
        ankle_pos_m=ankle,
        foot_force_n=fz,
        contact=fz > CONTACT_FORCE_N,
        zmp_m=zmp,
        drive_q_rad=_sensor(sensordata, "drive_q"),
        drive_qd_rad_s=_sensor(sensordata, "drive_qd"),
    )
