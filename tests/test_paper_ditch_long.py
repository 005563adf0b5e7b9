"""The paper's second answer on paper-ditch over a 0.15 m ditch (README, results/paper-ditch-long):
pushed forward with the paper's push (scaled by mass), the robot steps across the ditch, waits
in double support for its CP (controller.hold_liftoff), brings the rear foot across and stays
up. Pushed early in the swing it lands across at the nominal time; pushed late, the step time is
lengthened so that the swing foot can get across (the reach limit of footstep.StepState) and come
down vertically onto the far side (ControllerParams.landing_tail_s). The two
5 s rollouts, every tick recorded, come from tests/mjx_batch.py (one MJX compile, shared with
the other MJX tests)."""

import numpy as np
import pytest
from mjx_batch import GAP_M, paper_ditch

from gaitlab import terrain
from gaitlab.humanoid import gait, robot
from gaitlab.sim import outcomes
from gaitlab.terrain import regions

pytestmark = pytest.mark.slow  # an MJX compile and two 5 s rollouts


def test_a_push_before_a_narrow_ditch_is_answered_by_a_long_step_across_and_the_robot_stays_up():
    sc, _, res, (early, _, _) = paper_ditch()
    res = {k: v[:2] for k, v in res.items()}  # the two pushes in front of the narrow ditch
    assert np.all(res["outcome"] == outcomes.SUCCESS)
    # The first landing (sole centre) is across the ditch, in (or within 2 cm of) the far side's
    # region (eroded by the sole).
    far_start = terrain.EDGE_X_M + GAP_M + robot.SOLE_HALF_M[0] + regions.SHRINK_MARGIN_M
    assert np.all(res["first_landing_x_m"] > far_start - 0.02)
    # Early push: the double support after that landing was held beyond the nominal 0.1 s, and
    # the rear foot then landed on the far side too: every later landing is in a region.
    ph, t = early["phase"], early["time_s"]
    first = np.flatnonzero(early["steps_done"] == 2)[0]
    lift = first + np.flatnonzero(ph[first:] == gait.PHASE_SINGLE)[0]
    assert t[lift] - t[first] > sc.params("full").gait.double_support_s + 0.05
    assert res["landings_in_region"][0] == res["landings_total"][0]
    # Late push: the long step lands later than the early one (which lands at the nominal
    # time), with little COG torque, and every landing is in a region (the foot comes down
    # vertically, ControllerParams.landing_tail_s).
    assert res["landings_in_region"][1] == res["landings_total"][1]
    nominal = res["first_landing_time_s"][0]
    assert res["first_landing_time_s"][1] > nominal + 0.05
    assert res["max_step_time_change_s"][1] > 0.05
    assert res["max_cog_torque_nm"][1] < 100.0
