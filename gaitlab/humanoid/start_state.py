"""The robot's start: the nominal standing posture (legs by IK), a seeded small perturbation of
it, and its height settled so that the soles touch the ground."""

from __future__ import annotations

import functools

import jax.numpy as jnp
import mujoco
import numpy as np

from gaitlab.humanoid import kinematics, robot

# Initial perturbation, uniform per seed.
PERTURB_COM_VEL_MPS = 0.05  # root linear velocity, x and y
PERTURB_JOINT_RAD = 0.01  # each joint angle


def nominal_qpos(pelvis_height_m: float = robot.NOMINAL_PELVIS_HEIGHT_M) -> np.ndarray:
    """(NQ,) standing posture: pelvis pelvis_height_m [m] above the soles (default: nominal),
    feet flat, ankles 0.18 m apart."""
    return _nominal_qpos(float(pelvis_height_m)).copy()


@functools.lru_cache(maxsize=16)
def _nominal_qpos(pelvis_height_m: float) -> np.ndarray:
    """nominal_qpos, computed once per height (its two leg IKs dominate a sweep's host set-up);
    read-only: callers get a copy."""
    qpos = np.zeros(robot.NQ)
    pelvis = np.array([0.0, 0.0, pelvis_height_m])
    qpos[0:3] = pelvis
    qpos[3] = 1.0
    eye = np.eye(3)
    for s in range(2):
        ankle = np.array(
            [0.0, robot.SIDE_SIGN[s] * 0.5 * robot.NOMINAL_FOOT_SPACING_M, robot.ANKLE_HEIGHT_M]
        )
        q = kinematics.leg_ik(
            jnp.asarray(pelvis), jnp.asarray(eye), jnp.asarray(ankle), jnp.asarray(eye), s
        )
        qpos[robot.LEG_QPOS_ADR[s]] = np.asarray(q)
    arm_adr = robot.ACT_QPOS_ADR[robot.ARM_ACT_ID]
    qpos[arm_adr] = robot.NOMINAL_ARM_Q
    qpos.flags.writeable = False
    return qpos


def initial_state(
    seed: int, pelvis_height_m: float = robot.NOMINAL_PELVIS_HEIGHT_M
) -> tuple[np.ndarray, np.ndarray]:
    """(qpos, qvel) of the nominal posture (nominal_qpos(pelvis_height_m)) with a small random
    perturbation for a seed.

    Seed 0 is unperturbed; other seeds draw the root's horizontal velocity uniformly within
    +-PERTURB_COM_VEL_MPS and each actuated joint within +-PERTURB_JOINT_RAD.
    """
    qpos, qvel = nominal_qpos(pelvis_height_m), np.zeros(robot.NV)
    if seed:
        rng = np.random.default_rng(seed)
        qvel[0:2] = rng.uniform(-PERTURB_COM_VEL_MPS, PERTURB_COM_VEL_MPS, 2)
        qpos[robot.ACT_QPOS_ADR] += rng.uniform(-PERTURB_JOINT_RAD, PERTURB_JOINT_RAD, robot.NU)
    return qpos, qvel


def settle_height(
    model: mujoco.MjModel, qpos: np.ndarray, data: mujoco.MjData | None = None
) -> np.ndarray:
    """qpos shifted vertically so the lowest sole-contact sphere just touches z = 0.
    data: a scratch MjData of model to reuse (allocating one costs more than the kinematics)."""
    d = mujoco.MjData(model) if data is None else data
    d.qpos[:] = qpos
    mujoco.mj_kinematics(model, d)
    ids = [
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n)
        for side in robot.SOLE_CONTACT_GEOMS
        for n in side
    ]
    lowest = min(d.geom_xpos[i][2] - robot.SOLE_CONTACT_RADIUS_M for i in ids)
    out = qpos.copy()
    out[2] -= lowest
    return out
