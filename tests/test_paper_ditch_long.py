"""The paper's second answer on paper-ditch over a 0.15 m ditch (README, results/paper-ditch-long):
pushed forward with the paper's push (scaled by mass) early in a swing, the robot steps across
the ditch, waits in double support for its CP (controller.hold_liftoff), brings the rear foot
across and stays up. One MJX rollout, about a minute on a 2-core CPU."""

import numpy as np

from gaitlab import gait, outcomes, push, regions, robot, terrain

GAP_M = 0.15


def test_a_push_before_a_narrow_ditch_is_answered_by_a_long_step_across_and_the_robot_stays_up():
    sc = push.get("paper-ditch")
    case = push.Case("full", push.PAPER_PUSH_FORCE_N, None, None, 1.2, GAP_M, 0)
    (case,), res, (tr,) = push.run_cases(sc, [case], record_every=5)
    assert res["outcome"][0] == outcomes.SUCCESS
    # The first landing is across the ditch, in the far side's region (eroded by the sole).
    far_start = terrain.EDGE_X_M + GAP_M + robot.SOLE_HALF_M[0] + regions.SHRINK_MARGIN_M
    assert res["first_landing_x_m"][0] > far_start - 0.02
    assert res["first_landing_x_m"][0] > 0.5
    # The double support after that landing was held beyond the nominal 0.1 s, and the rear
    # foot then landed on the far side too: every later landing is in a region.
    ph, t = tr["phase"], tr["time_s"]
    first = np.flatnonzero((tr["steps_done"] == 2))[0]
    lift = first + np.flatnonzero(ph[first:] == gait.PHASE_SINGLE)[0]
    assert t[lift] - t[first] > sc.double_support_s + 0.05
    assert res["landings_in_region"][0] == res["landings_total"][0]
