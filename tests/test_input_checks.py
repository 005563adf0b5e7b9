"""Bad inputs to sweeps and to the readers of results folders: one line naming the input and
what is allowed (exit status 2 from the command line), before anything is written."""

import os
import pathlib
import re
import shutil

import numpy as np
import pytest
import toy_backend
from toy_backend import tiny_spec, toy_registered  # noqa: F401 (a fixture)

from gaitlab import errors
from gaitlab.analysis import agreement, summary, sweep_figures
from gaitlab.cli import app as cli
from gaitlab.sweep import backends, batch_memory, engine, spec, store

pytestmark = pytest.mark.usefixtures("toy_registered")


def tiny(**overrides) -> spec.SweepSpec:
    return spec.from_dict(tiny_spec(**overrides))


def one_line_exit(capsys, argv) -> str:
    """The error line of `gaitlab ARGV`, which must exit with status 2."""
    with pytest.raises(SystemExit) as exit_info:
        cli.main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    return err


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> pathlib.Path:
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(backends.BACKENDS, "toy", "toy_backend")
        out = tmp_path_factory.mktemp("finished")
        engine.run(tiny(), out, progress=False)
    return out


@pytest.fixture
def copy(finished, tmp_path) -> pathlib.Path:
    """A copy of the finished run to break."""
    return pathlib.Path(shutil.copytree(finished, tmp_path / "run"))


# --------------------------------------------------------------------------- paths


def test_a_spec_path_that_is_a_folder(tmp_path, capsys):
    with pytest.raises(
        errors.GaitlabError, match=re.escape(f"{tmp_path}: a folder, expected a spec file")
    ):
        spec.load(tmp_path)
    err = one_line_exit(capsys, ["sweep", str(tmp_path), "--out", str(tmp_path / "out")])
    assert f"gaitlab sweep: error: {tmp_path}: a folder" in err
    assert not (tmp_path / "out").exists()


def test_an_out_that_is_a_file(tmp_path):
    out = tmp_path / "results.txt"
    out.write_text("mine")
    with pytest.raises(
        errors.GaitlabError, match=re.escape(f"out: {out} is a file; expected a results folder")
    ):
        engine.run(tiny(), out, progress=False)
    assert out.read_text() == "mine" and not toy_backend.calls


def test_a_read_only_results_folder_is_refused_up_front(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    out.chmod(0o555)
    try:
        if os.access(out, os.W_OK):
            pytest.skip("chmod does not keep this user (root) from writing")
        with pytest.raises(
            errors.GaitlabError, match=re.escape(f"out: {out} is not writable (Permission denied)")
        ):
            engine.run(tiny(), out, progress=False)
        assert not toy_backend.calls and not list(out.iterdir())
    finally:
        out.chmod(0o755)


def test_a_folder_no_file_can_be_made_in_is_refused_up_front(tmp_path, monkeypatch):
    """As a read-only file system refuses even root: the probe file cannot be made."""
    (tmp_path / "run").mkdir()

    def refuse(self, *args, **kwargs):
        raise OSError(30, "Read-only file system")

    monkeypatch.setattr(pathlib.Path, "touch", refuse)
    with pytest.raises(
        errors.GaitlabError,
        match=re.escape(
            f"out: {tmp_path / 'run'} is not writable (Read-only file system); make it writable "
            "or choose another --out"
        ),
    ):
        engine.run(tiny(), tmp_path / "run", progress=False)
    assert not toy_backend.calls and not list((tmp_path / "run").iterdir())


# --------------------------------------------------------------------------- spec values


@pytest.mark.parametrize(
    "overrides, message",
    [
        (
            {"episode_s": 1e7},
            "episode_s: must be > 0 and <= 1000 s (tick counts are int32), got 1e+07",
        ),
        (
            {"axes": {**tiny_spec()["axes"], "push_force_n": [0.0, 1e300]}},
            "axes.push_force_n[1]: must fit float32 (|value| <= 3.4e+38), got 1e+300",
        ),
        (
            {"axes": {**tiny_spec()["axes"], "push_force_n": [0.0, 2e5]}},
            "axes.push_force_n: every value must be <= 100000 N, got 200000",
        ),
        (
            {"axes": {**tiny_spec()["axes"], "gap_width_m": [0.1, 50.0]}},
            "axes.gap_width_m: every value must be <= 10 m, got 50",
        ),
        (
            {"sim": "mjx", "controller": {"com_height_m": 1e300}},
            "controller.com_height_m: must fit float32",
        ),
        (
            {"sim": "lipm", "mjx": {"stones": 8}},
            "mjx: only the mjx backend has a scene and solver "
            "to set (sim = 'lipm'); remove the [mjx] table",
        ),
        (
            {"terrain": {"kind": "ditch", "width_m": "wide"}},
            "terrain.width_m: expected a number, got 'wide' (str)",
        ),
        (
            {"terrain": {"kind": "field", "lateral_jitter_m": -5}},
            "terrain.lateral_jitter_m: must be >= 0, got -5",
        ),
        ({"terrain": {"kind": "field", "max_yaw_rad": -0.1}}, "terrain.max_yaw_rad: must be >= 0"),
        (
            {"terrain": {"kind": "field", "length_range_m": [0.3]}},
            "terrain.length_range_m: expected [low, high], two numbers, got [0.3]",
        ),
        (
            {"terrain": {"kind": "field", "width_range_m": [0.3, "x"]}},
            "terrain.width_range_m[1]: expected a number, got 'x' (str)",
        ),
        (
            {"terrain": {"kind": "field", "width_range_m": [0.4, 0.3]}},
            "terrain.width_range_m: need low <= high, got [0.4, 0.3]",
        ),
        (
            {"terrain": {"kind": "path", "n_stones": 2.5}},
            "terrain.n_stones: expected an integer, got 2.5 (float)",
        ),
        (
            {"terrain": {"kind": "merged", "joint_m": True}},
            "terrain.joint_m: expected a number, got True (bool)",
        ),
        (
            {"terrain": {"kind": "ditch", "width_m": 1e6}},
            "terrain.width_m: must be at most 1000 m in size, got 1000000.0",
        ),
    ],
)
def test_spec_values_out_of_range_name_the_field_and_the_bound(overrides, message):
    with pytest.raises(errors.GaitlabError, match=re.escape(message)):
        spec.from_dict(tiny_spec(**overrides))


def test_heights_may_be_negative_and_generator_checks_keep_their_words():
    below = tiny(terrain={"kind": "path", "top_height_m": -0.2})
    assert dict(below.terrain)["top_height_m"] == -0.2
    with pytest.raises(
        errors.GaitlabError,
        match=re.escape("terrain.width_m: must be a finite number > 0, got -1.0"),
    ):
        tiny(terrain={"kind": "ditch", "width_m": -1.0})


# --------------------------------------------------------------------------- batch size


def test_a_batch_size_above_the_rollouts_is_lowered_to_them(tmp_path):
    with pytest.warns(
        UserWarning,
        match=re.escape(
            "batch_size: 4096 is more than the sweep's 72 rollouts; running batches of 72"
        ),
    ):
        manifest = engine.run(tiny(batch_size=4096), tmp_path, progress=False)
    assert manifest["batch_size"] == 72 and manifest["timing"]["padding_rows"] == 0
    assert [len(c) for c in toy_backend.calls] == [72]
    assert store.finished_ranges(tmp_path) == [(0, 72)]


def test_rates_count_valid_rollouts_and_name_the_padding(tmp_path):
    manifest = engine.run(tiny(batch_size=5), tmp_path, progress=False)  # 15 calls, 3 padded
    t = manifest["timing"]
    assert t["padding_rows"] == 3
    assert t["rollouts_per_s"] == pytest.approx(67 / (t["run_s"] - t["first_call_s"]))
    assert "(3 padding rows not counted)" in engine.describe(manifest, tmp_path)


def test_a_batch_that_does_not_fit_in_memory_is_refused_before_allocating(tmp_path, monkeypatch):
    monkeypatch.setattr(batch_memory, "available_bytes", lambda: {"host": 4096, "device": None})
    with pytest.raises(
        errors.GaitlabError,
        match=re.escape(
            "batch_size: 16 rollouts per call need about 1.53e-05 GiB of host memory (1024 B a "
            "rollout for sim = 'toy'), more than the 3.81e-06 GiB here; use a batch_size of at "
            "most 4"
        ),
    ):
        engine.run(tiny(), tmp_path / "run", progress=False)
    assert not (tmp_path / "run").exists() and not toy_backend.calls


def test_a_batch_of_1e8_pendulum_rollouts_is_refused_here(tmp_path):
    huge = spec.from_dict(
        {
            **tiny_spec(),
            "sim": "lipm",
            "replicates": 10**8,
            "strategies": ["full"],
            "batch_size": 10**8,
            "axes": {**tiny_spec()["axes"], "push_force_n": [0.0], "gap_width_m": [0.2]},
        }
    )
    with pytest.raises(
        errors.GaitlabError,
        match=r"batch_size: 100000000 rollouts per call need "
        r"about 7\d\d GiB of host memory",
    ):
        engine.run(huge, tmp_path / "run", progress=False)
    assert not (tmp_path / "run").exists()


# --------------------------------------------------------------------------- readers


def test_plot_of_a_file_or_a_missing_folder(tmp_path, capsys):
    path = tmp_path / "notes.txt"
    path.write_text("x")
    with pytest.raises(
        errors.GaitlabError, match=re.escape(f"{path}: a file, not a results folder")
    ):
        sweep_figures.plot_run(path)
    assert "gaitlab plot: error: " in one_line_exit(capsys, ["plot", str(path)])
    with pytest.raises(
        errors.GaitlabError, match=re.escape(f"{tmp_path / 'gone'}: no such results folder")
    ):
        summary.write(tmp_path / "gone")
    with pytest.raises(
        errors.GaitlabError,
        match=re.escape(f"{tmp_path / store.SPEC_FILE}: no such file; {tmp_path} is not a sweep's"),
    ):
        sweep_figures.plot_run(tmp_path)


@pytest.mark.parametrize("name", [store.GRID_FILE, store.ROLLOUTS_FILE])
def test_a_folder_without_a_table(copy, capsys, name):
    (copy / name).unlink()
    for read in (sweep_figures.plot_run, summary.write):
        with pytest.raises(errors.GaitlabError, match=re.escape(f"{copy / name}: no such file")):
            read(copy)
    assert str(copy / name) in one_line_exit(capsys, ["plot", str(copy)])


def _cut_mid_row(path):
    text = path.read_text()
    path.write_text(text[: len(text) // 2])


def _row_lacks_fields(path):
    lines = path.read_text().splitlines(keepends=True)
    lines[5] = lines[5].rsplit(",", 2)[0] + "\n"
    path.write_text("".join(lines))


@pytest.mark.parametrize(
    "cut, why",
    [(_cut_mid_row, "cut short (its last row has no line end)"), (_row_lacks_fields, "row 5 has ")],
)
@pytest.mark.parametrize("name", [store.GRID_FILE, store.ROLLOUTS_FILE])
def test_a_table_cut_short(copy, name, cut, why):
    cut(copy / name)
    with pytest.raises(errors.GaitlabError, match=re.escape(f"{copy / name}: {why}")):
        sweep_figures.plot_run(copy)


def test_a_header_only_rollouts_table_is_not_summarized(copy):
    path = copy / store.ROLLOUTS_FILE
    path.write_text(path.read_text().splitlines()[0] + "\n")
    with pytest.raises(
        errors.GaitlabError, match=re.escape(f"{path}: holds 0 rollouts, grid.csv and the spec 72")
    ):
        summary.write(copy)
    with pytest.raises(errors.GaitlabError, match=re.escape(f"{path}: rollouts: ids 0-71 missing")):
        sweep_figures.plot_run(copy)


def test_a_rollouts_table_that_repeats_a_rollout(copy):
    path = copy / store.ROLLOUTS_FILE
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:3] + lines[2:-1]))  # row of id 1 twice, 71 gone
    with pytest.raises(
        errors.GaitlabError,
        match=re.escape(f"{path}: rollouts: ids 1 more than once, ids 71 missing"),
    ):
        sweep_figures.plot_run(copy)


# --------------------------------------------------------------------------- comparisons


def test_agreement_of_runs_without_contact_columns():
    n = 3
    table = {k: np.zeros(n) for k in engine.GRID_KEYS}
    table.update(
        strategy=np.array(["full"] * n),
        replicate=np.zeros(n, np.int64),
        rollout_id=np.arange(n),
        outcome=np.array(["success"] * n),
        success=np.ones(n, bool),
        failure_time_s=np.full(n, np.nan),
        first_landing_x_m=np.zeros(n),
        first_landing_y_m=np.zeros(n),
    )
    agree = agreement.agreement(table, table)
    assert agree["paired"] == 3 and agree["contact_ticks"] == [None, None]
    assert "contact-ticks" not in agreement.describe(agree, "a", "b")


@pytest.mark.slow
def test_compare_two_pendulum_runs(tmp_path, capsys):
    lipm = {
        **tiny_spec(),
        "sim": "lipm",
        "strategies": ["full"],
        "replicates": 4,
        "episode_s": 2.0,
        "batch_size": 8,
        "axes": {**tiny_spec()["axes"], "push_force_n": [0.0, 800.0], "gap_width_m": [0.3]},
    }
    a, b = tmp_path / "a", tmp_path / "b"
    engine.run(spec.from_dict(lipm), a, progress=False)
    engine.run(spec.from_dict({**lipm, "scenario": "again"}), b, progress=False)
    cli.main(["plot", str(a), "--compare", str(b)])
    printed = capsys.readouterr().out
    assert "a against b: 8 rollouts paired" in printed and "same outcome: 8 of 8" in printed
    assert "contact-ticks" not in printed
    assert f"wrote {a / store.FIGURES_DIR / 'compare-b.txt'}" in printed
