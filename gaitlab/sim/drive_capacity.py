"""What an arm drive can deliver, measured in MuJoCo C: the humanoid standing on a flat floor,
every servo holding the nominal posture, the drive (humanoid.arm_drive.arm_step and its
servo_targets) given a held COG torque from the idle posture; the part of the whole body's
angular momentum about its COM that the drive joints' velocities carry (the arm joints and the
waist pitch, every other velocity zeroed: what the drive itself puts into motion).

`held_command` runs one such command; `deliverable` finds, per axis and sign, the largest held
torque whose drive impulse stays at or above a share (80 %) of the commanded impulse for a hold
time (0.1 s): the torque bound of arm_drive.DELIVERABLE (sweeps/studies/arm-drive/deliverable.py
writes it). `swing_impulse` finds the largest impulse that, spread evenly over a whole swing,
the drive joints still hold at that share when the swing ends, the impulse that counts for the
capture point at the landing: arm_drive.DELIVERABLE's one-swing impulse
(sweeps/studies/arm-drive/swing_holds.py writes it)."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from gaitlab.humanoid import arm_drive, robot, start_state

SETTLE_S = 0.2  # standing still before the command
SHARE = 0.8  # the share of the commanded impulse the drive must keep
HOLD_S = 0.1  # how long it must keep it, for the torque bound
RUN_S = 0.6  # the longest held command


@functools.cache
def _model() -> mujoco.MjModel:
    """The humanoid on an infinite floor (as scenarios.flat.flat_model)."""
    spec = mujoco.MjSpec.from_file(str(robot.MJCF_PATH))
    spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0, 0, 0.05],
        contype=robot.GROUND_CONTYPE,
        conaffinity=robot.GROUND_CONAFFINITY,
    )
    return spec.compile()


@functools.cache
def _step(drive: arm_drive.ArmDrive):
    """jit(state, torque, sensordata -> (arm targets, waist target, next state)) of one tick,
    the drive's momentum loop reading the encoders from sensordata (as controller.tick)."""
    params = arm_drive.ArmParams()

    def step(state, torque, sensordata):
        q, qd = (sensordata[slice(*robot.SENSOR_SLICES[k])] for k in ("drive_q", "drive_qd"))
        state = arm_drive.arm_step(
            state, torque, params, robot.TIMESTEP_S, drive=drive, measured=(q, qd)
        )
        return arm_drive.servo_targets(state) + (state,)

    return jax.jit(step)


def held_command(drive: arm_drive.ArmDrive, torque_nm, duration_s: float = RUN_S) -> np.ndarray:
    """The drive joints' angular momentum about the COM, projected on the command's direction,
    every tick of a held command torque_nm (2,) [N m] (tau_x, tau_y) from the idle posture:
    (ticks,) [N m s], 0 at the command's start, one value per 2 ms tick after it."""
    drive = arm_drive.ArmDrive(drive)
    m = _model()
    d = mujoco.MjData(m)
    qpos = start_state.settle_height(m, start_state.nominal_qpos())
    d.qpos[:] = qpos
    ctrl0 = qpos[robot.ACT_QPOS_ADR].copy()
    dofs = np.array(
        [
            m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]
            for n in robot.DRIVE_JOINTS
        ]
    )
    torque = np.asarray(torque_nm, np.float64)
    unit = torque / np.linalg.norm(torque)
    state = arm_drive.ArmState.nominal()
    step = _step(drive)
    waist = int(robot.WAIST_ACT_ID[1])
    n_settle = int(round(SETTLE_S / robot.TIMESTEP_S))
    out = []
    for k in range(n_settle + int(round(duration_s / robot.TIMESTEP_S)) + 1):
        command = torque if k >= n_settle else np.zeros(2)
        arm, waist_q, state = step(
            state, jnp.asarray(command, jnp.float32), jnp.asarray(d.sensordata, jnp.float32)
        )
        ctrl = ctrl0.copy()
        ctrl[robot.ARM_ACT_ID.ravel()] = np.asarray(arm).ravel()
        if drive == arm_drive.ArmDrive.ARMS_WAIST:
            ctrl[waist] = float(waist_q)
        d.ctrl[:] = np.clip(ctrl, m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1])
        if k >= n_settle:
            qvel = d.qvel.copy()
            mujoco.mj_forward(m, d)
            d.qvel[:] = 0.0
            d.qvel[dofs] = qvel[dofs]
            mujoco.mj_comVel(m, d)
            mujoco.mj_subtreeVel(m, d)
            out.append(d.subtree_angmom[robot.ROOT_BODY_ID][:2] @ unit)
            d.qvel[:] = qvel
        mujoco.mj_step(m, d)
    out = np.asarray(out)
    return out - out[0]


def kept_s(
    drive: arm_drive.ArmDrive, torque_nm, share: float = SHARE, duration_s: float = RUN_S
) -> float:
    """How long [s] a held torque_nm's drive impulse stays at or above `share` of the
    commanded impulse |torque_nm| t (from 10 ms on: the first ticks are the servos' delay)."""
    impulse = held_command(drive, torque_nm, duration_s)
    t = robot.TIMESTEP_S * np.arange(len(impulse))
    below = np.flatnonzero((impulse < share * np.linalg.norm(torque_nm) * t) & (t >= 0.01))
    return float(t[below[0]]) if len(below) else float(t[-1])


def deliverable(
    drive: arm_drive.ArmDrive,
    direction,
    hold_s: float = HOLD_S,
    share: float = SHARE,
    hi_nm: float = 1000.0,
    tol_nm: float = 2.5,
) -> dict:
    """For a unit direction (2,): torque_nm, the largest held torque the drive keeps at `share`
    for hold_s, and every smaller one from half of it on (bisection to tol_nm, then a scan in
    steps of tol_nm / 2 up from half the bisection's bound, which stops at the first torque
    that falls short: the loop's share is not monotonic in the torque near the bound);
    impulse_nms, the largest commanded impulse |tau| t it keeps at that share, over held
    torques from half to four times that bound."""
    direction = np.asarray(direction, np.float64)
    lo, hi = 0.0, hi_nm
    while hi - lo > tol_nm:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if kept_s(drive, mid * direction, share) >= hold_s else (lo, mid)
    bound = 0.0
    for torque in np.arange(0.5 * lo, lo + 1e-9, 0.5 * tol_nm):
        if kept_s(drive, torque * direction, share, duration_s=hold_s + 0.02) < hold_s:
            break
        bound = float(torque)
    lo = bound
    impulse = max(
        f * lo * kept_s(drive, f * lo * direction, share) for f in (0.5, 0.75, 1.0, 1.5, 2.0, 4.0)
    )
    return dict(torque_nm=lo, impulse_nms=impulse)


def swing_impulse(
    drive: arm_drive.ArmDrive,
    direction,
    swing_s: float,
    share: float = SHARE,
    coarse_nms: float = 1.0,
    fine_nms: float = 0.25,
    hi_nms: float = 60.0,
) -> float:
    """The largest commanded impulse J [N m s] (a multiple of fine_nms) such that J and every
    smaller multiple of coarse_nms, and every multiple of fine_nms between the last such one
    and J, commanded as the torque J / swing_s held along the unit direction (2,) for swing_s
    [s], leave the drive joints' impulse at the end of the hold at >= share x J. 0 if no such
    J: a scan up from below that stops at the first shortfall, since the end share is not
    monotonic in J (a joint that reaches its range gives its momentum back)."""
    direction = np.asarray(direction, np.float64)

    def keeps(impulse_nms: float) -> bool:
        held = held_command(drive, impulse_nms / swing_s * direction, swing_s)
        return bool(held[-1] >= share * impulse_nms)

    best = 0.0
    for impulse in np.arange(coarse_nms, hi_nms + 1e-9, coarse_nms):
        if not keeps(float(impulse)):
            break
        best = float(impulse)
    for impulse in np.arange(best + fine_nms, best + coarse_nms - 1e-9, fine_nms):
        if not keeps(float(impulse)):
            break
        best = float(impulse)
    return best
