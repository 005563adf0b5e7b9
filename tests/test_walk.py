"""Closed-loop runs: MJX vs MuJoCo C agreement, NaN latching, short stepping in MuJoCo C.

One MJX compile (a batch of two 1 s rollouts of gaitlab.mjx_sim) is shared by the tests of
this file; MuJoCo C runs the same scene (the flat floor as one stone).
"""

import dataclasses

import jax
import numpy as np
import pytest

from gaitlab import terrain
from gaitlab.core import footstep
from gaitlab.humanoid import robot, start_state
from gaitlab.humanoid.footholds import Footholds
from gaitlab.scenarios import flat, runner
from gaitlab.sim import mujoco_c, outcomes
from gaitlab.sim.mjx import inputs as mjx_inputs
from gaitlab.sim.mjx import rollout as mjx_rollout

N_TICKS = 500  # 1 s
# Tolerances of the MJX vs MuJoCo C comparison over 1 s of step-in-place (same scene, same
# float32 controller; MJX float32 physics vs C float64). Measured on the plane floor: COM 0.26 mm,
# qpos 1.6e-3.
COM_TOL_M = 2e-3
QPOS_TOL = 2e-2


@pytest.fixture(scope="module")
def setup():
    """Step-in-place for 1 s on MJX (the sweeps' rollout, flat stone): seed 3, and seed 3 with a
    NaN velocity, in one batch."""
    sc = flat.get("step-in-place")
    cfg = dataclasses.replace(runner.flat_config(sc), episode_s=N_TICKS * robot.TIMESTEP_S)
    layout = runner.flat_layout()
    env = mjx_inputs.env_inputs(layout, cfg, int(footstep.Strategy.FULL), 0.0, 0.0, 0.0, 0.0, 3)
    v = np.array(env.qvel0)
    v[6] = np.nan
    bad = env.replace(qvel0=v)
    params = flat.default_params("full")
    fn = mjx_rollout.batched_rollout(cfg, terrain.stack_layouts([layout] * 2), params, 1)
    res, (tel, qpos) = jax.device_get(fn(mjx_inputs.stack_inputs([env, bad])))
    return sc, cfg, env, params, res, tel, np.asarray(qpos)


def test_mjx_and_c_agree_over_one_second(setup):
    sc, cfg, env, params, res, tel, qpos = setup
    m = runner.flat_model()
    rc = mujoco_c.rollout_c(m, np.asarray(env.qpos0, np.float64), np.asarray(env.qvel0, np.float64),
                          sc.command(), mjx_inputs.footholds_for(runner.flat_layout(), cfg), params,
                          N_TICKS, record_every=1)
    assert int(res["outcome"][0]) == rc["outcome"] == outcomes.SUCCESS
    assert np.max(np.abs(np.asarray(tel.com_m[0]) - rc["com_m"])) < COM_TOL_M
    assert np.max(np.abs(qpos[0] - rc["qpos"])) < QPOS_TOL
    # Both have lifted a foot by 1 s (initial shift 0.5 s + double support), i.e. really stepped.
    assert np.any(rc["phase"] == 2) and np.any(np.asarray(tel.phase[0]) == 2)


def test_nan_state_becomes_an_outcome_code_and_does_not_spread(setup):
    *_, res, tel, qpos = setup
    assert int(res["outcome"][1]) == outcomes.NAN
    assert res["failure_time_s"][1] == pytest.approx(robot.TIMESTEP_S, rel=1e-3)
    # The simulator state is frozen at the last state before the failure: no NaN in qpos.
    assert np.all(np.isfinite(qpos[1]))


def test_step_in_place_three_seconds_in_c():
    sc = flat.get("step-in-place")
    m = runner.flat_model()
    q, v = start_state.initial_state(7)
    r = mujoco_c.rollout_c(m, start_state.settle_height(m, q), v, sc.command(), Footholds.flat(),
                         flat.default_params("full"), 1500)
    assert r["outcome"] == outcomes.SUCCESS
    assert r["steps_done"] >= 3
    # The measured ZMP tracks the desired one (COM-ZMP compliance): rms error below 2 cm.
    err = r["zmp_meas_m"] - r["zmp_des_m"]
    assert np.sqrt(np.mean(err[100:] ** 2)) < 0.02
