"""gaitlab.monotonicity on synthetic grids with known flags, against scipy's Wilson intervals."""

import itertools

import numpy as np
import pytest
import scipy.stats
from hypothesis import given
from hypothesis import strategies as st
from toy_backend import tiny_spec, toy_registered  # noqa: F401 (a fixture)

from gaitlab.analysis import monotonicity as M
from gaitlab.analysis import summary
from gaitlab.sweep import spec, stats, store

FORCES = (0.0, 100.0, 200.0, 300.0, 400.0)
GAPS = (0.1, 0.2, 0.3)
PUSH = dict(push_direction_deg=0.0, push_onset_s=0.6, push_duration_s=0.1)


def grid(k, n=64, strategies=("full",), forces=FORCES, gaps=GAPS, pushes=(PUSH,)):
    """A grid table; k(strategy, force, gap, push) -> successes (n rollouts a cell, or n(...))."""
    cols = {c: [] for c in M.ROW_KEYS + ("n", "k")}
    for push, s, f, g in itertools.product(pushes, strategies, forces, gaps):
        nn = n(s, f, g, push) if callable(n) else n
        for c, v in zip(
            M.ROW_KEYS + ("n", "k"),
            (
                s,
                f,
                g,
                push["push_direction_deg"],
                push["push_onset_s"],
                push["push_duration_s"],
                nn,
                k(s, f, g, push),
            ),
        ):
            cols[c].append(v)
    return {c: np.asarray(v) for c, v in cols.items()}


def monotone(s, f, g, push):
    """Fewer successes for harder pushes and wider gaps."""
    return int(64 - f / 20 - 30 * g)


def reference_pairs(cells, along):
    """Brute force over all pairs with scipy's Wilson intervals: {(row key, lower, upper)}."""
    fixed = [c for c in M.ROW_KEYS if c != along]
    found = set()
    ci = [
        scipy.stats.binomtest(int(k), int(n)).proportion_ci(method="wilson") if n else None
        for k, n in zip(cells["k"], cells["n"])
    ]
    for i, j in itertools.permutations(range(len(cells["n"])), 2):
        if any(cells[c][i] != cells[c][j] for c in fixed) or cells[along][i] >= cells[along][j]:
            continue
        if ci[i] is None or ci[j] is None:
            continue
        if cells["k"][j] / cells["n"][j] > cells["k"][i] / cells["n"][i] and ci[i].high < ci[j].low:
            found.add(
                (
                    tuple(cells[c][i].item() for c in fixed),
                    cells[along][i].item(),
                    cells[along][j].item(),
                )
            )
    return found


def as_set(pairs, along):
    fixed = [c for c in M.ROW_KEYS if c != along]
    return {
        (
            tuple(pairs[c][p].item() for c in fixed),
            pairs[along][p].item(),
            pairs["upper_value"][p].item(),
        )
        for p in range(len(pairs["along"]))
    }


@pytest.mark.parametrize("along", M.AXES)
def test_no_flag_on_monotone_data(along):
    cells = grid(monotone, strategies=("none", "full"))
    assert len(M.rising_pairs(cells, along)["along"]) == 0
    assert M.bands(cells, along) == []


def test_no_flag_on_monotone_rates_with_unequal_counts():
    cells = grid(
        lambda s, f, g, p: round(monotone(s, f, g, p) * (1 + f / 100) / 2),
        n=lambda s, f, g, p: int(32 * (1 + f / 100)),
    )
    rate = cells["k"] / cells["n"]
    for g in GAPS:  # the rates are non-increasing along the force, though k grows
        row = cells["gap_width_m"] == g
        assert np.all(np.diff(rate[row]) <= 0) and np.any(np.diff(cells["k"][row]) > 0)
    assert len(M.all_pairs(cells)["along"]) == 0


def test_a_dip_in_force_is_flagged_against_every_harder_cell_that_beats_it():
    dip = lambda s, f, g, p: 0 if (s, f, g) == ("full", 200.0, 0.1) else monotone(s, f, g, p)  # noqa
    cells = grid(dip, strategies=("none", "full"))
    pairs = M.rising_pairs(cells, M.FORCE)
    key = ("full", 0.1, 0.0, 0.6, 0.1)
    assert as_set(pairs, M.FORCE) == {(key, 200.0, 300.0), (key, 200.0, 400.0)}
    assert set(pairs["k_lower"]) == {0} and set(pairs["n_upper"]) == {64}
    (band,) = M.bands(cells, M.FORCE)
    assert band.row["strategy"] == "full" and band.row[M.GAP] == 0.1
    assert band.low == ((200.0, 0, 64),)
    assert band.high == ((300.0, 46, 64), (400.0, 41, 64))
    # Along the gap width the dip is the narrowest gap of its column, beaten by both others.
    assert as_set(M.rising_pairs(cells, M.GAP), M.GAP) == {
        (("full", 200.0, 0.0, 0.6, 0.1), 0.1, 0.2),
        (("full", 200.0, 0.0, 0.6, 0.1), 0.1, 0.3),
    }


def test_a_rise_with_the_gap_width_is_flagged():
    ks = {0.1: 20, 0.2: 10, 0.3: 38}  # at 400 N; monotone's 300 N cells: 46, 43, 40
    rise = lambda s, f, g, p: ks[g] if f == 400.0 else monotone(s, f, g, p)  # noqa: E731
    cells = grid(rise)
    assert as_set(M.rising_pairs(cells, M.GAP), M.GAP) == {
        (("full", 400.0, 0.0, 0.6, 0.1), 0.1, 0.3),
        (("full", 400.0, 0.0, 0.6, 0.1), 0.2, 0.3),
    }
    (band,) = M.bands(cells, M.GAP)
    assert band.low == ((0.1, 20, 64), (0.2, 10, 64)) and band.high == ((0.3, 38, 64),)
    assert len(M.rising_pairs(cells, M.FORCE)["along"]) == 0


def test_all_pairs_catch_a_rise_that_neighbours_do_not():
    """0.30, 0.45, 0.60 of 64: neighbouring intervals overlap, the ends' do not."""
    ks = {0.0: 19, 100.0: 29, 200.0: 38}
    cells = grid(lambda s, f, g, p: ks[f], forces=tuple(ks), gaps=(0.1,))
    pairs = M.rising_pairs(cells, M.FORCE)
    assert as_set(pairs, M.FORCE) == {(("full", 0.1, 0.0, 0.6, 0.1), 0.0, 200.0)}
    assert np.all(pairs["ci_high_lower"] < pairs["ci_low_upper"])


def test_two_dips_in_a_row_are_two_bands_and_neighbours_one():
    ks = {0.0: 64, 100.0: 0, 200.0: 64, 300.0: 0, 400.0: 0}
    forces = tuple(ks) + (500.0,)
    ks[500.0] = 64
    cells = grid(lambda s, f, g, p: ks[f], forces=forces, gaps=(0.1,))
    bands = M.bands(cells, M.FORCE)
    assert [b.low for b in bands] == [((100.0, 0, 64),), ((300.0, 0, 64), (400.0, 0, 64))]
    assert [b.high for b in bands] == [((200.0, 64, 64), (500.0, 64, 64)), ((500.0, 64, 64),)]


def test_pushes_are_rows_of_their_own_and_empty_cells_never_flag():
    other = dict(PUSH, push_onset_s=1.0)
    k = lambda s, f, g, p: 64 if p is other else monotone(s, f, g, p) // 2  # noqa: E731
    n = lambda s, f, g, p: 0 if (p is PUSH and f == 400.0) else 64  # noqa: E731
    cells = grid(
        lambda s, f, g, p: 0 if n(s, f, g, p) == 0 else k(s, f, g, p), n=n, pushes=(PUSH, other)
    )
    assert len(M.all_pairs(cells)["along"]) == 0


@pytest.mark.slow
@given(
    st.lists(st.integers(0, 8), min_size=24, max_size=24),
    st.lists(st.integers(0, 8), min_size=24, max_size=24),
)
def test_pairs_match_a_brute_force_reference(ks, extra):
    forces, gaps = (0.0, 100.0, 200.0, 300.0), (0.1, 0.2, 0.3)
    table = {}
    for idx, (s, f, g) in enumerate(itertools.product(("none", "full"), forces, gaps)):
        table[s, f, g] = (ks[idx], ks[idx] + extra[idx])  # k, n (n = 0 possible)
    cells = grid(
        lambda s, f, g, p: table[s, f, g][0],
        n=lambda s, f, g, p: table[s, f, g][1],
        strategies=("none", "full"),
        forces=forces,
        gaps=gaps,
    )
    for along in M.AXES:
        assert as_set(M.rising_pairs(cells, along), along) == reference_pairs(cells, along)


def test_bad_arguments_name_the_problem():
    with pytest.raises(ValueError, match="along: expected one of push_force_n, gap_width_m"):
        M.rising_pairs(grid(monotone), "push_onset_s")
    cells = grid(monotone)
    del cells["k"]
    with pytest.raises(ValueError, match="missing columns k"):
        M.rising_pairs(cells, M.FORCE)


def _spec():
    return spec.from_dict(
        tiny_spec(
            replicates=64,
            axes={**tiny_spec()["axes"], "push_force_n": list(FORCES), "gap_width_m": list(GAPS)},
        )
    )


def test_summary_lists_each_dip_and_the_csv_every_pair(tmp_path, toy_registered):  # noqa: F811
    dip = lambda s, f, g, p: 0 if (s, f) == ("full", 200.0) else monotone(s, f, g, p)  # noqa
    sp = _spec()
    push = dict(
        push_direction_deg=sp.push_direction_deg[0],
        push_onset_s=sp.push_onset_s[0],
        push_duration_s=sp.push_duration_s[0],
    )
    cells = grid(dip, strategies=sp.strategies, pushes=(push,))
    cells["success_rate"] = cells["k"] / cells["n"]
    low, high = stats.wilson_interval(cells["k"], cells["n"])
    cells["success_ci_low"], cells["success_ci_high"] = low, high
    store.prepare(tmp_path, sp)
    store.write_csv(tmp_path / store.GRID_FILE, cells)
    # summary.write checks the grid against the rollouts table: one row per rollout.
    store.write_csv(tmp_path / store.ROLLOUTS_FILE, {"rollout_id": np.arange(sp.n_rollouts)})
    text = summary.write(tmp_path).read_text()
    section = text.split(summary.MONOTONICITY_TITLE)[1].split("## ")[0]
    rows = [line for line in section.splitlines() if line.startswith("| full |")]
    assert rows == [
        f"| full | force | {g:g} m | 200 N 0/64 | 300 N {monotone('', 300.0, g, 0)}"
        f"/64, 400 N {monotone('', 400.0, g, 0)}/64 |"
        for g in GAPS
    ]
    assert len([line for line in section.splitlines() if line.startswith("| ")]) == 1 + 3
    pairs = store.read_csv(tmp_path / store.FIGURES_DIR / M.CSV_FILE)
    assert len(pairs["along"]) == 6 and set(pairs["strategy"]) == {"full"}
    assert set(pairs["push_force_n"]) == {200.0} and set(pairs["upper_value"]) == {300.0, 400.0}
    # Monotone data: the section says so and the CSV holds its header only.
    cells["k"] = grid(monotone, strategies=sp.strategies, pushes=(push,))["k"]
    store.write_csv(tmp_path / store.GRID_FILE, cells)
    text = summary.write(tmp_path).read_text()
    assert text.split(summary.MONOTONICITY_TITLE)[1].split("## ")[0].strip() == "None."
    pairs = store.read_csv(tmp_path / store.FIGURES_DIR / M.CSV_FILE)
    assert "upper_value" in pairs and len(pairs["along"]) == 0
