"""Figures rebuilt from a results folder, and the cell-by-cell comparison of two runs."""

import re

import numpy as np
import pytest
from toy_backend import tiny_spec, toy_registered  # noqa: F401 (a fixture)

from gaitlab.analysis import summary, sweep_figures
from gaitlab.bench import figures as bench_figures
from gaitlab.bench import step as bench_step
from gaitlab.cli import app as cli
from gaitlab.sweep import backends, engine, spec, stats, store

pytestmark = pytest.mark.usefixtures("toy_registered")
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two toy runs of the same grid with two push onsets (seeds 0 and 1), one sharing only
    strategy `none` with them, and one sharing nothing."""
    axes = {**tiny_spec()["axes"], "push_onset_s": [0.5, 1.0]}
    out = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(backends.BACKENDS, "toy", "toy_backend")
        for name, overrides in (
            ("a", {}),
            ("b", {"seed": 1}),
            ("other", {"strategies": ["none", "position"]}),
            ("elsewhere", {"strategies": ["position"]}),
        ):
            out[name] = tmp_path_factory.mktemp(name)
            engine.run(
                spec.from_dict(tiny_spec(axes=axes, batch_size=48, **overrides)),
                out[name],
                progress=False,
            )
    return out


@pytest.mark.slow
def test_plot_run_writes_every_figure(runs):
    written = sweep_figures.plot_run(runs["a"])
    names = sorted(p.name for p in written)
    assert names == sorted(
        [
            "success-dir0-at0.5s-for0.1s.png",
            "success-dir0-at1s-for0.1s.png",
            "vs-full-dir0-at0.5s-for0.1s.png",
            "vs-full-dir0-at1s-for0.1s.png",
            "capture.png",
            "landings.png",
        ]
    )
    for path in written:
        assert path.parent == runs["a"] / store.FIGURES_DIR
        assert path.read_bytes().startswith(PNG) and path.stat().st_size > 10_000


@pytest.mark.slow
def test_a_run_committed_with_gzipped_rollouts_still_plots(runs, tmp_path):
    import gzip
    import shutil

    packed = tmp_path / "packed"
    shutil.copytree(runs["a"], packed)
    csv_path = packed / store.ROLLOUTS_FILE
    with open(csv_path, "rb") as f, gzip.open(packed / "rollouts.csv.gz", "wb") as g:
        shutil.copyfileobj(f, g)
    original = store.read_csv(csv_path)
    csv_path.unlink()
    assert store.rollouts_path(packed).name == "rollouts.csv.gz"
    again = store.read_csv(store.rollouts_path(packed))
    assert again.keys() == original.keys()
    for name in original:
        np.testing.assert_array_equal(again[name], original[name])
    assert len(sweep_figures.plot_run(packed)) == 6


@pytest.mark.slow
def test_without_full_there_is_no_difference_map(runs):
    names = {p.name for p in sweep_figures.plot_run(runs["other"])}
    assert not any(name.startswith("vs-full") for name in names)
    assert "success-dir0-at1s-for0.1s.png" in names


@pytest.mark.slow
def test_compare_two_runs_cell_by_cell(runs, capsys):
    cli.main(["plot", str(runs["a"]), "--compare", str(runs["b"])])
    printed = capsys.readouterr().out
    csv_path = runs["a"] / store.FIGURES_DIR / f"compare-{runs['b'].name}.csv"
    assert f"wrote {csv_path}" in printed
    assert "no rollout-by-rollout agreement: " in printed and "seed 0, " in printed
    table = store.read_csv(csv_path)
    a = store.read_csv(runs["a"] / store.GRID_FILE)
    b = store.read_csv(runs["b"] / store.GRID_FILE)
    assert len(table["difference"]) == len(a["n"]) == 36
    np.testing.assert_allclose(table["difference"], a["success_rate"] - b["success_rate"])
    assert table["difference"].any()  # another seed: other noise, other outcomes
    same = (table["success_ci_high_a"] >= table["success_ci_low_b"]) & (
        table["success_ci_high_b"] >= table["success_ci_low_a"]
    )
    assert np.array_equal(table["intervals_disjoint"], ~same)
    pngs = sorted(runs["a"].glob(f"figures/compare-{runs['b'].name}-*.png"))
    assert len(pngs) == 2 and all(p.read_bytes().startswith(PNG) for p in pngs)


@pytest.mark.slow
def test_compare_of_a_run_with_itself_is_zero(runs):
    sweep_figures.plot_compare(runs["b"], runs["b"])
    csv_path = runs["b"] / store.FIGURES_DIR / f"compare-{runs['b'].name}.csv"
    table = store.read_csv(csv_path)
    assert np.all(table["difference"] == 0.0) and not table["intervals_disjoint"].any()


@pytest.mark.slow
def test_compare_over_the_cells_both_runs_hold(runs):
    written = sweep_figures.plot_compare(runs["a"], runs["other"])
    table = store.read_csv(written[0])
    assert len(table["difference"]) == 18 and set(table["strategy"]) == {"none"}
    a = store.read_csv(runs["a"] / store.GRID_FILE)
    other = store.read_csv(runs["other"] / store.GRID_FILE)
    rate = {}
    for name, grid in (("a", a), ("other", other)):
        for i in np.flatnonzero(grid["strategy"] == "none"):
            key = tuple(grid[k][i] for k in engine.GRID_KEYS)
            rate[name, key] = grid["success_rate"][i]
    for i in range(18):
        key = tuple(table[k][i] for k in engine.GRID_KEYS)
        assert table["difference"][i] == rate["a", key] - rate["other", key]
    assert len(written) == 3 and all(p.read_bytes().startswith(PNG) for p in written[1:])


@pytest.mark.slow
def test_compare_needs_a_shared_cell(runs):
    with pytest.raises(
        ValueError, match=re.escape(f"compare: {runs['a']} and {runs['elsewhere']} share no cell")
    ):
        sweep_figures.plot_compare(runs["a"], runs["elsewhere"])


def test_bench_step_figure_takes_each_axis_at_the_base_configuration(tmp_path):

    base = dict(
        batch=16384,
        stones=16,
        solver_iterations=4,
        contact_cap=16,
        raw_steps_per_s=2e6,
        pipeline_steps_per_s=1.8e6,
        pipeline_over_raw=0.9,
    )
    rows = (
        [base]
        + [dict(base, batch=b) for b in (1024, 4096)]
        + [dict(base, stones=k) for k in (8, 32)]
        + [dict(base, contact_cap=-1, batch=1024), dict(base, contact_cap=-1)]
    )
    assert [r["batch"] for r in bench_figures._along(rows, "batch")] == [1024, 4096, 16384]
    assert [r["stones"] for r in bench_figures._along(rows, "stones")] == [8, 16, 32]
    assert len(bench_figures._along(rows, "solver_iterations")) == 1  # no panel
    assert [r["contact_cap"] for r in bench_figures._along(rows, "contact_cap")] == [16, -1]
    cpu = [dict(base, batch=b) for b in (16, 64, 256)] + [dict(base, batch=256, stones=8)]
    assert [r["stones"] for r in bench_figures._along(cpu, "stones")] == [8, 16]  # base: last batch
    path = bench_figures.plot_step(dict(device="test", rows=rows), tmp_path / "step.png")
    assert path.stat().st_size > 10_000


def test_bench_step_breakdown_adds_up_to_the_pipeline_step():

    row = dict(
        raw_steps_per_s=1e6,
        raw_state_only_steps_per_s=1.25e6,
        controller_steps_per_s=2e7,
        pipeline_steps_per_s=1e9 / 1100,
    )
    parts = bench_step.breakdown_ns(row)
    assert [name for name, _ in parts] == [
        "raw mjx.step, sensors dropped (a0)",
        "the model's sensors (a) - (a0)",
        "controller alone (b)",
        "rest of the step: push, failure checks, statistics, freeze",
    ]
    assert [ns for _, ns in parts] == pytest.approx([800.0, 200.0, 50.0, 50.0])
    # Rows before (a0) was timed; a pipeline timed faster than its parts: nothing negative.
    old = dict(raw_steps_per_s=1e6, controller_steps_per_s=2e7, pipeline_steps_per_s=1.01e6)
    assert [ns for _, ns in bench_step.breakdown_ns(old)] == pytest.approx([1000.0, 50.0, 0.0])


def test_bench_step_figure_of_one_row_shows_its_breakdown(tmp_path):

    row = dict(
        batch=16384,
        stones=16,
        solver_iterations=4,
        contact_cap=16,
        raw_steps_per_s=1.46e6,
        raw_state_only_steps_per_s=1.57e6,
        controller_steps_per_s=2.6e7,
        pipeline_steps_per_s=1.35e6,
        pipeline_over_raw=0.92,
    )
    path = bench_figures.plot_step(dict(device="test", rows=[row]), tmp_path / "one.png")
    assert path.stat().st_size > 10_000


@pytest.mark.slow
def test_summary_counts_each_strategy_per_push(runs, capsys):
    cli.main(["plot", str(runs["a"])])
    assert f"wrote {runs['a'] / summary.FILE}" in capsys.readouterr().out
    text = (runs["a"] / summary.FILE).read_text()
    cells = store.read_csv(runs["a"] / store.GRID_FILE)
    for onset in (0.5, 1.0):
        section = text.split(f"at {onset:g} s")[1].split("## ")[0]
        for s in ("none", "full"):
            mine = (cells["strategy"] == s) & (cells["push_onset_s"] == onset)
            assert f"| {s} | {cells['k'][mine].sum()}/{cells['n'][mine].sum()} |" in section
        assert section.count("| 0.1 | ") == 1 and "| none | " in section.split("`full`")[1]


def test_withstood_force_is_the_last_force_of_the_unbroken_run():
    forces = np.array([300.0, 0.0, 200.0, 100.0])  # any order
    assert summary.withstood_force(forces, [1.0, 1.0, 0.5, 0.95]) == 100.0
    assert summary.withstood_force(forces, [1.0, 1.0, 0.9, 0.95]) == 300.0
    assert np.isnan(summary.withstood_force(forces, [1.0, 0.8, 1.0, 1.0]))


def test_summary_against_full_counts_disjoint_cells():
    sp = spec.from_dict(
        tiny_spec(axes={**tiny_spec()["axes"], "push_force_n": [0.0, 100.0], "gap_width_m": [0.1]})
    )
    k = {"none": [0, 10], "full": [10, 10]}
    cells = {
        key: []
        for key in (
            "strategy",
            "push_force_n",
            "gap_width_m",
            "push_direction_deg",
            "push_onset_s",
            "push_duration_s",
            "n",
            "k",
        )
    }
    for s in ("none", "full"):
        for force, ks in zip((0.0, 100.0), k[s]):
            for key, v in zip(cells, (s, force, 0.1, 0.0, 1.0, 0.1, 10, ks)):
                cells[key].append(v)
    cells = {key: np.asarray(v) for key, v in cells.items()}
    cells["success_rate"] = cells["k"] / cells["n"]
    cells["success_ci_low"], cells["success_ci_high"] = stats.wilson_interval(
        cells["k"], cells["n"]
    )
    text = summary.summarize(sp, cells)
    assert "| none | 0 | 1 | -0.500 |" in text
    assert "| 0.1 | - | 100 |" in text
