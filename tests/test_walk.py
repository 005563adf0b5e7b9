"""Closed-loop runs: MJX vs MuJoCo C agreement, NaN latching, short stepping in MuJoCo C.

One MJX compile (1 s rollout) is shared by the tests of this file.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from mujoco import mjx

from gaitlab import controller, scenarios, single

N_TICKS = 500  # 1 s
# Tolerances of the MJX vs MuJoCo C comparison over 1 s of step-in-place (same model, same
# float32 controller; MJX float32 physics vs C float64). Measured: COM 0.26 mm, qpos 1.6e-3.
COM_TOL_M = 2e-3
QPOS_TOL = 2e-2


@pytest.fixture(scope="module")
def setup():
    sc = scenarios.get("step-in-place")
    m = scenarios.flat_model()
    q, v = scenarios.initial_state(3)
    q = scenarios.settle_height(m, q)
    params = scenarios.default_params("full")
    fh = controller.Footholds.flat()
    mm = mjx.put_model(m)
    run = jax.jit(lambda d: single.rollout_mjx(mm, d, sc.command(), fh, params, N_TICKS, record_every=1))
    return sc, m, mm, q, v, params, fh, run


def test_mjx_and_c_agree_over_one_second(setup):
    sc, m, mm, q, v, params, fh, run = setup
    rj = jax.device_get(run(single.mjx_initial_data(m, mm, q, v)))
    rc = single.rollout_c(m, q, v, sc.command(), fh, params, N_TICKS, record_every=1)
    assert int(rj.outcome) == rc["outcome"] == scenarios.OUTCOME_SUCCESS
    assert np.max(np.abs(rj.telemetry.com_m - rc["com_m"])) < COM_TOL_M
    assert np.max(np.abs(rj.qpos - rc["qpos"])) < QPOS_TOL
    # Both have lifted a foot by 1 s (initial shift 0.5 s + double support), i.e. really stepped.
    assert np.any(rc["phase"] == 2) and np.any(np.asarray(rj.telemetry.phase) == 2)


def test_nan_state_becomes_an_outcome_code_and_does_not_spread(setup):
    sc, m, mm, q, v, params, fh, run = setup
    d0 = single.mjx_initial_data(m, mm, q, v)
    d0 = d0.replace(qvel=d0.qvel.at[6].set(jnp.nan))
    r = jax.device_get(run(d0))
    assert int(r.outcome) == scenarios.OUTCOME_NAN
    assert r.fail_time_s == pytest.approx(float(m.opt.timestep))
    # The simulator state is frozen at the last state before the failure: no NaN in qpos.
    assert np.all(np.isfinite(r.qpos))


def test_step_in_place_three_seconds_in_c():
    sc = scenarios.get("step-in-place")
    m = scenarios.flat_model()
    q, v = scenarios.initial_state(7)
    r = single.rollout_c(m, scenarios.settle_height(m, q), v, sc.command(), controller.Footholds.flat(),
                         scenarios.default_params("full"), 1500)
    assert r["outcome"] == scenarios.OUTCOME_SUCCESS
    assert r["steps_done"] >= 3
    # The measured ZMP tracks the desired one (COM-ZMP compliance): rms error below 2 cm.
    err = r["zmp_meas_m"] - r["zmp_des_m"]
    assert np.sqrt(np.mean(err[100:] ** 2)) < 0.02
