"""Closed-loop stepping in place in MuJoCo C (the MJX rollout against MuJoCo C, and its NaN
latching: tests/test_push.py, in its batch)."""

import numpy as np
import pytest

from gaitlab.humanoid import start_state
from gaitlab.humanoid.footholds import Footholds
from gaitlab.scenarios import flat, runner
from gaitlab.sim import mujoco_c, outcomes

pytestmark = pytest.mark.slow  # 3 s of the jitted controller on MuJoCo C


def test_step_in_place_three_seconds_in_c():
    sc = flat.get("step-in-place")
    m = runner.flat_model()
    q, v = start_state.initial_state(7)
    r = mujoco_c.rollout_c(
        m,
        start_state.settle_height(m, q),
        v,
        sc.command(),
        Footholds.flat(m_max=4),  # the MJX scenes' set, as test_controller.py's tick
        flat.default_params("full"),
        1500,
    )
    assert r["outcome"] == outcomes.SUCCESS
    assert r["steps_done"] >= 3
    # The measured ZMP tracks the desired one (COM-ZMP compliance): rms error below 2 cm.
    err = r["zmp_meas_m"] - r["zmp_des_m"]
    assert np.sqrt(np.mean(err[100:] ** 2)) < 0.02
