"""arm_momentum_matrix vs MuJoCo C (subtree_angmom of the root per unit arm joint rate)."""
import numpy as np, mujoco, jax, jax.numpy as jnp, time
from gaitlab import robot, scenarios, wholebody
m = robot.load_model(); d = mujoco.MjData(m)
dofs = robot.ACT_DOF_ADR[robot.ARM_ACT_ID].ravel(); qadr = robot.ACT_QPOS_ADR[robot.ARM_ACT_ID].ravel()
rng = np.random.default_rng(0)
fn = jax.jit(wholebody.arm_momentum_matrix)
def c_matrix(qpos):
    d.qpos[:] = qpos; d.qvel[:] = 0
    mujoco.mj_forward(m, d)
    A = np.zeros((3, 8))
    for k in range(8):
        d.qvel[:] = 0; d.qvel[dofs[k]] = 1.0
        mujoco.mj_comVel(m, d); mujoco.mj_subtreeVel(m, d)
        A[:, k] = d.subtree_angmom[1]
    R = d.xmat[1].reshape(3, 3)
    return A, R
lo, hi = robot.ARM_RANGE.reshape(8, 2).T
for mode in ("upright nominal legs", "random legs/waist/lean"):
    errs, rel = [], []
    for i in range(200):
        qpos = scenarios.nominal_qpos()
        qa = rng.uniform(lo, hi); qpos[qadr] = qa
        if mode != "upright nominal legs":
            leg = robot.LEG_QPOS_ADR.ravel()
            qpos[leg] += rng.uniform(-0.3, 0.3, leg.size)
            w = robot.ACT_QPOS_ADR[robot.WAIST_ACT_ID]; qpos[w] += rng.uniform(-0.05, 0.05, 2)
            ang = np.deg2rad(rng.uniform(-10, 10, 3)); quat = np.zeros(4)
            mujoco.mju_euler2Quat(quat, ang, "xyz") if hasattr(mujoco, "mju_euler2Quat") else None
            qpos[3:7] = quat
        A, R = c_matrix(qpos)
        Aj = np.asarray(fn(jnp.asarray(qa.reshape(2, 4), jnp.float32)), float)
        Aw = (R @ Aj)[:2]
        e = np.abs(Aw - A[:2]).max(); errs.append(e); rel.append(e / np.abs(A[:2]).max())
    print(mode, "max abs err x,y rows", max(errs), "max rel", max(rel), "median abs", np.median(errs))
qpos = scenarios.nominal_qpos()
A, _ = c_matrix(qpos)
print("idle C:\n", np.round(A, 3)); print("idle JAX:\n", np.round(np.asarray(fn(jnp.asarray(robot.NOMINAL_ARM_Q, jnp.float32))), 3))
print("acc_max", wholebody.arm_tables()["acc_max"])
