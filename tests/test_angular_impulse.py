"""The angular impulse statistics of the MJX rollout (sim/mjx/statistics.py): the commanded COG
torque's impulse against the change of the robot's angular momentum about its COM, checked in
closed form on a free rigid body (L = I w, dL/dt = tau, a force off the COM), the drive joints'
part against MuJoCo C, and a recorded humanoid rollout replayed in MuJoCo C (shared with
the other MJX tests: tests/mjx_batch.py)."""

import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

from gaitlab.humanoid import robot, start_state
from gaitlab.sim.mjx import statistics as mjx_stats

DT = 0.002

# A free box (principal inertias 0.4, 0.7, 0.9 kg m^2 about its COM) and a small body welded to
# it off its COM, without gravity; the subtreeangmom sensor is the one the humanoid has.
_SPINNER = """
<mujoco>
  <option timestep="0.002" gravity="0 0 0" integrator="Euler"/>
  <worldbody>
    <body name="box" pos="0 0 1">
      <freejoint/>
      <inertial pos="0 0 0" mass="5" diaginertia="0.4 0.7 0.9"/>
      <body name="tip" pos="0.3 0 0.2">
        <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      </body>
    </body>
  </worldbody>
  <sensor>
    <subtreeangmom name="angmom" body="box"/>
    <subtreecom name="com" body="box"/>
  </sensor>
</mujoco>
"""


@functools.cache
def _spinner():
    m = mujoco.MjModel.from_xml_string(_SPINNER)
    return m, mjx.put_model(m)


@functools.cache
def _spin_fn():
    """The jitted loop of spinner steps, compiled once for every call: the number of ticks, the
    command and the push moment's weight are its arguments. Returns ((data, stats), the sensor
    angmom after the first and after the last tick (2, 3))."""
    _, mx = _spinner()
    tip = 2

    def run(d, stats, torque_cmd, subtract_push, n_ticks):
        def tick(i, carry):
            d, stats, first, _ = carry
            d_new = mjx.step(mx, d)
            angmom, com = d_new.sensordata[:3], d_new.sensordata[3:6]
            moment = jnp.cross(d_new.xipos[tip] - com, d_new.xfrc_applied[tip, :3])
            stats = mjx_stats.angular_impulse_update(
                stats, angmom, jnp.zeros(3), torque_cmd, moment * subtract_push, jnp.bool_(True), DT
            )
            return d_new, stats, jnp.where(i == 0, angmom, first), angmom

        none = jnp.zeros(3, jnp.float32)
        d, stats, first, last = jax.lax.fori_loop(0, n_ticks, tick, (d, stats, none, none))
        return (d, stats), jnp.stack([first, last])

    return jax.jit(run)


def _spin(qvel0, xfrc, n_ticks, torque_cmd, subtract_push):
    """MJX: the spinner from rest at qvel0 under xfrc (nbody, 6) for n_ticks; the impulse
    statistics of a command torque_cmd (2,) held throughout, the push moment (the force of
    xfrc's tip row about the COM) subtracted or not. Returns (stats, the sensor angmom after the
    first and the last tick (2, 3), the model)."""
    m, _ = _spinner()
    d = mjx.put_data(m, mujoco.MjData(m)).replace(
        qvel=jnp.asarray(qvel0, jnp.float32), xfrc_applied=jnp.asarray(xfrc, jnp.float32)
    )
    stats0 = mjx_stats.CaptureStats.zeros(jnp.float32)
    (_, stats), angmom = _spin_fn()(
        d, stats0, jnp.asarray(torque_cmd, jnp.float32), jnp.float32(subtract_push), n_ticks
    )
    return stats, np.asarray(angmom), m


@pytest.mark.slow
def test_a_spinning_free_body_has_l_equal_i_w_and_realizes_nothing_without_torque():
    w = np.array([0.0, 2.0, 0.0])  # about the y principal axis of the box
    stats, angmom, m = _spin(np.r_[0, 0, 0, w], np.zeros((3, 6)), 200, [0.0, 10.0], 0.0)
    # The tip at (0.3, 0, 0.2) from the box COM; the COM 1/6 of the way; L = I_c w about it.
    r_tip = np.array([0.3, 0.0, 0.2])
    c = r_tip / 6.0
    i_c = (
        np.diag([0.4, 0.7, 0.9])
        + 5.0 * (c @ c * np.eye(3) - np.outer(c, c))
        + 0.01 * np.eye(3)
        + 1.0 * ((r_tip - c) @ (r_tip - c) * np.eye(3) - np.outer(r_tip - c, r_tip - c))
    )
    np.testing.assert_allclose(angmom[0], i_c @ w, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(angmom[-1], i_c @ w, rtol=1e-3, atol=1e-4)  # conserved
    assert float(stats.commanded_impulse_nms) == pytest.approx(199 * DT * 10.0, rel=1e-5)
    assert abs(float(stats.realized_impulse_nms)) < 1e-3


@pytest.mark.slow
def test_a_known_external_torque_is_realized_in_full_along_its_direction():
    tau = np.array([3.0, -4.0, 0.0])  # N m on the box, |tau| = 5
    xfrc = np.zeros((3, 6))
    xfrc[1, 3:] = tau
    n = 250
    stats, angmom, _ = _spin(np.zeros(6), xfrc, n, tau[:2], 0.0)
    # dL/dt = tau: the ticks after the first carry (n - 1) dt of it (the first tick only sets
    # the previous momentum, before any command); Euler's first-order error as the box turns.
    np.testing.assert_allclose(
        angmom[-1] - angmom[0], (n - 1) * DT * tau, atol=5e-3 * (n - 1) * DT * 5.0
    )
    assert float(stats.realized_impulse_nms) == pytest.approx((n - 1) * DT * 5.0, rel=1e-3)
    # Commanded the other way round, the realized impulse keeps its sign: negative.
    opposite, _, _ = _spin(np.zeros(6), xfrc, n, -tau[:2], 0.0)
    assert float(opposite.realized_impulse_nms) == pytest.approx(-(n - 1) * DT * 5.0, rel=1e-3)


@pytest.mark.slow
def test_a_push_off_the_com_is_not_counted_as_realized():
    force = np.array([0.0, 0.0, 40.0])  # on the tip: a moment about the COM
    xfrc = np.zeros((3, 6))
    xfrc[2, :3] = force
    n = 150
    kept, angmom, _ = _spin(np.zeros(6), xfrc, n, [0.0, -1.0], 0.0)
    # The force's moment about the COM, -y (tip ahead of the COM, pushed up), changes L ...
    assert angmom[-1, 1] - angmom[0, 1] < -0.5
    # (projected on the command, -y: counted positive)
    assert float(kept.realized_impulse_nms) == pytest.approx(
        -(angmom[-1, 1] - angmom[0, 1]), rel=1e-3
    )
    # ... and subtracting it leaves nothing realized.
    removed, _, _ = _spin(np.zeros(6), xfrc, n, [0.0, -1.0], 1.0)
    assert abs(float(removed.realized_impulse_nms)) < 2e-3 * abs(float(kept.realized_impulse_nms))


def test_the_ratio_needs_a_commanded_impulse_of_at_least_the_minimum():
    from gaitlab.sim.mjx import rollout as mjx_rollout

    low = mjx_rollout.RATIO_MIN_IMPULSE_NMS
    assert np.isnan(float(mjx_rollout._ratio(jnp.float32(0.2), jnp.float32(0.5 * low))))
    assert np.isnan(float(mjx_rollout._ratio(jnp.float32(0.0), jnp.float32(0.0))))
    assert float(mjx_rollout._ratio(jnp.float32(-1.0), jnp.float32(2.0 * low))) == -0.5 / low


@pytest.mark.slow
def test_drive_part_of_the_momentum_matches_mujoco_c():
    m = robot.load_model()
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    dofs = mjx_stats.drive_tables()["dofs"]
    fn = jax.jit(mjx_stats.drive_angular_momentum)
    for _ in range(6):
        qpos = start_state.nominal_qpos()
        qpos[robot.ACT_QPOS_ADR] += rng.uniform(-0.3, 0.3, robot.NU)
        quat = rng.normal(size=4) * np.r_[1.0, 0.1, 0.1, 0.1] + np.r_[3.0, 0, 0, 0]
        qpos[3:7] = quat / np.linalg.norm(quat)
        qvel = rng.uniform(-2.0, 2.0, m.nv)
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_forward(m, d)
        got = np.asarray(
            fn(
                jnp.asarray(d.cdof, jnp.float32),
                jnp.asarray(d.xipos, jnp.float32),
                jnp.asarray(d.ximat.reshape(-1, 3, 3), jnp.float32),
                jnp.asarray(d.subtree_com[robot.ROOT_BODY_ID], jnp.float32),
                jnp.asarray(qvel, jnp.float32),
            )
        )
        d.qvel[:] = 0.0
        d.qvel[dofs] = qvel[dofs]
        mujoco.mj_comVel(m, d)
        mujoco.mj_subtreeVel(m, d)
        np.testing.assert_allclose(got, d.subtree_angmom[robot.ROOT_BODY_ID], atol=2e-4)
        assert np.linalg.norm(got) > 0.1


@pytest.mark.slow
def test_a_recorded_rollout_replayed_in_mujoco_c_gives_the_same_impulses():
    """paper-ditch, full, its own case (tests/mjx_batch.py: 5 s in MJX, every tick's
    state recorded); the impulses recomputed from those states in MuJoCo C (float64):
    subtree_angmom of the root, the push's moment about the COM, the drive joints' velocities
    alone."""
    from mjx_batch import paper_ditch

    from gaitlab.sim import outcomes

    _, cases, results, (_, _, rec) = paper_ditch()
    res = {k: v[2:] for k, v in results.items()}
    onset = cases[2].push_onset_s
    time_s, qpos, qvel, outcome, tau, force = (
        np.asarray(rec[k], np.float64)
        for k in ("time_s", "qpos", "qvel", "outcome", "cog_torque_nm", "push_force_n")
    )
    assert int(res["outcome"][0]) == outcomes.SUCCESS

    m = robot.load_model()
    d = mujoco.MjData(m)
    dofs = mjx_stats.drive_tables()["dofs"]
    body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, robot.TORSO_BODY)
    n = len(time_s)
    angmom, drive, moment = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    for k in range(n):
        d.qpos[:], d.qvel[:] = qpos[k], qvel[k]
        mujoco.mj_forward(m, d)
        mujoco.mj_subtreeVel(m, d)
        com = d.subtree_com[robot.ROOT_BODY_ID].copy()
        angmom[k] = d.subtree_angmom[robot.ROOT_BODY_ID]
        moment[k] = np.cross(d.xipos[body] - com, force[k])
        d.qvel[:] = 0.0
        d.qvel[dofs] = qvel[k, dofs]
        mujoco.mj_comVel(m, d)
        mujoco.mj_subtreeVel(m, d)
        drive[k] = d.subtree_angmom[robot.ROOT_BODY_ID]
    counting = (outcome == outcomes.RUNNING) & (time_s >= onset)
    tau = np.where(counting[:, None], tau, 0.0)
    size = np.linalg.norm(tau, axis=1)
    unit = np.where(size[:, None] > 0, tau / np.maximum(size, 1e-30)[:, None], 0.0)
    # the change from tick k-1 to k is driven by tick k-1's torque
    change = angmom[1:] - angmom[:-1] - DT * moment[:-1]
    commanded = DT * size[:-1].sum()
    realized = np.sum(change[:, :2] * unit[:-1])
    drive_realized = np.sum((drive[1:] - drive[:-1])[:, :2] * unit[:-1])
    assert commanded > 1.0  # the push's torque was commanded
    assert float(res["commanded_angular_impulse_nms"][0]) == pytest.approx(commanded, rel=1e-4)
    scale = 0.01 * commanded
    assert float(res["realized_angular_impulse_nms"][0]) == pytest.approx(realized, abs=scale)
    assert float(res["drive_angular_impulse_nms"][0]) == pytest.approx(drive_realized, abs=scale)
    assert float(res["angular_impulse_ratio"][0]) == pytest.approx(realized / commanded, abs=0.01)
    on = size[:-1] > 0
    for i, axis in enumerate("xy"):
        assert float(res[f"commanded_angular_impulse_{axis}_nms"][0]) == pytest.approx(
            DT * tau[:-1, i].sum(), rel=1e-4, abs=1e-4
        )
        drive_axis = np.sum(np.where(on, (drive[1:] - drive[:-1])[:, i], 0.0))
        assert float(res[f"drive_angular_impulse_{axis}_nms"][0]) == pytest.approx(
            drive_axis, abs=scale
        )
