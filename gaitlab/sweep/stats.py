"""Success rates with Wilson score intervals, and per-cell aggregation of rollout tables.

A table here is a dict of equally long 1-D NumPy arrays (columns), as the sweep's CSV files hold.
"""

from collections.abc import Mapping, Sequence
from statistics import NormalDist

import numpy as np

from gaitlab.sim import outcomes


def z_score(confidence: float) -> float:
    """Two-sided standard normal quantile: 1.95996... for confidence 0.95."""
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence: must lie in (0, 1), got {confidence}")
    return NormalDist().inv_cdf(0.5 + confidence / 2.0)


def wilson_interval(k, n, confidence: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval (low, high) of a success probability from k successes in n trials.

    Works elementwise on arrays; NaN where n = 0. Unlike the normal approximation it stays
    within [0, 1] and is not empty at k = 0 or k = n.
    """
    k, n = np.asarray(k, dtype=np.float64), np.asarray(n, dtype=np.float64)
    if np.any(k < 0) or np.any(k > n):
        raise ValueError("k, n: need 0 <= k <= n")
    z = z_score(confidence)
    with np.errstate(divide="ignore", invalid="ignore"):
        p = k / n
        denominator = 1.0 + z * z / n
        center = (p + z * z / (2.0 * n)) / denominator
        half = z / denominator * np.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n))
    # At k = 0 and k = n the bounds are exactly 0 and 1; rounding must not move them off.
    low = np.where(k == 0, 0.0, np.clip(center - half, 0.0, 1.0))
    high = np.where(k == n, 1.0, np.clip(center + half, 0.0, 1.0))
    empty = n == 0
    return np.where(empty, np.nan, low), np.where(empty, np.nan, high)


def group_index(table: Mapping[str, np.ndarray], by: Sequence[str]):
    """Groups of rows with equal values in the `by` columns, in order of first appearance.

    Returns (keys, inverse): keys holds the `by` columns of each group (one row per group),
    inverse (rows,) the group of each row.
    """
    if not by:
        raise ValueError("by: need at least one column to group by")
    codes, sizes = [], []
    for name in by:
        uniques, code = np.unique(table[name], return_inverse=True)
        codes.append(code.ravel())
        sizes.append(len(uniques))
    combined = np.ravel_multi_index(codes, sizes)
    _, first, inverse = np.unique(combined, return_index=True, return_inverse=True)
    order = np.argsort(first)  # group ranks by first appearance
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    keys = {name: np.asarray(table[name])[first[order]] for name in by}
    return keys, rank[inverse.ravel()]


def match_rows(
    a: Mapping[str, np.ndarray], b: Mapping[str, np.ndarray], by: Sequence[str]
) -> tuple[np.ndarray, np.ndarray]:
    """Row indices (ia, ib) of the rows of table a whose `by` columns equal those of a row of
    table b, in a's order (each key taken to be unique in b)."""

    def keys(table):
        return list(zip(*(np.asarray(table[name]).tolist() for name in by)))

    where_b = {key: i for i, key in enumerate(keys(b))}
    pairs = [(i, where_b[key]) for i, key in enumerate(keys(a)) if key in where_b]
    ia, ib = zip(*pairs) if pairs else ((), ())
    return np.asarray(ia, dtype=np.int64), np.asarray(ib, dtype=np.int64)


def nan_mean(values: np.ndarray, inverse: np.ndarray, n_groups: int) -> np.ndarray:
    """Mean of the finite values of each group; NaN for a group without any."""
    values = np.asarray(values, dtype=np.float64)
    finite = np.isfinite(values)
    total = np.bincount(inverse, weights=np.where(finite, values, 0.0), minlength=n_groups)
    count = np.bincount(inverse, weights=finite, minlength=n_groups)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / count, np.nan)


def aggregate(
    rollouts: Mapping[str, np.ndarray],
    by: Sequence[str],
    stats: Sequence[str] = (),
    confidence: float = 0.95,
) -> dict[str, np.ndarray]:
    """One row per group of rollouts with equal `by` columns.

    rollouts needs a boolean `success` and an integer `outcome_code` column. Each group row has
    the `by` columns; n, k (successes), success_rate, success_ci_low / _high (Wilson, at
    `confidence`); n_<outcome> for every outcome of gaitlab.sim.outcomes; and mean_<name> for each
    column of `stats` (finite values only, so a statistic that is NaN where it does not apply
    averages over the rollouts where it does).
    """
    keys, inverse = group_index(rollouts, by)
    n_groups = len(next(iter(keys.values())))
    n = np.bincount(inverse, minlength=n_groups)
    k = np.bincount(
        inverse, weights=np.asarray(rollouts["success"], bool), minlength=n_groups
    ).astype(np.int64)
    low, high = wilson_interval(k, n, confidence)
    table = {
        **keys,
        "n": n,
        "k": k,
        "success_rate": k / n,
        "success_ci_low": low,
        "success_ci_high": high,
    }
    code = np.asarray(rollouts["outcome_code"])
    for value, name in outcomes.NAMES.items():
        table[f"n_{name}"] = np.bincount(inverse, weights=code == value, minlength=n_groups).astype(
            np.int64
        )
    for name in stats:
        table[f"mean_{name}"] = nan_mean(rollouts[name], inverse, n_groups)
    return table
