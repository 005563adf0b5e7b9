"""arm_momentum_matrix against MuJoCo C away from its assumptions: a leaned pelvis, waist
joints, leg postures (random arm postures each). The matrix upright is tests/test_arm_torque.py's.

Run from the repository root:
    python sweeps/studies/arm-drive/matrix_error.py [--postures 150] [--seed 1]
"""

import argparse


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--postures", type=int, default=150, help="random arm postures per case")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()

    import jax
    import jax.numpy as jnp
    import mujoco
    import numpy as np

    from gaitlab.humanoid import arm_drive, robot, start_state

    m = robot.load_model()
    d = mujoco.MjData(m)
    dofs = robot.ACT_DOF_ADR[robot.ARM_ACT_ID].ravel()
    qadr = robot.ACT_QPOS_ADR[robot.ARM_ACT_ID].ravel()
    fn = jax.jit(arm_drive.arm_momentum_matrix)

    def c_matrix(qpos):
        d.qpos[:] = qpos
        d.qvel[:] = 0
        mujoco.mj_forward(m, d)
        a = np.zeros((3, 8))
        for k in range(8):
            d.qvel[:] = 0
            d.qvel[dofs[k]] = 1.0
            mujoco.mj_comVel(m, d)
            mujoco.mj_subtreeVel(m, d)
            a[:, k] = d.subtree_angmom[robot.ROOT_BODY_ID]
        return a, d.xmat[robot.ROOT_BODY_ID].reshape(3, 3).copy()

    lo, hi = robot.ARM_RANGE.reshape(8, 2).T
    rng = np.random.default_rng(args.seed)
    cases = (
        ("lean 10deg", 0, 0, 10),
        ("waist 0.05", 0, 0.05, 0),
        ("legs 0.1", 0.1, 0, 0),
        ("legs 0.3", 0.3, 0, 0),
    )
    for mode, leg_amp, waist_amp, lean_deg in cases:
        errs, rel = [], []
        for _ in range(args.postures):
            qpos = start_state.nominal_qpos()
            qa = rng.uniform(lo, hi)
            qpos[qadr] = qa
            leg = robot.LEG_QPOS_ADR.ravel()
            qpos[leg] += rng.uniform(-leg_amp, leg_amp, leg.size)
            waist = robot.ACT_QPOS_ADR[robot.WAIST_ACT_ID]
            qpos[waist] += rng.uniform(-waist_amp, waist_amp, 2)
            quat = np.zeros(4)
            mujoco.mju_euler2Quat(quat, np.deg2rad(rng.uniform(-lean_deg, lean_deg, 3)), "xyz")
            qpos[3:7] = quat
            a, rot = c_matrix(qpos)
            aw = (rot @ np.asarray(fn(jnp.asarray(qa.reshape(2, 4), jnp.float32)), float))[:2]
            e = np.abs(aw - a[:2]).max()
            errs.append(e)
            rel.append(e / np.abs(a[:2]).max())
        print(
            f"{mode}: max abs {max(errs):.4f} kg m2, median {np.median(errs):.4f}, "
            f"max rel to the largest entry {max(rel):.3f}"
        )


if __name__ == "__main__":
    main()
