"""The arms' momentum drive for the COG torque (paper Sec. V-A(2), Eq. 35: "realized through
whole-body IK with constraints on angular momentum [19]; the robot mainly swung its arms"):
arm_drive.arm_momentum_matrix against MuJoCo C, arm_step(drive=ArmDrive.ARMS) realizing the
commanded rate of the arms' centroidal angular momentum (measured in MuJoCo C) within the arm
actuators' acceleration bounds and the joint ranges; the arms-and-waist drive
(ArmDrive.ARMS_WAIST): torso_momentum_matrix against MuJoCo C with the waist pitched, the
9-joint solve realizing the command within the waist's bound and range; the drive field."""

import functools
import json
import pathlib

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from gaitlab.humanoid import arm_drive, robot, start_state
from gaitlab.humanoid.params import ControllerParams

DT = robot.TIMESTEP_S
DOFS = robot.ACT_DOF_ADR[robot.ARM_ACT_ID].ravel()
QADR = robot.ACT_QPOS_ADR[robot.ARM_ACT_ID].ravel()
LO, HI = robot.ARM_RANGE.reshape(8, 2).T
PARAMS = arm_drive.ArmParams()
MARGIN = PARAMS.limit_margin_rad


@functools.cache
def _c():
    m = robot.load_model()
    return m, mujoco.MjData(m)


def _c_momentum(q_arm, qd_arm, quat=(1.0, 0.0, 0.0, 0.0)):
    """MuJoCo C: whole-body angular momentum about the COM (subtree_angmom of the root) with
    only the arm joints moving, the rest at the standing posture (pelvis orientation quat)."""
    m, d = _c()
    qpos = start_state.nominal_qpos()
    qpos[QADR] = np.asarray(q_arm, np.float64).ravel()
    qpos[3:7] = quat
    d.qpos[:] = qpos
    d.qvel[:] = 0.0
    d.qvel[DOFS] = np.asarray(qd_arm, np.float64).ravel()
    mujoco.mj_forward(m, d)
    mujoco.mj_subtreeVel(m, d)
    return d.subtree_angmom[robot.ROOT_BODY_ID].copy()


def _c_matrix(q_arm, quat=(1.0, 0.0, 0.0, 0.0)):
    return np.stack([_c_momentum(q_arm, np.eye(8)[k], quat) for k in range(8)], axis=1)


_matrix = jax.jit(arm_drive.arm_momentum_matrix)
ARMS, ARMS_WAIST = arm_drive.ArmDrive.ARMS, arm_drive.ArmDrive.ARMS_WAIST
_step_arms = jax.jit(lambda st, tau: arm_drive.arm_step(st, tau, PARAMS, DT, drive=ARMS))
_BOUND = PARAMS.force_fraction * arm_drive.arm_tables()["acc_max"]


def _postures(n, seed, inset=0.0):
    rng = np.random.default_rng(seed)
    return rng.uniform(LO + inset, HI - inset, (n, 8)).astype(np.float32)


@pytest.mark.slow
def test_momentum_matrix_matches_mujoco_c_over_the_arm_range():
    # A grid over the shoulder pitch (the column whose y entry changes sign twice) and random
    # postures of all 8 arm joints.
    grid = np.repeat(robot.NOMINAL_ARM_Q.ravel()[None], 8, 0).astype(np.float32)
    grid[:, 0] = grid[:, 4] = np.linspace(LO[0], HI[0], 8)
    for q in np.concatenate([grid, _postures(24, seed=0)]):
        a = np.asarray(_matrix(jnp.asarray(q.reshape(2, 4))), np.float64)
        np.testing.assert_allclose(a, _c_matrix(q), atol=2e-5)


def test_momentum_matrix_reproduces_the_measured_pitch_and_roll_columns():
    # Both arms together (the previous measurement): -0.47 kg m^2 per rad/s of shoulder pitch
    # at idle, +0.15 at 0.9 rad, roll -0.21: the sign of the constant-inertia drive's +3 is wrong.
    q = robot.NOMINAL_ARM_Q.astype(np.float32)
    a = np.asarray(_matrix(jnp.asarray(q)))
    assert a[1, 0] + a[1, 4] == pytest.approx(-0.47, abs=0.01)
    assert a[0, 1] + a[0, 5] == pytest.approx(-0.21, abs=0.01)
    a09 = np.asarray(_matrix(jnp.asarray(q).at[:, 0].set(0.9)))
    assert a09[1, 0] + a09[1, 4] == pytest.approx(0.15, abs=0.01)


def test_rotated_into_the_world_with_the_pelvis_orientation():
    quat = np.array([np.cos(0.06), 0.04, 0.1, 0.03])
    quat /= np.linalg.norm(quat)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, quat)
    for q in _postures(4, seed=1):
        a = rot.reshape(3, 3) @ np.asarray(_matrix(jnp.asarray(q.reshape(2, 4))), np.float64)
        np.testing.assert_allclose(a, _c_matrix(q, quat), atol=2e-5)


def _rate(st, tau):
    """(next state, rate of the arms' momentum x, y [N m] over the tick, from MuJoCo C)."""
    nxt = _step_arms(st, jnp.asarray(tau, jnp.float32))
    rate = (_c_momentum(nxt.q_rad, nxt.qd_rad_s) - _c_momentum(st.q_rad, st.qd_rad_s)) / DT
    return nxt, rate[:2]


def _state(q, qd):
    return arm_drive.ArmState.nominal().replace(
        q_rad=jnp.asarray(q.reshape(2, 4), jnp.float32),
        qd_rad_s=jnp.asarray(qd.reshape(2, 4), jnp.float32),
    )


@pytest.mark.slow
def test_unsaturated_command_is_realized_in_sign_and_size():
    rng = np.random.default_rng(2)
    for q in _postures(12, seed=3, inset=0.3):
        qd = rng.uniform(-1.0, 1.0, 8).astype(np.float32)
        tau = rng.uniform(-20.0, 20.0, 2)
        _, rate = _rate(_state(q, qd), tau)
        np.testing.assert_allclose(rate, tau, atol=0.05 * np.linalg.norm(tau) + 0.3)


@pytest.mark.slow
def test_saturated_command_keeps_its_direction_and_the_acceleration_bounds():
    rng = np.random.default_rng(4)
    # Including shoulder pitch 0.75 rad, where its y column vanishes (near singular).
    qs = np.concatenate(
        [
            _postures(8, seed=5, inset=0.3),
            np.r_[0.75, 0.15, 0.0, -0.4, 0.75, -0.15, 0.0, -0.4][None],
        ]
    )
    for q in qs.astype(np.float32):
        for tau in ([0.0, 1000.0], [0.0, -1000.0], [1000.0, 0.0], [-700.0, 700.0]):
            qd = rng.uniform(-0.5, 0.5, 8).astype(np.float32)
            st = _state(q, qd)
            nxt, rate = _rate(st, tau)
            qdd = (np.asarray(nxt.qd_rad_s) - qd.reshape(2, 4)).ravel() / DT
            assert np.all(np.isfinite(qdd))
            assert np.all(np.abs(qdd) <= _BOUND * (1 + 1e-4) + 1e-3)
            assert rate @ np.asarray(tau) > 0.0  # the commanded direction
            assert np.linalg.norm(rate) < np.linalg.norm(tau)  # saturated, not amplified


@pytest.mark.slow
def test_a_sustained_command_keeps_the_joint_ranges_and_the_acceleration_bounds():
    for tau in ([0.0, 1000.0], [0.0, -1000.0], [1000.0, 0.0], [-500.0, -500.0]):
        st, qs, qdd = arm_drive.ArmState.nominal(), [], []
        for k in range(400):  # 0.5 s of torque, then 0.3 s of none
            cmd = tau if k < 250 else [0.0, 0.0]
            nxt = _step_arms(st, jnp.asarray(cmd, jnp.float32))
            qdd.append((np.asarray(nxt.qd_rad_s) - np.asarray(st.qd_rad_s)).ravel() / DT)
            qs.append(np.asarray(nxt.q_rad).ravel())
            st = nxt
        qs, qdd = np.array(qs), np.array(qdd)
        assert np.all(qs >= LO + MARGIN - 1e-5) and np.all(qs <= HI - MARGIN + 1e-5)
        assert np.all(np.abs(qdd) <= _BOUND * (1 + 1e-4) + 1e-3)  # braked, never clipped hard


def test_no_command_is_the_spring_alone():
    rng = np.random.default_rng(6)
    q = robot.NOMINAL_ARM_Q.ravel() + rng.uniform(-0.2, 0.2, 8)
    st = _state(q.astype(np.float32), rng.uniform(-0.5, 0.5, 8).astype(np.float32))
    out = _step_arms(st, jnp.zeros(2, jnp.float32))
    # The spring back to the idle posture, written out.
    wn = 2 * np.pi * PARAMS.return_freq_hz
    qdd = -wn * wn * (np.asarray(st.q_rad) - robot.NOMINAL_ARM_Q) - 2.0 * wn * np.asarray(
        st.qd_rad_s
    )
    np.testing.assert_allclose(np.asarray(out.qdd_rad_s2), qdd, rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(
        np.asarray(out.qd_rad_s), np.asarray(st.qd_rad_s) + DT * qdd, atol=1e-5
    )


def test_the_drive_is_a_static_field_and_bad_values_are_refused():
    p = ControllerParams.make("full")
    assert p.arm_momentum_drive is ARMS_WAIST
    # not a leaf (picked at trace time), but part of the tree's structure (jit keys on it)
    assert len(jax.tree_util.tree_leaves(p.replace(arm_momentum_drive=ARMS))) == len(
        jax.tree_util.tree_leaves(p)
    )
    assert jax.tree_util.tree_structure(
        p.replace(arm_momentum_drive=ARMS)
    ) != jax.tree_util.tree_structure(p)
    assert ControllerParams.make("full", arm_momentum_drive=1.0).arm_momentum_drive is ARMS
    assert ControllerParams.make("full", arm_momentum_drive="arms").arm_momentum_drive is ARMS


@pytest.mark.parametrize("value", [0, 0.5, 3.0, 1.5, -1.0, "flywheel"])
def test_bad_arm_momentum_drive_is_refused_naming_the_field(value):
    with pytest.raises(ValueError, match="arm_momentum_drive"):
        ControllerParams.make("full", arm_momentum_drive=value)


def test_the_decision_torque_is_bounded_by_what_the_drive_delivers():
    for drive in arm_drive.ArmDrive:
        p = ControllerParams.make("full", arm_momentum_drive=drive)
        np.testing.assert_allclose(
            np.asarray(p.step.torque_max_nm), arm_drive.DELIVERABLE[drive].torque_nm
        )
    # far below the authors' 1000 N m clamp, which the arms of this robot never deliver
    assert np.max(arm_drive.DELIVERABLE[ARMS_WAIST].torque_nm) < 400.0


# --- arms and waist (ArmDrive.ARMS_WAIST) ---------------------------------------------------

_WJ = robot.load_model().jnt_dofadr[
    mujoco.mj_name2id(robot.load_model(), mujoco.mjtObj.mjOBJ_JOINT, "waist_p")
]
_WQ = robot.load_model().jnt_qposadr[
    mujoco.mj_name2id(robot.load_model(), mujoco.mjtObj.mjOBJ_JOINT, "waist_p")
]
_torso = jax.jit(arm_drive.torso_momentum_matrix)
_step2 = jax.jit(lambda st, tau: arm_drive.arm_step(st, tau, PARAMS, DT, drive=ARMS_WAIST))
_W = arm_drive.waist_tables()
_BOUND9 = PARAMS.force_fraction * np.r_[arm_drive.arm_tables()["acc_max"], _W["acc_max"]]


def _c_momentum9(q_arm, qd_arm, qw, qdw):
    """MuJoCo C: as _c_momentum, the waist pitch at qw moving at qdw as well."""
    m, d = _c()
    qpos = start_state.nominal_qpos()
    qpos[QADR] = np.asarray(q_arm, np.float64).ravel()
    qpos[_WQ] = float(qw)
    d.qpos[:] = qpos
    d.qvel[:] = 0.0
    d.qvel[DOFS] = np.asarray(qd_arm, np.float64).ravel()
    d.qvel[_WJ] = float(qdw)
    mujoco.mj_forward(m, d)
    mujoco.mj_subtreeVel(m, d)
    return d.subtree_angmom[robot.ROOT_BODY_ID].copy()


@pytest.mark.slow
def test_torso_momentum_matrix_matches_mujoco_c_with_the_waist_pitched():
    rng = np.random.default_rng(8)
    wr = _W["range_rad"]
    for q, qw in zip(_postures(12, seed=9), np.r_[wr, rng.uniform(*wr, 10)].astype(np.float32)):
        a = np.asarray(_torso(jnp.asarray(q.reshape(2, 4)), jnp.float32(qw)), np.float64)
        c = np.stack([_c_momentum9(q, np.eye(9)[k, :8], qw, np.eye(9)[k, 8]) for k in range(9)], 1)
        np.testing.assert_allclose(a, c, atol=2e-5)


def test_torso_matrix_upright_is_the_arm_matrix_and_a_waist_column():
    q = robot.NOMINAL_ARM_Q.astype(np.float32)
    a = np.asarray(_torso(jnp.asarray(q), jnp.float32(0.0)))
    np.testing.assert_allclose(a[:, :8], np.asarray(_matrix(jnp.asarray(q))), atol=1e-6)
    assert a[1, 8] == pytest.approx(8.1, abs=0.05)  # kg m^2 per rad/s of waist pitch
    assert abs(a[0, 8]) < 1e-5 and abs(a[2, 8]) < 1e-5
    assert _W["acc_max"] == pytest.approx(50.5, abs=0.5)  # 400 N m / M_jj [rad/s^2]


def _state9(q, qd, qw, qdw):
    return _state(q, qd).replace(waist_q_rad=jnp.float32(qw), waist_qd_rad_s=jnp.float32(qdw))


@pytest.mark.slow
def test_arms_and_waist_realize_the_command_within_the_bounds():
    rng = np.random.default_rng(10)
    for q in _postures(6, seed=11, inset=0.3):
        qd = rng.uniform(-1.0, 1.0, 8).astype(np.float32)
        qw, qdw = np.float32(rng.uniform(-0.1, 0.4)), np.float32(rng.uniform(-0.5, 0.5))
        st = _state9(q, qd, qw, qdw)
        for tau in (rng.uniform(-40.0, 40.0, 2), [0.0, 1000.0], [0.0, -1000.0], [600.0, 300.0]):
            nxt = _step2(st, jnp.asarray(tau, jnp.float32))
            rate = (
                _c_momentum9(nxt.q_rad, nxt.qd_rad_s, nxt.waist_q_rad, nxt.waist_qd_rad_s)
                - _c_momentum9(st.q_rad, st.qd_rad_s, qw, qdw)
            )[:2] / DT
            qdd = (
                np.r_[
                    (np.asarray(nxt.qd_rad_s) - qd.reshape(2, 4)).ravel(),
                    float(nxt.waist_qd_rad_s) - qdw,
                ]
                / DT
            )
            assert np.all(np.abs(qdd) <= _BOUND9 * (1 + 1e-4) + 1e-3)
            if np.linalg.norm(tau) < 100:
                np.testing.assert_allclose(rate, tau, atol=0.05 * np.linalg.norm(tau) + 0.3)
            else:
                assert rate @ np.asarray(tau) > 0.0
                assert np.linalg.norm(rate) < np.linalg.norm(tau)
                # the waist adds to what the arms alone give (about 40-70 N m)
                assert rate @ np.asarray(tau) / np.linalg.norm(tau) > 100.0


@pytest.mark.slow
def test_waist_keeps_its_range_and_returns_upright():
    lo, hi = _W["range_rad"] + np.r_[MARGIN, -MARGIN]
    for tau in ([0.0, 1000.0], [0.0, -1000.0]):
        st, wq = arm_drive.ArmState.nominal(), []
        for k in range(1000):  # 0.5 s of torque, then 1.5 s of none
            st = _step2(st, jnp.asarray(tau if k < 250 else [0.0, 0.0], jnp.float32))
            wq.append(float(st.waist_q_rad))
        wq = np.array(wq)
        assert np.all(wq >= lo - 1e-5) and np.all(wq <= hi + 1e-5)
        assert np.sign(wq[100]) == np.sign(tau[1])  # +y torque: torso pitches forward
        assert abs(wq[-1]) < 0.02


@pytest.mark.slow
def test_the_arms_drive_carries_the_waist_reference_unchanged():
    st = _state9(robot.NOMINAL_ARM_Q.ravel().astype(np.float32), np.zeros(8, np.float32), 0.1, 0.2)
    out = _step_arms(st, jnp.asarray([50.0, -300.0], jnp.float32))
    assert out.waist_q_rad == np.float32(0.1) and out.waist_qd_rad_s == np.float32(0.2)
    moved = _step2(st, jnp.asarray([50.0, -300.0], jnp.float32))
    assert moved.waist_q_rad != np.float32(0.1)


def test_a_spring_opposing_the_drive_does_not_halve_the_joints_bound():
    # The waist pitching forward at 1.3 rad/s: its spring to upright asks for about -17 rad/s^2
    # of its 35 rad/s^2 bound; a large +y command then gets the whole bound in +y, not the
    # 0.5 rad/s^2 that bounding the spring and the drive separately (|spring| + |drive| <= acc)
    # leaves.
    st = _state9(robot.NOMINAL_ARM_Q.ravel().astype(np.float32), np.zeros(8, np.float32), 0.15, 1.3)
    nxt = _step2(st, jnp.asarray([0.0, 300.0], jnp.float32))
    qdd = (float(nxt.waist_qd_rad_s) - 1.3) / DT
    assert qdd == pytest.approx(_BOUND9[8], rel=0.01)


_step_loop = jax.jit(
    lambda st, tau, measured, gain: arm_drive.arm_step(
        st,
        tau,
        PARAMS.replace(momentum_gain_per_s=gain),
        DT,
        drive=ARMS_WAIST,
        measured=measured,
    )
)


def test_the_momentum_loop_drives_the_measured_deficit():
    # The joints measured at the reference's angles but at half its rates: their momentum L
    # lags the target L*.  At the command's first tick the target is the measured momentum
    # (the loop adds nothing); once tracking, the rate solved for is tau + gain (L* - L),
    # realized by the reference (MuJoCo C); with gain 0 it is tau.
    rng = np.random.default_rng(12)
    for q in _postures(4, seed=13, inset=0.3):
        qd = rng.uniform(-1.0, 1.0, 8).astype(np.float32)
        st = _state9(q, qd, 0.1, 0.3)
        q9 = jnp.asarray(np.r_[q, 0.1], jnp.float32)
        qd9 = jnp.asarray(np.r_[qd, 0.3], jnp.float32)
        measured = (q9, 0.5 * qd9)
        lagging = _c_momentum9(q, 0.5 * qd, 0.1, 0.15)[:2]
        tau = rng.uniform(-20.0, 20.0, 2).astype(np.float32)
        target = lagging + np.array([0.3, -0.2])
        tracking = st.replace(angmom_target_nms=jnp.asarray(target, jnp.float32), tracking=True)
        for state, gain, want in (
            (st, 20.0, tau),  # first tick: L* = L
            (tracking, 20.0, tau + 20.0 * (target - lagging)),
            (tracking, 0.0, tau),
        ):
            nxt = _step_loop(state, jnp.asarray(tau), measured, jnp.float32(gain))
            rate = (
                _c_momentum9(nxt.q_rad, nxt.qd_rad_s, nxt.waist_q_rad, nxt.waist_qd_rad_s)
                - _c_momentum9(q, qd, 0.1, 0.3)
            )[:2] / DT
            np.testing.assert_allclose(rate, want, atol=0.05 * np.linalg.norm(want) + 0.3)
            assert bool(nxt.tracking)
            np.testing.assert_allclose(
                np.asarray(nxt.angmom_target_nms),
                (lagging if state is st else target) + DT * tau,
                atol=1e-4,
            )
    idle = _step_loop(tracking, jnp.zeros(2, jnp.float32), measured, jnp.float32(20.0))
    assert not bool(idle.tracking) and np.all(np.asarray(idle.angmom_target_nms) == 0.0)


# --- servo targets and what the drives deliver (MuJoCo C, standing) -------------------------


def test_servo_targets_lead_the_reference_by_the_servo_terms():
    st = _state9(np.zeros(8, np.float32), np.full(8, 2.0, np.float32), 0.1, 1.0).replace(
        qdd_rad_s2=jnp.full((2, 4), 30.0, jnp.float32), waist_qdd_rad_s2=jnp.float32(-5.0)
    )
    arm, waist = arm_drive.servo_targets(st)
    t = arm_drive.arm_tables()
    want = (t["inertia_kgm2"] * 30.0 + (t["kv"] + t["damping"]) * 2.0) / t["kp"]
    np.testing.assert_allclose(np.asarray(arm).ravel(), want, rtol=1e-5)
    w = _W
    assert float(waist) == pytest.approx(
        0.1 + (w["inertia_kgm2"] * -5.0 + w["kv"] + w["damping"]) / w["kp"], rel=1e-5
    )
    assert t["kp"][0] == 1500.0 and t["kv"][0] == 40.0  # the MJCF's shoulder servo


@pytest.mark.slow
def test_with_the_lead_the_arms_realize_an_unsaturated_command_on_time():
    # 20 N m held from idle, standing in MuJoCo C: the arm joints' momentum keeps >= 90 % of
    # the commanded impulse for 0.1 s (with the reference as the servo target: about 70 %).
    from gaitlab.sim import drive_capacity

    impulse = drive_capacity.held_command(ARMS, [0.0, 20.0], duration_s=0.1)
    assert impulse[-1] >= 0.9 * 20.0 * 0.1
    assert impulse[-1] <= 1.1 * 20.0 * 0.1


@pytest.mark.slow
@pytest.mark.parametrize("drive", list(arm_drive.ArmDrive))
def test_the_deliverable_bound_is_kept_for_the_hold_time_and_a_larger_one_is_not(drive):
    from gaitlab.sim import drive_capacity

    bound = np.asarray(arm_drive.DELIVERABLE[drive].torque_nm)
    for axis in range(2):
        for side, sign in enumerate((-1.0, 1.0)):
            tau = np.zeros(2)
            tau[axis] = sign * bound[axis, side]
            kept = drive_capacity.kept_s(drive, tau, duration_s=0.15)
            assert kept >= drive_capacity.HOLD_S
        # 1.5 x the smaller sign's bound is not kept in that sign
        side = int(np.argmin(bound[axis]))
        tau = np.zeros(2)
        tau[axis] = 1.5 * (-1.0, 1.0)[side] * bound[axis, side]
        assert drive_capacity.kept_s(drive, tau, duration_s=0.15) < drive_capacity.HOLD_S


def test_the_one_swing_impulse_tables_are_the_committed_measurement():
    """DELIVERABLE's one-swing impulse is results/arm-drive/swing-holds.json's, per drive,
    swing duration, axis and sign (swing_holds.py writes it)."""
    path = pathlib.Path(__file__).parents[1] / "results" / "arm-drive" / "swing-holds.json"
    measured = json.loads(path.read_text())["swing_impulse_nms"]
    for drive in arm_drive.ArmDrive:
        deliverable = arm_drive.DELIVERABLE[drive]
        rows = measured[drive.name.lower()]
        assert [float(t) for t in rows] == list(deliverable.swing_s)
        for k, per_direction in enumerate(rows.values()):
            expected = [[per_direction[s + axis] for s in "-+"] for axis in "xy"]
            np.testing.assert_array_equal(deliverable.impulse_nms[k], expected)


@pytest.mark.slow
def test_the_one_swing_impulse_is_kept_at_the_swing_end_and_a_larger_one_is_not():
    """DELIVERABLE's impulse at the nominal swing (0.6 s) about -y and +y, measured again in
    MuJoCo C: held evenly over the swing it keeps >= 80 % at the end, 2 N m s more does not."""
    from gaitlab.sim import drive_capacity

    deliverable = arm_drive.DELIVERABLE[ARMS_WAIST]
    k = deliverable.swing_s.index(0.6)
    for side, sign in enumerate((-1.0, 1.0)):
        impulse = deliverable.impulse_nms[k][1][side]
        for commanded, kept in ((impulse, True), (impulse + 2.0, False)):
            held = drive_capacity.held_command(ARMS_WAIST, (0.0, sign * commanded / 0.6), 0.6)
            assert (held[-1] >= drive_capacity.SHARE * commanded) == kept
