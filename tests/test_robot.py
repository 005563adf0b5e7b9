"""The humanoid MJCF: size, mass, sole, collisions, actuators, solver settings."""

import mujoco
import numpy as np

from gaitlab.humanoid import robot, start_state
from gaitlab.scenarios import flat


def test_jaxon_scale_mass_and_height():
    m = robot.load_model()
    assert 100.0 <= robot.MASS_KG <= 130.0
    d = mujoco.MjData(m)
    d.qpos[3] = 1.0
    # straight legs
    d.qpos[2] = robot.ANKLE_HEIGHT_M + robot.THIGH_LENGTH_M + robot.SHANK_LENGTH_M + 0.1
    mujoco.mj_kinematics(m, d)
    top = max(
        d.geom_xpos[i][2] + m.geom_rbound[i]
        for i in range(m.ngeom)
        if m.geom_type[i] == mujoco.mjtGeom.mjGEOM_SPHERE
    )
    assert 1.8 <= top <= 1.95


def test_timestep_and_solver():
    m = robot.load_model()
    assert m.opt.timestep == 0.002
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.solver == mujoco.mjtSolver.mjSOL_NEWTON


def test_only_sole_spheres_collide_and_sit_on_the_sole_corners():
    m = robot.load_model()
    d = mujoco.MjData(m)
    d.qpos[3] = 1.0
    mujoco.mj_kinematics(m, d)
    colliding = {
        mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, i)
        for i in range(m.ngeom)
        if m.geom_contype[i] or m.geom_conaffinity[i]
    }
    assert colliding == {n for side in robot.SOLE_CONTACT_GEOMS for n in side}
    for side in range(2):
        ankle = d.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, robot.ANKLE_SITES[side])]
        rel = []
        for n in robot.SOLE_CONTACT_GEOMS[side]:
            i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n)
            assert m.geom_type[i] == mujoco.mjtGeom.mjGEOM_SPHERE
            p = d.geom_xpos[i] - ankle
            np.testing.assert_allclose(p[2] - m.geom_size[i][0], -robot.ANKLE_HEIGHT_M, atol=1e-9)
            rel.append(p[:2])
        rel = np.array(rel)
        np.testing.assert_allclose(sorted(set(np.round(rel[:, 0], 6))), robot.SOLE_X_M)
        np.testing.assert_allclose(sorted(set(np.round(rel[:, 1], 6))), robot.SOLE_Y_M)


def test_actuators_are_position_servos_with_limits():
    m = robot.load_model()
    assert m.nu == len(robot.ACTUATOR_NAMES)
    for i in range(m.nu):
        j = m.actuator_trnid[i, 0]
        assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) == robot.ACTUATOR_NAMES[i]
        assert m.actuator_forcelimited[i] and 50.0 <= m.actuator_forcerange[i, 1] <= 600.0
        np.testing.assert_allclose(m.actuator_ctrlrange[i], m.jnt_range[j])
        assert (
            m.actuator_gainprm[i, 0] > 0 and m.actuator_biasprm[i, 1] == -m.actuator_gainprm[i, 0]
        )


def test_nominal_posture_stands_on_flat_floor_in_c():
    """Holding the nominal posture with the servos alone, the robot stays up for 1 s with its
    weight on both feet (the building block under every scenario)."""
    m = flat.flat_model()
    d = mujoco.MjData(m)
    d.qpos[:] = start_state.settle_height(m, start_state.nominal_qpos())
    d.ctrl[:] = d.qpos[robot.ACT_QPOS_ADR]
    for _ in range(500):
        mujoco.mj_step(m, d)
    assert abs(d.qpos[2] - robot.NOMINAL_PELVIS_HEIGHT_M) < 0.01
    sl = robot.SENSOR_SLICES["ankle_force"]
    loads = [-d.sensordata[a + 2] for a, _ in sl]
    assert min(loads) > 0.4 * robot.MASS_KG * 9.81 / 2
