"""Push axes drawn per rollout (spec `{ uniform = [low, high] }`): validation, round trip, draws
that depend on the rollout alone, rollouts.csv and grid.csv, and the binned figures."""

import copy
import tomllib

import numpy as np
import pytest
from toy_backend import tiny_spec, toy_registered  # noqa: F401 (a fixture)

from gaitlab.analysis import drawn, summary, sweep_figures
from gaitlab.sweep import engine, grid, spec, stats, store

DRAWN_AXES = dict(
    push_force_n=[0.0, 100.0, 200.0],
    gap_width_m=[0.1, 0.5],
    push_direction_deg={"uniform": [-60, 60]},
    push_onset_s={"uniform": [0.5, 1.5]},
    push_duration_s=[0.1],
)


def drawn_data(**axes) -> dict:
    return tiny_spec(replicates=6, axes={**DRAWN_AXES, **axes})


def drawn_spec(**axes) -> spec.SweepSpec:
    return spec.from_dict(drawn_data(**axes))


# --------------------------------------------------------------------------- the spec


@pytest.mark.usefixtures("toy_registered")
def test_a_distribution_round_trips_through_the_resolved_toml():
    resolved = drawn_spec()
    text = spec.to_toml(resolved)
    assert "push_direction_deg = { uniform = [-60.0, 60.0] }" in text
    again = spec.from_dict(tomllib.loads(text))
    assert again == resolved and hash(again) == hash(resolved)
    assert resolved.drawn == {
        "push_direction_deg": spec.Uniform(-60.0, 60.0),
        "push_onset_s": spec.Uniform(0.5, 1.5),
    }
    assert list(resolved.grid_axes) == ["push_force_n", "gap_width_m", "push_duration_s"]
    # A drawn axis adds no cells: 3 forces x 2 gaps x 2 strategies x 6 replicates.
    assert resolved.n_rollouts == 3 * 2 * 2 * 6
    assert grid.shape(resolved) == (3, 2, 1, 1, 1, 2, 6)


@pytest.mark.usefixtures("toy_registered")
def test_a_changed_distribution_is_a_difference_of_the_spec():
    a, b = drawn_spec(), drawn_spec(push_onset_s={"uniform": [0.5, 1.0]})
    assert spec.differences(a, b) == ["axes.push_onset_s"]
    assert spec.differences(a, drawn_spec(push_onset_s=[1.0])) == ["axes.push_onset_s"]


@pytest.mark.parametrize(
    "axis, value, message",
    [
        (
            "push_direction_deg",
            {"uniform": [60, -60]},
            r"axes.push_direction_deg.uniform: need low < high, got \[60, -60\] \(a fixed value "
            r"is a list of one, e.g. push_direction_deg = \[60\]\)",
        ),
        ("push_onset_s", {"uniform": [1.0, 1.0]}, "axes.push_onset_s.uniform: need low < high"),
        (
            "push_direction_deg",
            {"uniform": [-180, 0]},
            "axes.push_direction_deg.uniform: every value must be > -180.0, got -180.0",
        ),
        (
            "push_direction_deg",
            {"uniform": [0, 181]},
            r"axes.push_direction_deg.uniform: every value must be in \(-180, 180\], got 181",
        ),
        (
            "push_force_n",
            {"uniform": [-1, 100]},
            "axes.push_force_n.uniform: every value must be >= 0.0, got -1.0",
        ),
        (
            "push_force_n",
            {"uniform": [0, 1e9]},
            "axes.push_force_n.uniform: every value must be <=",
        ),
        (
            "push_duration_s",
            {"uniform": [0, 0.1]},
            "axes.push_duration_s.uniform: every value must be > 0.0, got 0.0",
        ),
        (
            "push_onset_s",
            {"uniform": [0.5, 2.95]},
            "axes.push_onset_s: the latest push ends at 3.05 s, after the episode",
        ),
        (
            "push_onset_s",
            {"uniform": [0.5]},
            r"axes.push_onset_s.uniform: expected \[low, high\], two numbers, got \[0.5\]",
        ),
        (
            "push_onset_s",
            {"uniform": 0.5},
            r"axes.push_onset_s.uniform: expected \[low, high\], two numbers, got 0.5",
        ),
        (
            "push_onset_s",
            {"uniform": [0.5, "1"]},
            r"axes.push_onset_s.uniform\[1\]: expected a number, got '1' \(str\)",
        ),
        (
            "push_onset_s",
            {"uniform": [0.5, float("nan")]},
            r"axes.push_onset_s.uniform\[1\]: must be finite",
        ),
        (
            "push_onset_s",
            {"uniform": [0.5, 1.0], "num": 3},
            "axes.push_onset_s.num: unknown field; allowed: uniform",
        ),
        (
            "push_onset_s",
            {"normal": [1.0, 0.1]},
            r"axes.push_onset_s.normal: unknown field; allowed: start, stop, "
            r"num \(a linspace\), or uniform \(a distribution: \{ uniform = \[low, high\] \}\)",
        ),
        (
            "gap_width_m",
            {"uniform": [0.1, 0.5]},
            "axes.gap_width_m: a distribution is allowed for the push axes only",
        ),
        (
            "push_onset_s",
            "uniform",
            r"axes.push_onset_s: expected a non-empty list of numbers or a "
            r"table \{start, stop, num\}, or a distribution \{ uniform = \[low, high\] \}",
        ),
    ],
)
@pytest.mark.usefixtures("toy_registered")
def test_bad_distributions_name_the_field_in_one_line(axis, value, message):
    data = drawn_data()
    data["axes"] = copy.deepcopy(data["axes"]) | {axis: value}
    with pytest.raises(ValueError, match=message) as err:
        spec.from_dict(data)
    assert "\n" not in str(err.value)


# --------------------------------------------------------------------------- the draws


@pytest.mark.usefixtures("toy_registered")
def test_draws_lie_in_their_bounds_and_are_reproducible():
    s = drawn_spec()
    ids = np.arange(s.n_rollouts)
    cells = grid.cells(s, ids)
    for axis, dist in s.drawn.items():
        values = cells[axis]
        assert np.all((values >= dist.low) & (values <= dist.high))
        assert len(np.unique(values)) == len(values)  # one draw per rollout
        assert np.array_equal(values, grid.draw(s.seed, axis, dist, ids))
        # Six significant digits: the value printed is the value simulated.
        assert all(float(f"{v:.6g}") == v for v in values)
    # Each axis its own stream: the direction's u is not the onset's u.
    u_dir = (cells["push_direction_deg"] + 60.0) / 120.0
    u_onset = cells["push_onset_s"] - 0.5
    assert np.max(np.abs(u_dir - u_onset)) > 0.1
    # A rollout's draw is that of its id alone, in any subset and order.
    some = np.array([37, 2, 70, 2])
    assert np.array_equal(grid.cells(s, some)["push_onset_s"], cells["push_onset_s"][some])
    # Another seed, other draws.
    other = spec.from_dict({**drawn_data(), "seed": 1})
    assert not np.array_equal(grid.cells(other, ids)["push_onset_s"], cells["push_onset_s"])


def test_uniform_draws_cover_the_range_evenly():
    dist = spec.Uniform(-60.0, 60.0)
    values = grid.draw(0, "push_direction_deg", dist, np.arange(20000))
    counts = np.histogram(values, bins=10, range=(-60, 60))[0]
    # 2000 expected per bin; 5 standard deviations of a binomial(20000, 0.1) is 212.
    assert np.all(np.abs(counts - 2000) < 212)


@pytest.fixture
def two_runs(tmp_path, toy_registered):  # noqa: F811 (the fixture it needs)
    """The drawn spec run at batch sizes 7 and 16 (so chunks split differently)."""
    runs = {}
    for batch in (7, 16):
        runs[batch] = tmp_path / f"batch{batch}"
        engine.run(
            spec.from_dict({**drawn_data(), "batch_size": batch}), runs[batch], progress=False
        )
    return runs


@pytest.mark.slow
def test_two_batch_sizes_give_identical_draws_and_rows(two_runs):
    a, b = (store.read_csv(two_runs[n] / store.ROLLOUTS_FILE) for n in (7, 16))
    assert (two_runs[7] / store.ROLLOUTS_FILE).read_bytes() == (
        two_runs[16] / store.ROLLOUTS_FILE
    ).read_bytes()
    assert np.array_equal(a["push_onset_s"], b["push_onset_s"])
    assert (two_runs[7] / store.GRID_FILE).read_bytes() == (
        two_runs[16] / store.GRID_FILE
    ).read_bytes()


@pytest.mark.slow
def test_rollouts_csv_holds_the_drawn_values(two_runs):
    s = store.read_spec(two_runs[7])
    rows = store.read_csv(two_runs[7] / store.ROLLOUTS_FILE)
    for axis, dist in s.drawn.items():
        assert rows[axis].dtype == np.float64
        assert np.array_equal(rows[axis], grid.draw(s.seed, axis, dist, rows["rollout_id"]))
    assert set(rows["push_force_n"].tolist()) == {0.0, 100.0, 200.0}  # the grid's values


def test_grid_csv_aggregates_over_the_drawn_axes(two_runs):
    s = store.read_spec(two_runs[7])
    cells = store.read_grid(two_runs[7], s)
    rows = store.read_csv(two_runs[7] / store.ROLLOUTS_FILE)
    # One row per strategy and grid cell, the drawn columns holding the distribution's text.
    assert len(cells["n"]) == 2 * 3 * 2 and np.all(cells["n"] == 6)
    assert set(cells["push_direction_deg"].tolist()) == {"uniform(-60, 60)"}
    assert set(cells["push_onset_s"].tolist()) == {"uniform(0.5, 1.5)"}
    for i in range(len(cells["n"])):  # k against the rollouts, counted independently
        mine = (
            (rows["strategy"] == cells["strategy"][i])
            & (rows["push_force_n"] == cells["push_force_n"][i])
            & (rows["gap_width_m"] == cells["gap_width_m"][i])
        )
        assert cells["k"][i] == int(np.sum(rows["success"][mine])) and mine.sum() == 6
    # The same aggregation without a spec groups by the drawn values: one rollout a row.
    assert len(engine.grid_table(rows)["n"]) == len(rows["rollout_id"])


@pytest.mark.slow
def test_plot_writes_the_binned_figures_and_the_summary(two_runs):
    run = two_runs[16]
    written = {p.name for p in sweep_figures.plot_run(run)}
    assert {
        "success.png",
        "vs-full.png",
        "capture.png",
        "success-vs-push_direction_deg.png",
        "success-vs-push_direction_deg.csv",
        "success-vs-push_onset_s.png",
        "success-vs-onset-phase.png",
        "success-vs-onset-phase.csv",
    } <= written
    rows = store.read_csv(run / store.ROLLOUTS_FILE)
    table = store.read_csv(run / store.FIGURES_DIR / "success-vs-push_direction_deg.csv")
    assert set(table["panel"].tolist()) == {"every push force", "0 N", "100 N", "200 N"}
    every = table["panel"] == "every push force"
    assert int(table["n"][every].sum()) == len(rows["rollout_id"])
    assert int(table["k"][every].sum()) == int(rows["success"].sum())
    for force in (0, 100, 200):
        mine = table["panel"] == f"{force} N"
        assert int(table["n"][mine].sum()) == int(np.sum(rows["push_force_n"] == force))
    phase = store.read_csv(run / store.FIGURES_DIR / "success-vs-onset-phase.csv")
    assert phase["bin_low"].min() == 0.0 and phase["bin_high"].max() == 1.0
    # Toy gait: first lift-off at 0.5 s, so no onset in [0.5, 1.5] comes before it.
    assert int(phase["n"][phase["panel"] == "every push force"].sum()) == len(rows["rollout_id"])
    text = summary.write(run).read_text()
    assert "uniform(-60, 60) deg at uniform(0.5, 1.5) s for 0.1 s" in text


@pytest.mark.slow
@pytest.mark.usefixtures("toy_registered")
def test_a_drawn_force_is_one_row_of_the_maps(tmp_path):
    data = drawn_data(
        push_force_n={"uniform": [0, 300]}, push_direction_deg=[0.0], push_onset_s=[1.0]
    )
    run = tmp_path / "run"
    engine.run(spec.from_dict(data), run, progress=False)
    names = {p.name for p in sweep_figures.plot_run(run)}
    assert {"success.png", "capture.png", "success-vs-push_force_n.png"} <= names
    assert "success-vs-onset-phase.png" not in names  # the onset is not drawn
    table = store.read_csv(run / store.FIGURES_DIR / "success-vs-push_force_n.csv")
    assert set(table["panel"].tolist()) == {"every rollout"}
    text = summary.write(run).read_text()
    assert "The push force is drawn per rollout (uniform(0, 300) N)" in text


# --------------------------------------------------------------------------- bins and phases


def test_binned_counts_match_a_loop_over_the_rollouts():
    rng = np.random.default_rng(3)
    values = rng.uniform(-1.0, 1.0, 500)
    values[:3] = [-1.0, 1.0, 0.0]  # both ends and an inner edge
    success = rng.uniform(size=500) < 0.5 + 0.4 * values
    strategy = rng.choice(["a", "b"], 500)
    edges = np.linspace(-1.0, 1.0, 5)
    table = drawn.binned(values, success, strategy, ("a", "b"), edges)
    for row in range(len(table["n"])):
        lo, hi = table["bin_low"][row], table["bin_high"][row]
        last = hi == edges[-1]
        inside = (values >= lo) & ((values <= hi) if last else (values < hi))
        mine = inside & (strategy == table["strategy"][row])
        assert table["n"][row] == mine.sum() and table["k"][row] == success[mine].sum()
    assert table["n"].sum() == 500
    low, high = stats.wilson_interval(table["k"], table["n"])
    assert np.array_equal(low, table["success_ci_low"], equal_nan=True)
    assert np.all(table["success_ci_low"] <= table["success_rate"])


def test_onset_phase_counts_from_the_first_lift_off():
    # initial shift 0.5 s, steps of 0.6 s single + 0.1 s double support.
    onset = np.array([0.2, 0.5, 0.8, 1.1, 1.25, 1.55, 2.3])
    phase = drawn.onset_phase(onset, 0.5, 0.6, 0.1)
    expected = [np.nan, 0.0, 0.3 / 0.7, 0.6 / 0.7, 0.05 / 0.7, 0.5, 0.4 / 0.7]
    np.testing.assert_allclose(phase, expected, atol=1e-12)
    with pytest.raises(ValueError, match="single_support_s"):
        drawn.onset_phase(onset, 0.0, 0.0, 0.0)


def test_bins_grow_with_the_rollouts():
    assert drawn.n_bins(12) == drawn.MIN_BINS and drawn.n_bins(10**6) == drawn.MAX_BINS
    assert drawn.n_bins(150) == 5


def test_the_backends_tell_their_nominal_step_timing():
    from gaitlab.sweep import backend_lipm, backend_mjx

    s = spec.from_dict({**drawn_data(), "sim": "lipm"})
    assert backend_lipm.gait_timing(s) == (0.0, 0.7, 0.0)
    mjx = spec.from_dict({**drawn_data(), "sim": "mjx", "controller": {"preset": "map"}})
    assert backend_mjx.gait_timing(mjx) == pytest.approx((0.5, 0.6, 0.1))
