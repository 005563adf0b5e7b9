"""capturability.farthest_landing_m in closed form: the farthest steppable point within reach."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gaitlab.core import capturability as C


def test_reach_short_of_the_near_edge_limits_the_landing():
    """Near ground up to 0.4 - 0.03 = 0.37 m, far ground beyond reach: L is the reach, 0.3 m."""
    assert float(C.farthest_landing_m(0.5, 0.4, 0.03, 0.3)) == pytest.approx(0.3)


@pytest.mark.parametrize(
    "gap, edge, shrink, reach, expected",
    [
        (0.1, 0.4, 0.03, 0.7, 0.7),  # far ground starts at 0.53 <= 0.7: the reach
        (0.5, 0.4, 0.03, 0.7, 0.37),  # far ground at 0.93 beyond reach: the near ground's end
        (0.25, 0.5, 0.25, 1.0, 1.0),  # far ground starts exactly at the reach (exact in binary)
        (0.5, 0.5, 0.25, 0.25, 0.25),  # reach exactly at the near ground's end
        (0.5, 0.4, 0.03, 0.2, 0.2),  # reach inside the near ground
    ],
)
def test_closed_form_cases(gap, edge, shrink, reach, expected):
    assert float(C.farthest_landing_m(gap, edge, shrink, reach)) == pytest.approx(expected)


@given(st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(0.0, 0.1), st.floats(0.0, 1.5))
def test_landing_is_the_farthest_steppable_point_within_reach(gap, edge, shrink, reach):
    """L = max of the steppable set [.., edge - shrink] u [edge + gap + shrink, ..] cut at reach."""
    got = float(C.farthest_landing_m(gap, edge, shrink, reach))
    near_end, far_start = edge - shrink, edge + gap + shrink
    expected = reach if (far_start <= reach or reach <= near_end) else near_end
    assert got == pytest.approx(expected) and got <= reach + 1e-12


def test_arrays_broadcast():
    got = C.farthest_landing_m(np.array([0.1, 0.5, 0.5]), 0.4, 0.03, 0.3)
    np.testing.assert_allclose(got, [0.3, 0.3, 0.3])
    got = C.farthest_landing_m(np.array([0.1, 0.5]), 0.4, 0.03, 0.7)
    np.testing.assert_allclose(got, [0.7, 0.37])
