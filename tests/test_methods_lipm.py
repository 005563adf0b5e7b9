"""The other published methods (capture-region, dcm-timing) on the pendulum backend, against
one-step capturability theory (gaitlab.core.capturability), as tests/test_lipm_sim.py checks the
paper's strategies."""

import numpy as np
import pytest
from test_lipm_sim import IMPULSES, ONE_STEP, analytic, boundary

pytestmark = pytest.mark.slow  # compiled pendulum rollouts


@pytest.mark.parametrize("strategy", ["capture-region", "dcm-timing"])
def test_one_step_boundary_is_the_capturability_bound_at_the_least_step_time(strategy):
    """Both methods shorten the step to its lower limit when a push needs it: capture-region
    because the plan of this set-up (nominal landing at the support foot) is degenerate, and
    IHMC's estimate then speeds the swing up to its limit; dcm-timing because at the boundary
    the QP's time optimum lies below tau_min. One step, no flywheel: the boundary is
    J* = M w (h + L e^{-w T_min}), within the impulse grid's step, and the ditch lowers it."""
    got = boundary(ONE_STEP, strategy)
    expected = analytic(ONE_STEP.min_step_time_s)
    step = IMPULSES[1] - IMPULSES[0]
    assert np.all(np.abs(got - expected) <= step), (got, expected)
    assert got[2] < got[0]
