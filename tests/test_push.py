"""MJX push rollouts (gaitlab.sim.mjx.rollout): impulse, outcome codes, statistics, batch
independence, and MJX against MuJoCo C.

The rollouts are tests/mjx_batch.py's (one compile, shared with the other MJX tests), every
tick recorded.
"""

import math

import mjx_batch
import mujoco
import numpy as np
import pytest
from mjx_batch import AGREE, ALONE, CFG, IMPULSE, STATS_PUSH

from gaitlab.core import footstep
from gaitlab.humanoid import gait, robot
from gaitlab.humanoid.params import ControllerParams
from gaitlab.sim import mujoco_c, outcomes
from gaitlab.sim.mjx import inputs as mjx_inputs
from gaitlab.sim.mjx import scene as mjx_scene

pytestmark = pytest.mark.slow  # MJX compiles

AGREE_TICKS = 500  # compared over its first second
# Tolerances of the MJX vs MuJoCo C comparison over 1 s of step-in-place (same scene, same
# float32 controller; MJX float32 physics vs C float64). Measured on the plane floor: COM
# 0.26 mm, qpos 1.6e-3; on the ditch's start stone (this test): COM 3e-7 m, qpos 1.8e-6.
COM_TOL_M = 2e-3
QPOS_TOL = 2e-2
DT = robot.TIMESTEP_S


@pytest.fixture(scope="module")
def batch():
    """(items, (results, Telemetry, qpos after each tick), (the copies' results, None, qpos))."""
    items, (res, tel, rec, _), (copies, _, rec_copies, _) = mjx_batch.batch()
    return items, (res, tel, rec["qpos_after"]), (copies, None, rec_copies["qpos_after"])


def _times(qpos):
    return DT * np.arange(1, qpos.shape[-2] + 1)


def test_push_delivers_its_impulse_to_the_falling_robot(batch):
    _, (res, tel, qpos), _ = batch
    com = np.asarray(tel.com_m[0])
    t = _times(qpos)
    end = IMPULSE["onset_s"] + IMPULSE["duration_s"]
    assert res["outcome"][0] == outcomes.SUCCESS or res["failure_time_s"][0] > 0.6

    def velocity(lo, hi):
        k = (t >= lo) & (t <= hi)
        return np.polyfit(t[k], com[k, :2], 1)[0]  # (2,) slope [m/s]

    dv = velocity(end + 0.02, 0.45) - velocity(0.02, IMPULSE["onset_s"] - 0.01)
    mass = float(np.sum(mjx_scene.scene_model(2).body_mass))
    impulse = IMPULSE["force_n"] * IMPULSE["duration_s"]
    expected = (
        impulse
        / mass
        * np.array([math.cos(IMPULSE["direction_rad"]), math.sin(IMPULSE["direction_rad"])])
    )
    np.testing.assert_allclose(mass * dv, mass * expected, atol=0.01 * impulse)
    assert res["impulse_ns"][0] == pytest.approx(impulse, rel=1e-6)


def test_each_outcome_code_comes_from_the_scenario_built_for_it(batch):
    _, (res, _, qpos), _ = batch
    expected = [outcomes.FELL_INTO_GAP, outcomes.TIPPED, outcomes.NON_FOOT_CONTACT, outcomes.NAN]
    assert [outcomes.name(c) for c in res["outcome"][1:5]] == [outcomes.name(c) for c in expected]
    fail = res["failure_time_s"]
    assert fail[4] == pytest.approx(DT, rel=1e-3)  # NaN at the first step
    assert fail[3] == pytest.approx(DT, rel=1e-3)  # the wall is there from the start
    assert 0.05 < fail[1] < 0.5  # free fall of 10 cm: ~0.14 s
    assert 0.2 < fail[2] < CFG.episode_s
    assert np.all(np.isfinite(qpos[4]))  # frozen before the NaN


def test_statistics_agree_with_the_recorded_trajectory(batch):
    _, (res, tel, qpos), _ = batch
    i = ALONE
    assert res["outcome"][i] == outcomes.SUCCESS
    t = _times(qpos)
    steps = np.asarray(tel.steps_done[i])
    onset = STATS_PUSH["onset_s"]
    before = steps[np.searchsorted(t, onset) - 1]
    assert res["landings_total"][i] == steps[-1]
    assert res["landings_total"][i] - before >= 2
    # full lands every step inside a region (within gaitlab.sim.mjx.statistics.LANDING_TOLERANCE_M).
    assert res["landings_in_region"][i] == res["landings_total"][i]
    first = np.argmax((steps > before) & (t > onset))
    assert t[first] - DT <= res["first_landing_time_s"][i] <= t[first] + 1e-6
    # The first landing's sole centre from the recorded qpos (the landed ankle, MuJoCo C FK).
    m = mjx_scene.scene_model(2)
    d = mujoco.MjData(m)
    d.qpos[:] = qpos[i, first]
    mujoco.mj_kinematics(m, d)
    side = 1 - int(np.asarray(tel.stance_side[i])[first - 1])
    ankle = d.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, robot.ANKLE_SITES[side])]
    sole = ankle[:2] + robot.SOLE_CENTER_M
    np.testing.assert_allclose(
        [res["first_landing_x_m"][i], res["first_landing_y_m"][i]], sole, atol=0.01
    )
    torque = np.linalg.norm(np.asarray(tel.cog_torque_nm[i]), axis=-1)[t > onset]
    assert torque.max() <= res["max_cog_torque_nm"][i] + 1e-3
    assert res["cog_torque_integral_nms"][i] == pytest.approx(DT * torque.sum(), rel=0.15, abs=1.0)
    ss = np.asarray(tel.phase[i]) == gait.PHASE_SINGLE
    cases = np.asarray(tel.case[i])[(t > onset) & ss]
    total = sum(int(res[f"case_counts_{lab}"][i]) for lab in footstep.CASE_LABELS)
    assert total == pytest.approx(np.sum(cases >= 0), rel=0.05, abs=1)


def test_mjx_and_c_agree_over_one_second(batch):
    items, (res, tel, qpos), _ = batch
    lay, env, _ = items[AGREE]
    rc = mujoco_c.rollout_c(
        mjx_scene.layout_model(lay),
        np.asarray(env.qpos0, np.float64),
        np.asarray(env.qvel0, np.float64),
        CFG.command(),
        mjx_inputs.footholds_for(lay, CFG),
        ControllerParams.make("full"),
        AGREE_TICKS,
        record_every=1,
    )
    n = AGREE_TICKS  # the same ticks in both
    assert rc["outcome"] == res["outcome"][AGREE] == outcomes.SUCCESS
    assert np.max(np.abs(np.asarray(tel.com_m[AGREE])[:n] - rc["com_m"])) < COM_TOL_M
    assert np.max(np.abs(qpos[AGREE, :n] - rc["qpos"])) < QPOS_TOL
    # Both have lifted a foot by 1 s (initial shift 0.5 s + double support), i.e. really stepped.
    assert np.any(rc["phase"] == gait.PHASE_SINGLE)
    assert np.any(np.asarray(tel.phase[AGREE])[:n] == gait.PHASE_SINGLE)


def test_a_rollout_among_copies_of_itself_equals_the_same_rollout_in_a_mixed_batch(batch):
    _, (res, _, qpos), (copies, _, qpos_copies) = batch
    for k in copies:  # identical inputs in one batch: identical rollouts
        np.testing.assert_array_equal(copies[k], np.broadcast_to(copies[k][0], copies[k].shape))
    np.testing.assert_array_equal(qpos_copies, np.broadcast_to(qpos_copies[0], qpos_copies.shape))
    assert copies["outcome"][0] == res["outcome"][ALONE]
    for k in res:
        # Contact-ticks count contacts at the penetration threshold, where float rounding
        # that differs with the batch flips one tick in thousands.
        rtol = 1e-3 if k == "contact_ticks" else 1e-4
        np.testing.assert_allclose(
            copies[k][0], res[k][ALONE], rtol=rtol, atol=1e-4, err_msg=k, equal_nan=True
        )
    # float32 rounding that differs with the batch's vectorization, over 2 s of a pushed
    # rollout: measured 1.1e-4 rad on a fresh clone (with the contact caps).
    np.testing.assert_allclose(qpos_copies[0], qpos[ALONE], atol=5e-4)
