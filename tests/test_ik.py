"""Analytic leg IK against MuJoCo's forward kinematics; jit and vmap equal the plain call."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from gaitlab import terrain
from gaitlab.core import polygon
from gaitlab.humanoid import arm_drive, gait, kinematics, robot
from gaitlab.humanoid.footholds import Footholds, landing_pose


def _random_configs(n, seed=0):
    rng = np.random.default_rng(seed)
    m = robot.load_model()
    d = mujoco.MjData(m)
    out = []
    for _ in range(n):
        d.qpos[:] = 0.0
        d.qpos[0:3] = rng.uniform(-0.2, 0.2, 3)
        d.qpos[3:7] = Rotation.from_euler("xyz", rng.uniform(-0.3, 0.3, 3)).as_quat(
            scalar_first=True
        )
        for s in range(2):
            d.qpos[robot.LEG_QPOS_ADR[s]] = [
                rng.uniform(-0.4, 0.4),
                rng.uniform(-0.3, 0.3),
                rng.uniform(-1.2, 0.4),
                rng.uniform(0.2, 2.0),
                rng.uniform(-0.8, 0.6),
                rng.uniform(-0.4, 0.4),
            ]
        mujoco.mj_kinematics(m, d)
        for s in range(2):
            b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, robot.FOOT_BODIES[s])
            out.append(
                (
                    d.xpos[1].copy(),
                    d.xmat[1].reshape(3, 3).copy(),
                    d.xpos[b].copy(),
                    d.xmat[b].reshape(3, 3).copy(),
                    s,
                    d.qpos[robot.LEG_QPOS_ADR[s]].copy(),
                )
            )
    return out


@pytest.mark.slow
def test_ik_inverts_mujoco_forward_kinematics():
    with jax.enable_x64(True):
        for pelvis, prot, ankle, frot, side, q in _random_configs(100):
            qi = kinematics.leg_ik(
                jnp.asarray(pelvis), jnp.asarray(prot), jnp.asarray(ankle), jnp.asarray(frot), side
            )
            np.testing.assert_allclose(np.asarray(qi), q, atol=1e-9)


@pytest.mark.slow
def test_ik_jit_vmap_equal_plain_call_float32():
    cfg = [c for c in _random_configs(16, seed=1) if c[4] == 0]
    args = [jnp.asarray(np.stack([c[i] for c in cfg]), jnp.float32) for i in range(4)]
    plain = np.stack(
        [np.asarray(kinematics.leg_ik(*(a[k] for a in args), 0)) for k in range(len(cfg))]
    )
    batched = jax.jit(jax.vmap(lambda a, b, c, d: kinematics.leg_ik(a, b, c, d, 0)))(*args)
    np.testing.assert_allclose(np.asarray(batched), plain, atol=2e-5)
    np.testing.assert_allclose(plain, np.stack([c[5] for c in cfg]), atol=2e-3)


def test_unreachable_target_gives_straight_knee_not_nan():
    eye = jnp.eye(3)
    q = kinematics.leg_ik(jnp.array([0.0, 0.0, 2.0]), eye, jnp.array([0.0, 0.09, 0.0]), eye, 0)
    assert np.all(np.isfinite(np.asarray(q)))
    assert float(q[3]) < 0.1


@pytest.mark.slow
def test_arm_step_stays_within_limits_and_drives_in_torque_direction():
    p = arm_drive.ArmParams()

    def tick(st, _):
        st = arm_drive.arm_step(st, jnp.array([0.0, 1000.0]), p, 0.002)
        return st, st

    # 2000 ticks in one jitted scan (as the controller runs it), every tick's state kept.
    _, states = jax.jit(lambda st: jax.lax.scan(tick, st, None, length=2000))(
        arm_drive.ArmState.nominal()
    )
    q = np.asarray(states.q_rad)  # (2000, 2, 4)
    assert np.all(q <= robot.ARM_RANGE[..., 1] - p.limit_margin_rad + 1e-6)
    assert np.all(q >= robot.ARM_RANGE[..., 0] + p.limit_margin_rad - 1e-6)
    # tick 24, 0.05 s in, before a joint reaches its range: the arms' momentum about y
    k = 24
    momentum = np.asarray(arm_drive.arm_momentum_matrix(states.q_rad[k])) @ np.asarray(
        states.qd_rad_s[k]
    ).reshape(-1)
    assert momentum[1] > 0 and abs(momentum[0]) < 0.1 * momentum[1]


def _tilted_region(rpy_rad, top_z_m, dtype=np.float64):
    """Footholds of one 0.4 m square region centred at (0.3, -0.1) on a plane tilted by rpy."""
    normal = terrain.rotation_matrix(np.asarray(rpy_rad))[:, 2]
    sq = polygon.rectangle(0.1, 0.5, -0.3, 0.1, n_max=8, dtype=dtype)
    return Footholds(
        regions=polygon.stack([sq], m_max=1, n_max=8, dtype=dtype),
        top_z_m=np.asarray([top_z_m], dtype),
        normal=normal[None].astype(dtype),
    )


@pytest.mark.slow
@given(
    roll=st.floats(-0.18, 0.18),
    pitch=st.floats(-0.18, 0.18),
    yaw=st.floats(-np.pi, np.pi),
    top_z=st.floats(-0.1, 0.3),
    dx=st.floats(-0.15, 0.15),
    dy=st.floats(-0.15, 0.15),
    side=st.integers(0, 1),
)
@settings(max_examples=40)
def test_landing_pose_through_ik_and_mujoco_fk_lays_the_sole_on_the_stone(
    roll, pitch, yaw, top_z, dx, dy, side
):
    """Stone tilted up to ~10 deg: the commanded foot, through leg_ik and MuJoCo's FK, has the
    stone's normal as sole normal, zero yaw, and its sole centre on the stone plane at the
    decided horizontal point."""
    m = robot.load_model()
    d = mujoco.MjData(m)
    with jax.enable_x64(True):
        fh = _tilted_region([roll, pitch, yaw], top_z)
        sole_xy = np.array([0.3 + dx, -0.1 + dy])
        ankle, tilt = landing_pose(fh, 0, jnp.asarray(sole_xy))
        foot_rot = gait.foot_rotation(tilt)
        d.qpos[:] = 0.0
        d.qpos[0:3] = np.asarray(ankle) + [0.0, 0.0, 0.78] - robot.HIP_OFFSET_M[side]
        d.qpos[3] = 1.0
        mujoco.mj_kinematics(m, d)
        pelvis, pelvis_rot = jnp.asarray(d.xpos[1]), jnp.asarray(d.xmat[1].reshape(3, 3))
        q = kinematics.leg_ik(pelvis, pelvis_rot, ankle, foot_rot, side)
    d.qpos[robot.LEG_QPOS_ADR[side]] = np.asarray(q)
    mujoco.mj_kinematics(m, d)
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, robot.FOOT_BODIES[side])
    rot, pos = d.xmat[b].reshape(3, 3), d.xpos[b]
    normal = np.asarray(fh.normal[0])
    np.testing.assert_allclose(rot[:, 2], normal, atol=1e-6)
    assert abs(rot[1, 0]) < 1e-9  # zero yaw: the foot's x axis stays in the world x-z plane
    np.testing.assert_allclose(pos, np.asarray(ankle), atol=1e-6)
    sole = pos + rot @ [robot.SOLE_CENTER_M[0], robot.SOLE_CENTER_M[1], -robot.ANKLE_HEIGHT_M]
    np.testing.assert_allclose(sole[:2], sole_xy, atol=1e-6)
    assert abs(normal @ (sole - [0.3, -0.1, top_z])) < 1e-6  # on the plane through the centroid
    assert abs(normal @ (pos - sole) - robot.ANKLE_HEIGHT_M) < 1e-6  # ankle height along the normal
