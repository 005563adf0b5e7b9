"""Analytic leg IK against MuJoCo's forward kinematics; jit and vmap equal the plain call."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from gaitlab import robot, wholebody


def _random_configs(n, seed=0):
    rng = np.random.default_rng(seed)
    m = robot.load_model()
    d = mujoco.MjData(m)
    out = []
    for _ in range(n):
        d.qpos[:] = 0.0
        d.qpos[0:3] = rng.uniform(-0.2, 0.2, 3)
        d.qpos[3:7] = Rotation.from_euler("xyz", rng.uniform(-0.3, 0.3, 3)).as_quat(scalar_first=True)
        for s in range(2):
            d.qpos[robot.LEG_QPOS_ADR[s]] = [rng.uniform(-0.4, 0.4), rng.uniform(-0.3, 0.3), rng.uniform(-1.2, 0.4),
                                             rng.uniform(0.2, 2.0), rng.uniform(-0.8, 0.6), rng.uniform(-0.4, 0.4)]
        mujoco.mj_kinematics(m, d)
        for s in range(2):
            b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, robot.FOOT_BODIES[s])
            out.append((d.xpos[1].copy(), d.xmat[1].reshape(3, 3).copy(), d.xpos[b].copy(),
                        d.xmat[b].reshape(3, 3).copy(), s, d.qpos[robot.LEG_QPOS_ADR[s]].copy()))
    return out


def test_ik_inverts_mujoco_forward_kinematics():
    with jax.enable_x64(True):
        for pelvis, prot, ankle, frot, side, q in _random_configs(100):
            qi = wholebody.leg_ik(jnp.asarray(pelvis), jnp.asarray(prot), jnp.asarray(ankle), jnp.asarray(frot), side)
            np.testing.assert_allclose(np.asarray(qi), q, atol=1e-9)


def test_ik_jit_vmap_equal_plain_call_float32():
    cfg = [c for c in _random_configs(16, seed=1) if c[4] == 0]
    args = [jnp.asarray(np.stack([c[i] for c in cfg]), jnp.float32) for i in range(4)]
    plain = np.stack([np.asarray(wholebody.leg_ik(*(a[k] for a in args), 0)) for k in range(len(cfg))])
    batched = jax.jit(jax.vmap(lambda a, b, c, d: wholebody.leg_ik(a, b, c, d, 0)))(*args)
    np.testing.assert_allclose(np.asarray(batched), plain, atol=2e-5)
    np.testing.assert_allclose(plain, np.stack([c[5] for c in cfg]), atol=2e-3)


def test_unreachable_target_gives_straight_knee_not_nan():
    eye = jnp.eye(3)
    q = wholebody.leg_ik(jnp.array([0.0, 0.0, 2.0]), eye, jnp.array([0.0, 0.09, 0.0]), eye, 0)
    assert np.all(np.isfinite(np.asarray(q)))
    assert float(q[3]) < 0.1


def test_arm_step_stays_within_limits_and_drives_in_torque_direction():
    st = wholebody.ArmState.nominal()
    p = wholebody.ArmParams()
    for _ in range(2000):
        st = wholebody.arm_step(st, jnp.array([0.0, 1000.0]), p, 0.002)
        assert np.all(np.asarray(st.q_rad) <= robot.ARM_RANGE[..., 1] - p.limit_margin_rad + 1e-6)
        assert np.all(np.asarray(st.q_rad) >= robot.ARM_RANGE[..., 0] + p.limit_margin_rad - 1e-6)
    # A positive torque about y swings both shoulder pitch joints positive.
    assert np.all(np.asarray(st.q_rad[:, 0]) > robot.NOMINAL_ARM_Q[:, 0])
