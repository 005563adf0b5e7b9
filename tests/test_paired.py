"""paired: the same rollouts of two runs, matched by cell, replicate and rollout id."""

import numpy as np

from gaitlab.analysis import agreement
from gaitlab.sweep import stats
from gaitlab.sweep.engine import GRID_KEYS


def _table(ids, outcomes, failure_s, landing_x_m):
    n = len(ids)
    t = {k: np.zeros(n) for k in GRID_KEYS}
    t["strategy"] = np.array(["full"] * n)
    t.update(
        replicate=np.zeros(n, np.int64),
        rollout_id=np.asarray(ids),
        outcome=np.asarray(outcomes),
        success=np.asarray(outcomes) == "success",
        failure_time_s=np.asarray(failure_s, float),
        first_landing_x_m=np.asarray(landing_x_m, float),
        first_landing_y_m=np.zeros(n),
        contact_ticks=np.full(n, 10),
        contacts_dropped_at_cap=np.arange(n),
    )
    return t


def test_agreement_pairs_by_rollout_and_measures_the_differences():
    a = _table(
        [0, 1, 2, 3],
        ["success", "tipped", "tipped", "success"],
        [np.nan, 2.0, 3.0, np.nan],
        [0.6, 0.5, np.nan, 0.7],
    )
    # b lacks rollout 3 and holds one a lacks (7); its rows in another order.
    b = _table(
        [2, 7, 1, 0],
        ["fell_into_gap", "success", "tipped", "success"],
        [2.5, np.nan, 2.25, np.nan],
        [0.4, 0.1, 0.5, 0.6],
    )
    ia, ib = stats.match_rows(a, b, agreement.PAIR_KEYS)
    assert ia.tolist() == [0, 1, 2] and ib.tolist() == [3, 2, 0]
    agree = agreement.agreement(a, b)
    assert agree["paired"] == 3 and agree["same_outcome"] == 2 and agree["same_success"] == 3
    assert agree["failed_in_both"] == 2
    assert agree["failure_time_difference_s"] == {"median": 0.375, "max": 0.5}
    assert agree["landed_in_both"] == 2 and agree["first_landing_difference_m"]["max"] == 0.0
    assert [r["rollout_id"] for r in agree["differing"]] == [2]
    assert agree["contacts_dropped_at_cap"] == [6, 6] and agree["contact_ticks"] == [40, 40]
    text = agreement.describe(agree, "a", "b")
    assert "same outcome: 2 of 3" in text and "tipped against fell_into_gap" in text


def test_no_shared_rollout_pairs_nothing():
    a = _table([0], ["success"], [np.nan], [0.6])
    b = _table([1], ["success"], [np.nan], [0.6])
    agree = agreement.agreement(a, b)
    assert agree["paired"] == 0 and np.isnan(agree["failure_time_difference_s"]["max"])
