"""Wilson score intervals against known values and scipy; grouping and per-cell aggregation."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import stats as scipy_stats

from gaitlab.sim import outcomes
from gaitlab.sweep import stats


@pytest.mark.parametrize(
    "k, n, low, high",
    [
        (0, 10, 0.0, 0.27753),  # Wilson (1927); e.g. Newcombe (1998), Table I
        (5, 10, 0.23659, 0.76341),
        (10, 10, 0.72247, 1.0),
    ],
)
def test_wilson_interval_known_values(k, n, low, high):
    got = stats.wilson_interval(k, n)
    np.testing.assert_allclose(got, (low, high), atol=5e-6)


@given(
    st.integers(1, 2000).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))),
    st.sampled_from([0.8, 0.95, 0.99]),
)
def test_wilson_interval_matches_scipy(k_n, confidence):
    k, n = k_n
    low, high = stats.wilson_interval(k, n, confidence)
    ref = scipy_stats.binomtest(k, n).proportion_ci(confidence, method="wilson")
    np.testing.assert_allclose((low, high), (ref.low, ref.high), atol=1e-12)
    assert 0.0 <= low <= k / n <= high <= 1.0


def test_wilson_interval_is_elementwise_and_wider_at_higher_confidence():
    k, n = np.array([0, 3, 7, 0]), np.array([7, 7, 7, 0])
    low95, high95 = stats.wilson_interval(k, n)
    low99, high99 = stats.wilson_interval(k, n, 0.99)
    assert np.isnan(low95[3]) and np.isnan(high95[3])  # no trials: no interval
    assert low95[0] == 0.0 and high95[2] == 1.0
    assert np.all(low99[:3] <= low95[:3]) and np.all(high99[:3] >= high95[:3])
    assert np.all(high99[1:3] - low99[1:3] > high95[1:3] - low95[1:3])


def test_wilson_interval_rejects_bad_input():
    with pytest.raises(ValueError, match="0 <= k <= n"):
        stats.wilson_interval(5, 4)
    with pytest.raises(ValueError, match=r"confidence: must lie in \(0, 1\)"):
        stats.wilson_interval(1, 4, confidence=95)


def test_group_index_keeps_first_appearance_order():
    table = {
        "strategy": np.array(["none", "full", "none", "full", "none"]),
        "force": np.array([200.0, 200.0, 200.0, 0.0, 0.0]),
    }
    keys, inverse = stats.group_index(table, ("strategy", "force"))
    assert keys["strategy"].tolist() == ["none", "full", "full", "none"]
    assert keys["force"].tolist() == [200.0, 200.0, 0.0, 0.0]
    assert inverse.tolist() == [0, 1, 0, 2, 3]


def test_aggregate_counts_rates_outcomes_and_finite_means():
    code = np.array(
        [
            outcomes.SUCCESS,
            outcomes.TIPPED,
            outcomes.SUCCESS,
            outcomes.FELL_INTO_GAP,
            outcomes.FELL_INTO_GAP,
        ]
    )
    rollouts = {
        "strategy": np.array(["full", "full", "full", "none", "none"]),
        "outcome_code": code,
        "success": code == outcomes.SUCCESS,
        "steps_to_recover": np.array([1.0, np.nan, 3.0, np.nan, np.nan]),
    }
    table = stats.aggregate(rollouts, ("strategy",), ["steps_to_recover"])
    assert table["strategy"].tolist() == ["full", "none"]
    assert table["n"].tolist() == [3, 2] and table["k"].tolist() == [2, 0]
    np.testing.assert_allclose(table["success_rate"], [2 / 3, 0.0])
    np.testing.assert_allclose(table["success_ci_low"], stats.wilson_interval([2, 0], [3, 2])[0])
    assert table["n_tipped"].tolist() == [1, 0] and table["n_fell_into_gap"].tolist() == [0, 2]
    assert table["n_success"].tolist() == [2, 0] and table["n_nan"].tolist() == [0, 0]
    assert table["mean_steps_to_recover"][0] == 2.0 and np.isnan(table["mean_steps_to_recover"][1])
