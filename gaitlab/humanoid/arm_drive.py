"""Arm and waist motion that realizes the decision's COG torque, and what it can deliver.

Single-instance pure JAX functions; batch with vmap at the edge. (The leg IK is in
gaitlab.humanoid.kinematics.)

Arm motion (paper Sec. V-A(2), Eq. 35): the COG torque tau is realized by accelerating the arms.
A torque tau about the COG is a rate of change of centroidal angular momentum.  The paper realizes
it "through whole-body inverse kinematics (IK) with constraints on angular momentum [19]", and
"the robot mainly swung its arms".  Two drives (ArmDrive, arm_step):

* ArmDrive.ARMS: the arms' centroidal momentum matrix A(q) (arm_momentum_matrix: closed-form
  kinematics of the two arm chains from the humanoid's MJCF) gives dL/dt = A qdd + dA/dt qd;
  the joint accelerations that make the arms' momentum change at rate tau (x and y rows, all 8
  arm joints) are solved by damped least squares, weighted by the accelerations the actuators'
  force limits allow, with joints braked to stop at their range limits and the whole drive
  scaled down (direction kept) where an actuator's acceleration bound would be exceeded.
* ArmDrive.ARMS_WAIST: the same solve over the 8 arm joints and the waist pitch
  (torso_momentum_matrix, 3 x 9: the arm chains turned with the torso about the waist joint,
  plus the waist column), the waist within its 400 N m force limit and range, with a spring
  back to upright.

Either drive's reference reaches the position servos through servo_targets, which lead it by
the servo's velocity and acceleration terms, so that the joints follow the reference on time.
What the body delivers, and the bound of the decision's torque from it: DELIVERABLE.
"""

from __future__ import annotations

import dataclasses
import enum
import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct

from gaitlab.humanoid import kinematics, robot


class ArmDrive(enum.IntEnum):
    """How arm_step realizes the COG torque (ControllerParams.arm_momentum_drive)."""

    ARMS = 1  # the 8 arm joints, through the arms' centroidal momentum matrix
    ARMS_WAIST = 2  # the 8 arm joints and the waist pitch (torso_momentum_matrix)


@dataclasses.dataclass(frozen=True)
class Deliverable:
    """What a drive delivers to the whole body's angular momentum about its COM, per axis (x, y)
    of the COG torque and per sign, as magnitudes ((-tau_x, +tau_x), (-tau_y, +tau_y)): the
    waist pitches further forward than back, and the arms' momentum matrix is not symmetric.

    torque_nm: (2, 2) the largest held torque [N m] whose angular impulse the drive joints keep
      at >= 80 % of the commanded one for 0.1 s from the idle posture: the bound of the
      decision's COG torque (footstep.StepParams.torque_max_nm, set by ControllerParams.make).
    swing_s: (K,) swing durations [s], increasing, at which impulse_nms was measured.
    impulse_nms: (K, 2, 2) per swing duration, the largest impulse [N m s] that, commanded as a
      torque held evenly over the whole swing, the drive joints still keep at >= 80 % when the
      swing ends: what one swing can leave in the body's momentum at the landing, where it
      counts for the capture point. A joint that reaches its range stops and gives its momentum
      back, so the impulse falls about as 1 / swing_s (the joints' travel is the limit);
      controller.impulse_bounded_step interpolates it at the decided swing's duration.
    """

    torque_nm: tuple[tuple[float, float], tuple[float, float]]
    swing_s: tuple[float, ...]
    impulse_nms: tuple[tuple[tuple[float, float], tuple[float, float]], ...]

    def swing_impulse_nms(self, swing_s, dtype=jnp.float32) -> jax.Array:
        """(2, 2) impulse_nms at swing duration swing_s () [s], linear between the measured
        durations and held at the first and last outside them."""
        table = jnp.asarray(self.impulse_nms, dtype).reshape(len(self.swing_s), 4)
        grid = jnp.asarray(self.swing_s, dtype)
        at = jax.vmap(lambda column: jnp.interp(swing_s, grid, column), in_axes=1)(table)
        return at.reshape(2, 2)


# Measured standing in MuJoCo C (gaitlab.sim.drive_capacity), every servo holding the nominal
# posture, arm_step (its momentum loop on the encoders) and servo_targets driving the joints from
# idle under a held command along +-x and +-y, then rounded down to 0.5 N m (torque) or
# multiples of 0.25 N m s (impulse).  torque_nm: drive_capacity.deliverable, 0.1 s holds
# (sweeps/studies/arm-drive/deliverable.py, results/arm-drive/deliverable.json).  impulse_nms:
# drive_capacity.swing_impulse over the swing durations from 0.3 s to the longest swing the
# decision makes (max_step_time_s - double_support_s = 1.9 s)
# (sweeps/studies/arm-drive/swing_holds.py, results/arm-drive/swing-holds.json).  The arms
# alone give about 20-50 N m and under 3.5 N m s (the shoulders' 200 N m over 0.9 kg m^2 of
# joint inertia, a shoulder pitch column that changes sign within the range); the waist pitch
# (400 N m, 8.1 kg m^2 of centroidal momentum per rad/s, -0.2..0.5 rad) adds about 180-320 N m
# about y and, over a 0.6 s swing, 13 N m s forward (+y) against 5.5 back (-y: 0.2 rad of
# travel).  The paper's authors clamp at 1000 N m, which this robot's arms and waist never
# approach.
_SWING_S = (0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.4, 1.9)  # the durations of impulse_nms' rows
DELIVERABLE = {
    ArmDrive.ARMS: Deliverable(
        torque_nm=((20.5, 20.5), (48.0, 50.0)),
        swing_s=_SWING_S,
        impulse_nms=(
            ((3.25, 3.25), (1.75, 1.75)),  # 0.3 s
            ((2.25, 2.25), (1.25, 1.5)),  # 0.4 s
            ((2.25, 2.25), (2.25, 2.5)),  # 0.5 s
            ((2.0, 2.0), (0.75, 0.75)),  # 0.6 s
            ((1.25, 1.25), (0.5, 1.0)),  # 0.8 s
            ((1.0, 1.0), (0.75, 1.0)),  # 1.0 s
            ((0.75, 0.75), (0.25, 0.25)),  # 1.4 s
            ((0.5, 0.5), (0.25, 0.5)),  # 1.9 s
        ),
    ),
    ArmDrive.ARMS_WAIST: Deliverable(
        torque_nm=((44.0, 44.0), (228.0, 370.5)),
        swing_s=_SWING_S,
        impulse_nms=(
            ((3.25, 3.25), (10.25, 23.0)),  # 0.3 s
            ((2.25, 2.25), (8.0, 18.25)),  # 0.4 s
            ((1.5, 1.5), (6.5, 15.25)),  # 0.5 s
            ((2.25, 2.25), (5.5, 13.0)),  # 0.6 s
            ((1.75, 1.75), (5.0, 10.0)),  # 0.8 s
            ((1.25, 1.25), (4.0, 8.0)),  # 1.0 s
            ((1.0, 1.0), (2.75, 5.75)),  # 1.4 s
            ((0.75, 0.75), (2.0, 4.25)),  # 1.9 s
        ),
    ),
}


@struct.dataclass
class ArmState:
    """Reference state of the arm joints used for the COG torque.

    q_rad: (2, 4) arm joint reference per side, robot.ARM_JOINTS order [rad].
    qd_rad_s: (2, 4) its rate [rad/s].
    qdd_rad_s2: (2, 4) its acceleration over the last tick [rad/s^2] (servo_targets' lead).
    waist_q_rad: () waist pitch (waist_p) reference [rad]; moved only by ArmDrive.ARMS_WAIST,
      else carried unchanged (nominal: 0, upright).
    waist_qd_rad_s: () its rate [rad/s].  waist_qdd_rad_s2: () its acceleration [rad/s^2].
    angmom_target_nms: (2,) the drive joints' angular momentum (world x, y) the command asks
      for by the next tick: their measured momentum at the command's first tick plus the
      commanded impulse since [N m s] (arm_step's momentum loop).
    tracking: () bool, whether the last tick commanded a torque (angmom_target_nms holds).
    """

    q_rad: jnp.ndarray
    qd_rad_s: jnp.ndarray
    qdd_rad_s2: jnp.ndarray
    waist_q_rad: jnp.ndarray
    waist_qd_rad_s: jnp.ndarray
    waist_qdd_rad_s2: jnp.ndarray
    angmom_target_nms: jnp.ndarray
    tracking: jnp.ndarray

    @classmethod
    def nominal(cls, dtype=jnp.float32) -> ArmState:
        q = jnp.asarray(robot.NOMINAL_ARM_Q, dtype)
        zero = jnp.zeros((), dtype)
        return cls(
            q_rad=q,
            qd_rad_s=jnp.zeros_like(q),
            qdd_rad_s2=jnp.zeros_like(q),
            waist_q_rad=zero,
            waist_qd_rad_s=zero,
            waist_qdd_rad_s2=zero,
            angmom_target_nms=jnp.zeros(2, dtype),
            tracking=jnp.asarray(False),
        )


@struct.dataclass
class ArmParams:
    """Arm motion for the COG torque (arm_step).

    return_freq_hz: natural frequency of the spring pulling the arms back to the idle posture.
    damping_ratio: damping of that spring.
    limit_margin_rad: distance kept from the joint limits [rad].
    force_fraction: the share of each arm actuator's force limit (the humanoid's MJCF
      forcerange) that the reference's acceleration may ask for: |qdd_j| <= force_fraction *
      F_max_j / M_jj, M_jj the joint-space inertia (armature included) at the idle posture; the
      rest is left for gravity and the servo's tracking error.
    dls_damping_nm: damping of the least-squares solve, in N m (the rate of momentum one
      joint gives at its bound acceleration is the scale); keeps the drive bounded where the
      arms' momentum matrix is near singular (e.g. the shoulder pitch column's y component
      changes sign between 0.6 and 0.9 rad).
    momentum_gain_per_s: gain of the momentum loop [1/s]: the rate of momentum the reference is
      driven at is tau + gain (L* - L), L the drive joints' angular momentum from their encoders
      and L* the command's target (ArmState.angmom_target_nms), so that the joints' momentum,
      not only the reference's, follows the commanded impulse where the servos lag (a large
      push in single support); 0: open loop.
    """

    return_freq_hz: float = 0.8
    damping_ratio: float = 1.0
    limit_margin_rad: float = 0.1
    force_fraction: float = 0.7
    dls_damping_nm: float = 5.0
    momentum_gain_per_s: float = 20.0


def _mm(a: jnp.ndarray, b: jnp.ndarray) -> jnp.ndarray:
    """Batched matrix product as a fused multiply-sum (small matrices: XLA CPU runs each dot
    as its own call)."""
    return jnp.sum(a[..., :, :, None] * b[..., None, :, :], -2)


def _mv(a: jnp.ndarray, v: jnp.ndarray) -> jnp.ndarray:
    """Batched matrix-vector product, as _mm."""
    return jnp.sum(a * v[..., None, :], -1)


@functools.cache
def arm_tables() -> dict:
    """The arm chains of the humanoid's MJCF as NumPy constants, built once (lazily, so that
    importing gaitlab does not start JAX) from the MuJoCo model at the reference posture: pelvis
    upright at the origin, waist joints 0, legs standing as scenarios.nominal_qpos (leg_ik),
    arm joints 0.  Positions are in the pelvis frame [m].

    Keys: shoulder_m (2, 3) upper-arm body origin; upper_rot (2, 3, 3) its orientation at q = 0;
    upper_axes (2, 3, 3) its three joint axes (local); forearm_pos_m (2, 3), forearm_rot
    (2, 3, 3) the forearm body relative to the upper arm; elbow_axis (2, 3) (local);
    ipos_m (2, 2, 3), inertia (2, 2, 3, 3), mass_kg (2, 2): per side, [upper arm, forearm]
    COM (local), inertia about the COM (local) and mass; rest_moment_kgm (3,) = sum of mass *
    COM over every other body; total_mass_kg; acc_max (8,): F_max_j / M_jj [rad/s^2] of each
    arm joint (robot.ARM_JOINTS order, left then right) at the idle posture; axes (2, 4, 3)
    the four joint axes (local), axis_k, axis_k2 (2, 4, 3, 3) their cross-product matrices and
    squares (Rodrigues); moves (4, 2): whether joint k moves body b; kp, kv, damping (8,): the
    joints' servo gains [N m/rad], [N m s/rad] and joint damping [N m s/rad]; inertia_kgm2
    (8,): M_jj at the idle posture (armature included) [kg m^2].
    """
    m = robot.load_model()
    d = mujoco.MjData(m)
    bid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n)  # noqa: E731
    jid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)  # noqa: E731
    d.qpos[:] = 0.0
    d.qpos[3] = 1.0
    pelvis = np.array([0.0, 0.0, robot.NOMINAL_PELVIS_HEIGHT_M])
    for s in range(2):  # legs as scenarios.nominal_qpos, pelvis lifted to the nominal height
        ankle = np.array(
            [0.0, robot.SIDE_SIGN[s] * 0.5 * robot.NOMINAL_FOOT_SPACING_M, robot.ANKLE_HEIGHT_M]
        )
        with jax.ensure_compile_time_eval():  # may be first called while tracing
            d.qpos[robot.LEG_QPOS_ADR[s]] = np.asarray(
                kinematics.leg_ik(
                    jnp.asarray(pelvis), jnp.eye(3), jnp.asarray(ankle), jnp.eye(3), s
                )
            )
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    root = robot.ROOT_BODY_ID
    origin = d.xpos[root].copy()
    names = [(f"{p}_upper_arm", f"{p}_forearm") for p in ("l", "r")]
    out = {
        k: []
        for k in (
            "shoulder_m",
            "upper_rot",
            "upper_axes",
            "forearm_pos_m",
            "forearm_rot",
            "elbow_axis",
            "ipos_m",
            "inertia",
            "mass_kg",
        )
    }
    arm_moment = np.zeros(3)
    for s, (up, fo) in enumerate(names):
        bu, bf = bid(up), bid(fo)
        joints = robot.ARM_JOINTS[s]
        if (
            m.body_parentid[bf] != bu
            or m.body_parentid[bu] != bid(robot.TORSO_BODY)
            or m.body_jntnum[bu] != 3
            or m.body_jntnum[bf] != 1
            or [m.jnt_bodyid[jid(n)] for n in joints] != [bu, bu, bu, bf]
            or any(np.any(m.jnt_pos[jid(n)] != 0) for n in joints)
            or any(m.jnt_type[jid(n)] != mujoco.mjtJoint.mjJNT_HINGE for n in joints)
        ):
            raise ValueError("humanoid.xml: arm chain differs from the one arm_tables assumes")
        xmat = lambda b: d.xmat[b].reshape(3, 3)  # noqa: E731
        out["shoulder_m"].append(d.xpos[bu] - origin)
        out["upper_rot"].append(xmat(bu).copy())
        out["upper_axes"].append(np.stack([m.jnt_axis[jid(n)] for n in joints[:3]]))
        out["forearm_pos_m"].append(m.body_pos[bf].copy())
        rf = np.zeros(9)
        mujoco.mju_quat2Mat(rf, m.body_quat[bf])
        out["forearm_rot"].append(rf.reshape(3, 3))
        out["elbow_axis"].append(m.jnt_axis[jid(joints[3])].copy())
        ip, inert, mass = [], [], []
        for b in (bu, bf):
            ri = np.zeros(9)
            mujoco.mju_quat2Mat(ri, m.body_iquat[b])
            ri = ri.reshape(3, 3)
            ip.append(m.body_ipos[b].copy())
            inert.append(ri @ np.diag(m.body_inertia[b]) @ ri.T)
            mass.append(float(m.body_mass[b]))
            arm_moment += m.body_mass[b] * (d.xipos[b] - origin)
        out["ipos_m"].append(ip)
        out["inertia"].append(inert)
        out["mass_kg"].append(mass)
    tables = {k: np.asarray(v, np.float64) for k, v in out.items()}
    tables["axes"] = np.concatenate([tables["upper_axes"], tables["elbow_axis"][:, None]], 1)
    cross = lambda a: np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])  # noqa: E731
    tables["axis_k"] = np.array([[cross(a) for a in side] for side in tables["axes"]])
    tables["axis_k2"] = tables["axis_k"] @ tables["axis_k"]
    tables["moves"] = np.array(
        [[1.0, 1.0], [1.0, 1.0], [1.0, 1.0], [0.0, 1.0]]
    )  # joint k moves body b
    total = float(m.body_subtreemass[root])
    tables["total_mass_kg"] = total
    tables["rest_moment_kgm"] = total * (d.subtree_com[root] - origin) - arm_moment
    # Acceleration bound of each arm joint from its actuator's force limit, at the idle posture.
    arm_adr = robot.ACT_QPOS_ADR[robot.ARM_ACT_ID]
    d.qpos[arm_adr] = robot.NOMINAL_ARM_Q
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    dofs = robot.ACT_DOF_ADR[robot.ARM_ACT_ID].ravel()
    acts = robot.ARM_ACT_ID.ravel()
    fmax = np.minimum(
        np.abs(m.actuator_forcerange[acts, 0]), np.abs(m.actuator_forcerange[acts, 1])
    )
    tables["acc_max"] = fmax / full[dofs, dofs]
    tables.update(_servo(m, acts, dofs), inertia_kgm2=full[dofs, dofs].copy())
    return tables


def _servo(m, acts, dofs) -> dict:
    """kp, kv, damping of `position` actuators acts on dofs (MJCF: gain k_p, bias -k_p q -
    k_v qd); ValueError for any other actuator type."""
    kp = m.actuator_gainprm[acts, 0]
    if (
        np.any(m.actuator_biasprm[acts, 1] != -kp)
        or np.any(m.actuator_gaintype[acts] != 0)
        or np.any(m.actuator_biastype[acts] != 1)
    ):
        raise ValueError("humanoid.xml: the arm and waist actuators must be position servos")
    return dict(
        kp=np.asarray(kp, np.float64),
        kv=-np.asarray(m.actuator_biasprm[acts, 2], np.float64),
        damping=np.asarray(m.dof_damping[dofs], np.float64),
    )


def arm_momentum_matrix(q_rad: jnp.ndarray) -> jnp.ndarray:
    """Centroidal momentum matrix of the arm joints, (3, 8) [kg m^2]: the whole body's angular
    momentum about its COM, pelvis frame, per unit rate of each arm joint (robot.ARM_JOINTS
    order, left then right) with every other joint and the pelvis still.

    Closed-form kinematics of the two arm chains (arm_tables), pelvis upright, waist joints 0,
    legs at the nominal standing posture: L = sum_b I_b w_b + m_b (c_b - c) x v_b over the four
    arm bodies (the rest of the body does not move; c, the whole-body COM, moves with the arms).
    What it ignores: the actual leg posture (it moves the whole-body COM relative to the
    shoulders) and the waist joints; the pelvis orientation is not in it (arm_step rotates the
    result into the world with the measured one).  tests/test_arm_torque.py bounds the error
    against MuJoCo C.

    Args:
      q_rad: (2, 4) arm joint angles [rad].
    """
    t = arm_tables()
    dtype = q_rad.dtype
    c_ = lambda x: jnp.asarray(x, dtype)  # noqa: E731
    ax, com, inert, mass, anchor = _arm_bodies(q_rad, t, dtype)
    c = (c_(t["rest_moment_kgm"]) + jnp.sum(mass[..., None] * com, (0, 1))) / t["total_mass_kg"]
    return _arm_columns(ax, com, inert, mass, anchor, c, t, dtype)


def _arm_bodies(q_rad, t, dtype):
    """The arm chains' joint axes (2, 4, 3), body COMs (2, 2, 3), inertias about them
    (2, 2, 3, 3), masses (2, 2) and joint anchors (2, 4, 3), pelvis frame, waist joints 0."""
    c_ = lambda x: jnp.asarray(x, dtype)  # noqa: E731
    k_mat = c_(t["axis_k"])  # (2, 4, 3, 3) cross-product matrices of the joint axes
    k_sq = c_(t["axis_k2"])
    sin, cos = jnp.sin(q_rad), jnp.cos(q_rad)
    rots = (
        jnp.eye(3, dtype=dtype) + sin[..., None, None] * k_mat + (1.0 - cos)[..., None, None] * k_sq
    )  # (2, 4, 3, 3)
    axes_local = c_(t["axes"])  # (2, 4, 3)
    r0 = c_(t["upper_rot"])
    r1 = _mm(r0, rots[:, 0])
    r2 = _mm(r1, rots[:, 1])
    r_u = _mm(r2, rots[:, 2])
    r_f0 = _mm(r_u, c_(t["forearm_rot"]))
    r_f = _mm(r_f0, rots[:, 3])
    ax = jnp.stack(
        [
            _mv(r0, axes_local[:, 0]),
            _mv(r1, axes_local[:, 1]),
            _mv(r2, axes_local[:, 2]),
            _mv(r_f0, axes_local[:, 3]),
        ],
        1,
    )
    p_u = c_(t["shoulder_m"])
    p_f = p_u + _mv(r_u, c_(t["forearm_pos_m"]))
    rb = jnp.stack([r_u, r_f], 1)  # (2, 2, 3, 3)
    com = jnp.stack([p_u, p_f], 1) + _mv(rb, c_(t["ipos_m"]))  # (2, 2, 3)
    inert = _mm(_mm(rb, c_(t["inertia"])), jnp.swapaxes(rb, -1, -2))
    mass = c_(t["mass_kg"])
    anchor = jnp.stack([p_u, p_u, p_u, p_f], 1)  # (2, 4, 3)
    return ax, com, inert, mass, anchor


def _arm_columns(ax, com, inert, mass, anchor, c, t, dtype):
    """(3, 8) arm columns of the centroidal momentum matrix about the whole-body COM c."""
    # per side s, joint k, body b: I_b a_k + m_b (c_b - c) x (a_k x (c_b - anchor_k))
    spin = jnp.sum(inert[:, None] * ax[:, :, None, None, :], -1)  # (2, 4, 2, 3)
    vel = jnp.cross(ax[:, :, None, :], com[:, None, :, :] - anchor[:, :, None, :])
    orbit = mass[:, None, :, None] * jnp.cross((com - c)[:, None, :, :], vel)
    cols = jnp.sum(jnp.asarray(t["moves"], dtype)[None, :, :, None] * (spin + orbit), 2)
    # cols: (2, 4, 3)
    return cols.reshape(8, 3).T


@functools.cache
def waist_tables() -> dict:
    """The torso body (chest, neck, head) and the waist pitch joint of the humanoid's MJCF, at
    arm_tables' reference posture, pelvis frame: joint_m (3,) waist joint position; axis (3,)
    waist_p axis (waist_y = 0); mass_kg, com_m (3,), inertia (3, 3) of the torso body alone
    (about its COM); fixed_moment_kgm (3,) sum of mass * COM over the bodies that the waist does
    not move (pelvis, legs); range_rad (2,); acc_max: F_max / M_jj of waist_p [rad/s^2] at the
    idle posture (arms nominal, armature included); inertia_kgm2: that M_jj [kg m^2]; kp, kv,
    damping: its servo gains and joint damping (floats)."""
    t = arm_tables()
    m = robot.load_model()
    d = mujoco.MjData(m)
    jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "waist_p")
    jy = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "waist_y")
    bt = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, robot.TORSO_BODY)
    root = robot.ROOT_BODY_ID
    arm_mass = float(np.sum(t["mass_kg"]))
    if (
        m.jnt_bodyid[jid] != bt
        or m.jnt_bodyid[jy] != bt
        or m.body_jntnum[bt] != 2
        or np.any(m.jnt_pos[jid] != 0)
        or np.any(m.jnt_pos[jy] != 0)
        or m.body_parentid[bt] != root
        or abs(m.body_subtreemass[bt] - m.body_mass[bt] - arm_mass) > 1e-9
    ):
        raise ValueError("humanoid.xml: torso differs from the one waist_tables assumes")
    d.qpos[:] = 0.0
    d.qpos[3] = 1.0
    ri = np.zeros(9)
    mujoco.mju_quat2Mat(ri, m.body_iquat[bt])
    ri = ri.reshape(3, 3)
    # The torso's placement in the pelvis frame does not depend on the legs or the pelvis height.
    joint = m.body_pos[bt].astype(np.float64)
    com = joint + m.body_ipos[bt]
    mass = float(m.body_mass[bt])
    out = dict(
        joint_m=joint,
        axis=m.jnt_axis[jid].astype(np.float64),
        mass_kg=mass,
        com_m=com,
        inertia=ri @ np.diag(m.body_inertia[bt]) @ ri.T,
        fixed_moment_kgm=t["rest_moment_kgm"] - mass * com,
        range_rad=m.jnt_range[jid].astype(np.float64),
    )
    # acceleration bound at the idle posture
    arm_adr = robot.ACT_QPOS_ADR[robot.ARM_ACT_ID]
    d.qpos[arm_adr] = robot.NOMINAL_ARM_Q
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    dof = int(m.jnt_dofadr[jid])
    act = int(robot.WAIST_ACT_ID[1])
    fmax = min(abs(m.actuator_forcerange[act, 0]), abs(m.actuator_forcerange[act, 1]))
    out["acc_max"] = float(fmax / full[dof, dof])
    out["inertia_kgm2"] = float(full[dof, dof])
    out.update({k: float(v[0]) for k, v in _servo(m, np.array([act]), np.array([dof])).items()})
    return out


def torso_momentum_matrix(q_rad: jnp.ndarray, waist_q_rad: jnp.ndarray) -> jnp.ndarray:
    """Centroidal momentum matrix of the arm joints and the waist pitch, (3, 9) [kg m^2]: the
    whole body's angular momentum about its COM, pelvis frame, per unit rate of each arm joint
    (robot.ARM_JOINTS order, left then right; columns 0-7) and of waist_p (column 8), every
    other joint and the pelvis still, waist_y at 0.

    arm_momentum_matrix's arm chains rotated with the torso by the waist pitch about the waist
    joint; the waist column sums I_b a + m_b (c_b - c) x (a x (c_b - p_waist)) over the torso
    and the four arm bodies; the whole-body COM c moves with the arms and the waist (what it
    ignores: the leg posture, as arm_momentum_matrix).  tests/test_arm_torque.py checks it
    against MuJoCo C.

    Args:
      q_rad: (2, 4) arm joint angles [rad].
      waist_q_rad: () waist pitch [rad].
    """
    t, w = arm_tables(), waist_tables()
    dtype = q_rad.dtype
    c_ = lambda x: jnp.asarray(x, dtype)  # noqa: E731
    ax, com, inert, mass, anchor = _arm_bodies(q_rad, t, dtype)
    rw = kinematics.rot_y(jnp.asarray(waist_q_rad, dtype))
    pw = c_(w["joint_m"])
    turn = lambda p: pw + jnp.sum(rw * (p - pw)[..., None, :], -1)  # noqa: E731
    ax = jnp.sum(rw * ax[..., None, :], -1)
    com, anchor = turn(com), turn(anchor)
    inert = _mm(_mm(jnp.broadcast_to(rw, inert.shape), inert), jnp.broadcast_to(rw.T, inert.shape))
    com_t = turn(c_(w["com_m"]))
    inert_t = rw @ c_(w["inertia"]) @ rw.T
    c = (
        c_(w["fixed_moment_kgm"]) + w["mass_kg"] * com_t + jnp.sum(mass[..., None] * com, (0, 1))
    ) / t["total_mass_kg"]
    arms = _arm_columns(ax, com, inert, mass, anchor, c, t, dtype)
    a = c_(w["axis"])  # waist_p axis (y)
    col = inert_t @ a + w["mass_kg"] * jnp.cross(com_t - c, jnp.cross(a, com_t - pw))
    col = col + jnp.sum(
        jnp.sum(inert * a, -1) + mass[..., None] * jnp.cross(com - c, jnp.cross(a, com - pw)),
        (0, 1),
    )
    return jnp.concatenate([arms, col[:, None]], 1)


def _momentum_qdd(
    matrix_fn,
    q0,
    acc_max,
    range_rad,
    q,
    qd,
    tau,
    active,
    params: ArmParams,
    dt_s: float,
    base_rot,
    dtype,
):
    """Joint accelerations (n,) of a momentum drive (see arm_step) over the joints q (n,):
    matrix_fn(q) (3, n) their centroidal momentum matrix (pelvis frame), q0 (n,) the spring's
    rest posture, acc_max (n,) the force-limited accelerations, range_rad (n, 2) the ranges;
    tau (2,) the rate of momentum asked for, active () whether a torque is commanded."""
    wn = 2.0 * np.pi * params.return_freq_hz
    spring = -wn * wn * (q - jnp.asarray(q0, dtype)) - 2.0 * params.damping_ratio * wn * qd
    # The joints' momentum matrix (world x, y) and the rate at zero acceleration, dA/dt qd.
    a_loc, da_loc = jax.jvp(matrix_fn, (q,), (qd,))
    rot = jnp.asarray(base_rot, dtype)[:2]
    a_mat = jnp.sum(rot[:, :, None] * a_loc[None], 1)  # (2, n)
    bias = jnp.sum(rot * jnp.sum(da_loc * qd, 1)[None], 1)  # (2,): R dA/dt qd
    acc = params.force_fraction * jnp.asarray(acc_max, dtype)
    lo = jnp.asarray(range_rad[:, 0], dtype) + params.limit_margin_rad
    hi = jnp.asarray(range_rad[:, 1], dtype) - params.limit_margin_rad
    return _dls_braked(a_mat, bias, tau, active, acc, lo, hi, spring, q, qd, params, dt_s, dtype)


def drive_solve(a_mat, bias, tau, active, acc, free, base, lam2):
    """Acceleration (n,) over the free joints (n,) that makes A (base + drive) + bias = tau,
    damped least squares (lam2, the damping squared) in the joints' bound-normalized
    accelerations, scaled down (direction kept) so that no joint exceeds its bound acc (n,);
    also the unscaled drive (n,) and each joint's largest share of it (n,), whose minimum is the
    scale (the study sweeps/studies/arm-drive/stepping_trace.py reads them)."""
    dtype = a_mat.dtype
    w = acc * free
    an = a_mat * w[None, :]
    b = jnp.where(active, tau - bias - jnp.sum(a_mat * base, 1), 0.0)
    g = jnp.sum(an[:, None, :] * an[None, :, :], -1) + lam2 * jnp.eye(2, dtype=dtype)
    det = g[0, 0] * g[1, 1] - g[0, 1] * g[1, 0]
    y = jnp.stack([g[1, 1] * b[0] - g[0, 1] * b[1], g[0, 0] * b[1] - g[1, 0] * b[0]]) / det
    drive = w * jnp.sum(an * y[:, None], 0)
    # The largest share of the drive that keeps |base + share drive| <= acc on every joint
    # (base, the clipped spring or a brake, is within the bounds): a spring that opposes
    # the drive leaves it acc + |base|.
    room = jnp.where(drive > 0, acc - base, acc + base)
    ratio = jnp.where(jnp.abs(drive) > 0, room / jnp.maximum(jnp.abs(drive), 1e-12), jnp.inf)
    return base + jnp.minimum(jnp.min(ratio), 1.0) * drive, drive, ratio


def braking_overrun(qdd, q, qd, acc, lo, hi, spring, dt_s):
    """Which joints (n,) bool would pass their braking distance to a limit of [lo, hi] after one
    tick at qdd, and the acceleration (n,) that brakes each to stop at it (or follows the
    spring, where that pulls away harder)."""
    qd1 = qd + dt_s * qdd
    q1 = q + dt_s * qd1
    up = qd1 > 0.0
    room_next = jnp.where(up, hi - q1, q1 - lo)
    over = qd1 * qd1 >= 2.0 * acc * jnp.maximum(room_next, 0.0)
    dist = jnp.maximum(jnp.where(up, hi - q, q - lo), 1e-4)
    speed = jnp.maximum(jnp.where(up, qd, -qd), 0.0)
    brake = jnp.minimum(speed * speed / (2.0 * dist), acc)
    braked = jnp.where(up, jnp.minimum(spring, -brake), jnp.maximum(spring, brake))
    return over, braked


def _dls_braked(
    a_mat, bias, tau, active, acc, lo, hi, spring, q, qd, params: ArmParams, dt_s, dtype
):
    """Accelerations (n,) of the joints q (n,) whose momentum matrix (world x, y rows) is a_mat
    (2, n): damped least squares for a_mat qdd + bias = tau around the spring's accelerations,
    within the bounds acc and the ranges [lo, hi] (see arm_step)."""
    n = q.shape[0]
    lam2 = jnp.asarray(params.dls_damping_nm, dtype) ** 2

    def solve(free, base):
        return drive_solve(a_mat, bias, tau, active, acc, free, base, lam2)[0]

    # Joints that would pass their braking distance to a limit are braked to stop at it (or
    # follow the spring, where that pulls away harder) and left out of the drive; the drive is
    # solved again over the others (which may block more joints: three solves, then any joint
    # still overrunning is braked without a new solve).
    def overrun(qdd):
        return braking_overrun(qdd, q, qd, acc, lo, hi, spring, dt_s)

    # The spring within the bounds too (a fast joint's damping term can ask for more than its
    # actuator gives), so that every acceleration below stays within them.
    spring = jnp.clip(spring, -acc, acc)
    blocked = jnp.zeros(n, bool)
    base = spring
    qdd = solve(jnp.ones(n, dtype), base)
    for _ in range(2):
        over, braked = overrun(qdd)
        base = jnp.where(over & ~blocked, braked, base)
        blocked = blocked | over
        qdd = solve(jnp.where(blocked, 0.0, 1.0).astype(dtype), base)
    over, braked = overrun(qdd)
    return jnp.where(over & ~blocked, braked, qdd)


def _integrate(q, qd, qdd, lo, hi, dt_s):
    """One semi-implicit Euler tick of a reference within [lo, hi]: (q, qd, qdd) next, the
    rate and the acceleration zeroed where the range clips the position."""
    qd1 = qd + dt_s * qdd
    q1 = q + dt_s * qd1
    q1c = jnp.clip(q1, lo, hi)
    clipped = q1c != q1
    return q1c, jnp.where(clipped, 0.0, qd1), jnp.where(clipped, 0.0, qdd)


def arm_step(
    state: ArmState,
    cog_torque_nm: jnp.ndarray,
    params: ArmParams,
    dt_s: float,
    drive: ArmDrive = ArmDrive.ARMS,
    base_rot=None,
    measured=None,
) -> ArmState:
    """Advance the arm (and waist) reference by one tick so that it produces a torque about the
    COG: a rate of change of the whole body's angular momentum about its COM (Eq. 35).

    ArmDrive.ARMS: the reference's accelerations qdd (all 8 arm joints) make the arms'
    centroidal angular momentum change at rate tau, world x and y:
    R A(q) qdd + R dA/dt(q, qd) qd = tau, A = arm_momentum_matrix, R = base_rot (rows x, y) --
    the paper's "whole-body IK with constraints on angular momentum" (Sec. V-A(2), Eq. 35)
    for the arms.  Solved by damped least squares (ArmParams.dls_damping_nm) weighted by each
    joint's acceleration bound (ArmParams.force_fraction of its actuator's force limit over its
    joint-space inertia), with the spring's acceleration (back to the idle posture) as the base
    that the solve compensates; joints that would overrun their range are braked to stop at
    its limit and left out; the drive is scaled down uniformly where a bound would be
    exceeded, so the rate keeps the commanded direction.  With tau = 0 it is the spring alone.
    The waist reference is carried unchanged (the controller holds the waist upright).

    ArmDrive.ARMS_WAIST: the same solve over 9 joints, the 8 arm joints and the waist pitch
    (torso_momentum_matrix: the torso and arms pitched about the waist joint, the whole-body
    COM moving with them), the waist's acceleration bound force_fraction * 400 N m over its
    joint-space inertia (waist_tables), its range (-0.3..0.6 rad) less the margin, and a
    spring to upright (0) with the arms' frequency and damping; the reference is
    state.waist_q_rad (controller.tick commands it to waist_p; waist_y stays 0).

    The reference's accelerations are kept in the state (qdd_rad_s2, waist_qdd_rad_s2) for
    servo_targets, which turns the reference into position-servo targets that lead it.

    With `measured` (the drive joints' encoders) the rate solved for is not tau but
    tau + ArmParams.momentum_gain_per_s (L* - L): L the drive joints' momentum R A(q) qd at the
    measured angles and rates, L* their momentum at the command's first tick plus the commanded
    impulse since (ArmState.angmom_target_nms); the position servos lag the reference when the
    body under them accelerates (single support under a push), and the loop makes the joints'
    momentum follow the commanded impulse rather than the reference's.

    Args:
      state: current arm reference.
      cog_torque_nm: (2,) commanded torque about the COG, (tau_x, tau_y) [N m]: the rate of
        centroidal angular momentum (core/footstep.py's sign convention).
      params: arm parameters.
      dt_s: control period [s].
      drive: an ArmDrive (static: it picks the solve at trace time).
      base_rot: (3, 3) orientation of the pelvis (world from pelvis); None: upright.
      measured: (angles (9,) [rad], rates (9,) [rad/s]) of robot.DRIVE_JOINTS from the
        encoders; None: open loop (the reference's momentum follows tau).
    Returns:
      The next ArmState; references stay within the joint limits minus a margin and the rate is
      zeroed where a limit is reached.
    """
    drive = ArmDrive(drive)
    dtype = state.q_rad.dtype
    tau = jnp.asarray(cog_torque_nm, dtype)
    active = jnp.any(tau != 0.0)
    rot = jnp.eye(3, dtype=dtype) if base_rot is None else base_rot
    t = arm_tables()
    arm_q, arm_qd = state.q_rad.reshape(8), state.qd_rad_s.reshape(8)
    arm_range = robot.ARM_RANGE.reshape(8, 2)
    if drive == ArmDrive.ARMS:
        n = 8
        matrix_fn = lambda x: arm_momentum_matrix(x.reshape(2, 4))  # noqa: E731
        q0, acc_max, ranges = robot.NOMINAL_ARM_Q.ravel(), t["acc_max"], arm_range
        q_ref, qd_ref = arm_q, arm_qd
    else:
        w = waist_tables()
        n = 9
        matrix_fn = lambda x: torso_momentum_matrix(x[:8].reshape(2, 4), x[8])  # noqa: E731
        q0, acc_max, ranges = (
            np.r_[robot.NOMINAL_ARM_Q.ravel(), 0.0],
            np.r_[t["acc_max"], w["acc_max"]],
            np.concatenate([arm_range, w["range_rad"][None]]),
        )
        q_ref = jnp.concatenate([arm_q, jnp.reshape(state.waist_q_rad, (1,))])
        qd_ref = jnp.concatenate([arm_qd, jnp.reshape(state.waist_qd_rad_s, (1,))])
    rate = tau
    target = state.angmom_target_nms
    if measured is not None:
        # The momentum loop: the drive joints' momentum from the encoders, world x and y.
        q_meas, qd_meas = (jnp.asarray(x, dtype)[:n] for x in measured)
        angmom = jnp.sum(rot[:2] * _mv(matrix_fn(q_meas), qd_meas)[None], 1)
        target = jnp.where(state.tracking, state.angmom_target_nms, angmom)
        rate = jnp.where(active, tau + params.momentum_gain_per_s * (target - angmom), 0.0)
    out_all = _momentum_qdd(
        matrix_fn, q0, acc_max, ranges, q_ref, qd_ref, rate, active, params, dt_s, rot, dtype
    )
    qdd = out_all[:8]
    looped = state.replace(
        angmom_target_nms=jnp.where(active, target + dt_s * tau, 0.0).astype(dtype),
        tracking=active,
    )
    m = params.limit_margin_rad
    q, qd, qdd = _integrate(
        arm_q,
        arm_qd,
        qdd,
        jnp.asarray(arm_range[:, 0], dtype) + m,
        jnp.asarray(arm_range[:, 1], dtype) - m,
        dt_s,
    )
    out = looped.replace(
        q_rad=q.reshape(2, 4), qd_rad_s=qd.reshape(2, 4), qdd_rad_s2=qdd.reshape(2, 4)
    )
    if drive == ArmDrive.ARMS:
        return out
    wr = waist_tables()["range_rad"]
    wq, wqd, wqdd = _integrate(
        state.waist_q_rad, state.waist_qd_rad_s, out_all[8], wr[0] + m, wr[1] - m, dt_s
    )
    return out.replace(waist_q_rad=wq, waist_qd_rad_s=wqd, waist_qdd_rad_s2=wqdd)


def servo_targets(state: ArmState) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Position-servo targets that make the arm and waist joints follow the reference
    (arm_step's): q + (M_jj qdd + (k_v + b) qd) / k_p per joint, with the servo's gains k_p,
    k_v (the humanoid's MJCF `position` actuators: force = k_p (target - q) - k_v qd), the
    joint's damping b and its joint-space inertia M_jj at the idle posture (arm_tables,
    waist_tables).

    A position servo driven with the reference itself lags it by (k_v + b) qd / k_p (27 ms at
    the shoulders) and gives up the force the acceleration needs; the arms' momentum then
    follows the drive's command late and short.  With the lead the servo's force is, where it
    tracks, M_jj qdd + gravity: tests/test_arm_torque.py measures the realized rate in MuJoCo C.

    Returns (arm targets (2, 4), waist pitch target ()) [rad], before the actuators' ctrlrange.
    """
    t, w = arm_tables(), waist_tables()
    dtype = state.q_rad.dtype
    c_ = lambda x: jnp.asarray(x, dtype).reshape(2, 4)  # noqa: E731
    arm = state.q_rad + (
        c_(t["inertia_kgm2"]) * state.qdd_rad_s2 + c_(t["kv"] + t["damping"]) * state.qd_rad_s
    ) / c_(t["kp"])
    waist = (
        state.waist_q_rad
        + (
            w["inertia_kgm2"] * state.waist_qdd_rad_s2
            + (w["kv"] + w["damping"]) * state.waist_qd_rad_s
        )
        / w["kp"]
    )
    return arm, waist
