"""The sweep engine on a toy backend: grid, determinism, batch-size independence, resume, tables."""

import itertools
import json
import os
import pathlib
import re
import subprocess
import sys

import jax
import numpy as np
import pytest
import toy_backend
from hypothesis import given
from hypothesis import strategies as st
from toy_backend import interrupt, tiny_spec, toy_registered  # noqa: F401 (a fixture)

from gaitlab import provenance
from gaitlab.cli import app as cli
from gaitlab.sim import outcomes
from gaitlab.sweep import backends, engine, grid, spec, store

pytestmark = pytest.mark.usefixtures("toy_registered")
TESTS = pathlib.Path(__file__).resolve().parent


def tiny(**overrides) -> spec.SweepSpec:
    return spec.from_dict(tiny_spec(**overrides))


def rollouts_csv(run_dir) -> bytes:
    return (pathlib.Path(run_dir) / store.ROLLOUTS_FILE).read_bytes()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """One uninterrupted run of the tiny spec (batch 16) that other tests compare with."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(backends.BACKENDS, "toy", "toy_backend")
        out = tmp_path_factory.mktemp("reference")
        manifest = engine.run(tiny(), out, progress=False)
    return out, manifest


# --------------------------------------------------------------------------- grid


def test_rollout_ids_enumerate_the_cartesian_product_with_replicates_fastest():
    s = tiny(
        axes=dict(
            push_force_n=[0.0, 100.0],
            gap_width_m=[0.1, 0.3, 0.5],
            push_direction_deg=[0.0, 90.0],
            push_onset_s=[1.0],
            push_duration_s=[0.1],
        )
    )
    cells = grid.cells(s, np.arange(s.n_rollouts))
    seen = list(
        zip(
            cells["push_force_n"],
            cells["gap_width_m"],
            cells["push_direction_deg"],
            cells["strategy"],
            cells["replicate"],
        )
    )
    expected = list(itertools.product([0.0, 100.0], [0.1, 0.3, 0.5], [0.0, 90.0], [0, 4], range(4)))
    assert seen == expected and s.n_rollouts == 96
    assert all(cells[name].dtype == dtype for name, dtype in backends.CELL_COLUMNS.items())
    some = np.array([95, 3, 40])
    assert grid.cells(s, some)["gap_width_m"].tolist() == cells["gap_width_m"][some].tolist()
    with pytest.raises(ValueError, match=re.escape("rollout_id: must lie in [0, 96)")):
        grid.cells(s, np.array([96]))


def test_padding_repeats_the_last_row_and_marks_it_invalid():
    cells = grid.cells(tiny(), np.arange(10, 13))
    padded = grid.pad(cells, 5)
    assert padded["rollout_id"].tolist() == [10, 11, 12, 12, 12]
    assert padded["valid"].tolist() == [True, True, True, False, False]
    with pytest.raises(ValueError, match="batch: needs 1 to batch_size = 2 rows, got 3"):
        grid.pad(cells, 2)


def test_rollout_key_is_fold_in_of_the_seed():
    key = grid.rollout_key(7, 12)
    assert np.array_equal(key, jax.random.fold_in(jax.random.PRNGKey(7), 12))
    keys = jax.vmap(grid.rollout_key, in_axes=(None, 0))(7, np.arange(3))
    assert np.array_equal(keys[2], jax.random.fold_in(jax.random.PRNGKey(7), 2))


@given(st.integers(1, 60), st.integers(1, 9), st.lists(st.booleans(), min_size=1, max_size=12))
def test_missing_ranges_cover_the_rest_once(n, batch_size, pattern):
    # finished ranges: a pattern of done/not-done blocks of 5 ids
    finished = [
        (a, min(a + 5, n)) for i, a in enumerate(range(0, n, 5)) if pattern[i % len(pattern)]
    ]
    todo = store.missing_ranges(n, finished, batch_size)
    ids = sorted(i for a, b in finished + todo for i in range(a, b))
    assert ids == list(range(n))
    assert all(0 < b - a <= batch_size for a, b in todo)


# --------------------------------------------------------------------------- runs


def test_same_spec_twice_gives_the_same_table(reference, tmp_path):
    out, _ = reference
    first = engine.run(tiny(), tmp_path / "again", progress=False)
    assert rollouts_csv(tmp_path / "again") == rollouts_csv(out)
    toy_backend.calls.clear()
    assert engine.run(tiny(), tmp_path / "again", progress=False) == first  # finished: kept
    assert not toy_backend.calls


def test_results_do_not_depend_on_batch_size(reference, tmp_path):
    out, _ = reference
    engine.run(tiny(batch_size=5), tmp_path / "b5", progress=False)  # 15 calls, the last padded
    assert rollouts_csv(tmp_path / "b5") == rollouts_csv(out)
    assert sorted(np.concatenate(toy_backend.calls).tolist()) == list(range(72))


def test_tables_and_manifest(reference):
    out, manifest = reference
    rows = store.read_csv(out / store.ROLLOUTS_FILE)
    assert list(rows)[:13] == list(engine.ROLLOUT_COLUMNS)
    assert rows["rollout_id"].tolist() == list(range(72))
    assert set(rows["strategy"]) == {"none", "full"}
    assert np.array_equal(rows["success"], rows["outcome"] == "success")
    assert np.array_equal(rows["outcome"], [outcomes.NAMES[c] for c in rows["outcome_code"]])
    assert np.array_equal(np.isnan(rows["failure_time_s"]), rows["success"])
    assert {"steps_to_recover", "max_cog_torque_nm", "case_counts_f", "env_steps"} <= set(rows)
    assert 0 < rows["success"].mean() < 1  # the toy grid has both outcomes

    cells = store.read_csv(out / store.GRID_FILE)
    assert len(cells["n"]) == 3 * 3 * 2 and np.all(cells["n"] == 4)
    assert cells["k"].sum() == rows["success"].sum()
    assert np.all(cells["success_ci_low"] <= cells["success_rate"])
    assert np.all(cells["success_rate"] <= cells["success_ci_high"])
    assert "mean_steps_to_recover" in cells and "mean_failure_time_s" in cells
    # The toy backend's capacity falls with force: so does the success rate, on average.
    by_force = [cells["success_rate"][cells["push_force_n"] == f].mean() for f in (0, 100, 200)]
    assert by_force[0] > by_force[1] > by_force[2]

    on_disk = json.loads((out / store.MANIFEST_FILE).read_text())
    assert on_disk == json.loads(json.dumps(manifest))
    timing = manifest["timing"]
    assert timing["calls"] == 5 and timing["rates_exclude_first_call"]
    assert timing["env_steps_per_s"] == pytest.approx(100 * timing["rollouts_per_s"])
    assert manifest["backend"] == {"module": "toy_backend", "info": {"steps_per_rollout": 100}}
    assert manifest["outcome_codes"]["1"] == "fell_into_gap"
    assert manifest["strategy_codes"] == {"none": 0, "full": 4}
    assert manifest["packages"]["jax"] == jax.__version__
    assert manifest["devices"][0]["platform"] == "cpu"
    assert manifest["rollouts_total"] == 72 and manifest["rollouts_resumed"] == 0
    assert spec.load(out / store.SPEC_FILE) == tiny()


def test_interrupted_sweep_resumes_without_losing_or_repeating(reference, tmp_path, monkeypatch):
    out, _ = reference
    interrupt(tmp_path / "run", monkeypatch, after_calls=2)
    assert store.finished_ranges(tmp_path / "run") == [(0, 16), (16, 32)]
    (tmp_path / "run" / store.CHUNKS_DIR / "rollouts-000000032-000000048.npz.tmp").write_bytes(
        b"half a file"
    )
    toy_backend.calls.clear()
    manifest = engine.run(tiny(), tmp_path / "run", progress=False)
    assert np.concatenate(toy_backend.calls).tolist() == list(range(32, 72))
    assert manifest["rollouts_resumed"] == 32 and manifest["rollouts_this_writer"] == 40
    assert rollouts_csv(tmp_path / "run") == rollouts_csv(out)
    assert not list((tmp_path / "run" / store.CHUNKS_DIR).glob("*.tmp"))
    first, second = manifest["writers"]
    assert set(first) == set(second) == set(store.WRITER_KEYS)
    assert first["rollout_ranges"] == [[0, 16], [16, 32]] and first["finished_at"]
    assert second["rollout_ranges"] == [[32, 48], [48, 64], [64, 72]]
    assert second["devices"] == manifest["devices"] and second["git"] == manifest["git"]
    assert "chunks from 2 writers: 32 rollouts on 1 x cpu" in engine.describe(manifest, "run")


def test_resuming_chunks_of_another_commit_warns_and_keeps_both_records(tmp_path, monkeypatch):
    monkeypatch.setattr(provenance, "git_state", lambda: {"commit": "a" * 40, "dirty": False})
    interrupt(tmp_path, monkeypatch, after_calls=1)
    monkeypatch.setattr(provenance, "git_state", lambda: {"commit": "b" * 40, "dirty": False})
    with pytest.warns(
        UserWarning,
        match=re.escape(
            f"out: {tmp_path}: rollouts 0-15 ran at commit {'a' * 40} (this writer: {'b' * 40})"
        ),
    ):
        manifest = engine.run(tiny(), tmp_path, progress=False)
    assert [s["git"]["commit"][0] for s in manifest["writers"]] == ["a", "b"]
    assert manifest["rollouts_resumed"] == 16


def test_chunks_missing_from_a_folder_run_again_and_leave_the_records_of_earlier_writers(
    reference, tmp_path, monkeypatch
):
    """A results folder committed without chunks/ (or a chunk deleted): the rollouts run again,
    and writers.json counts each rollout for one writer only."""
    out, _ = reference
    monkeypatch.setattr(provenance, "git_state", lambda: {"commit": "a" * 40, "dirty": False})
    interrupt(tmp_path, monkeypatch, after_calls=2)
    (tmp_path / store.CHUNKS_DIR / "rollouts-000000000-000000016.npz").unlink()
    toy_backend.calls.clear()
    with pytest.warns(
        UserWarning,
        match=re.escape(
            f"out: {tmp_path}: 16 rollouts of the writer at commit aaaaaaa have no chunk file in "
            f"{store.CHUNKS_DIR}/"
        ),
    ):
        manifest = engine.run(tiny(), tmp_path, progress=False)
    assert np.concatenate(toy_backend.calls).tolist() == list(range(0, 16)) + list(range(32, 72))
    first, second = manifest["writers"]
    assert first["rollout_ranges"] == [[16, 32]]
    assert second["rollout_ranges"] == [[0, 16], [32, 48], [48, 64], [64, 72]]
    assert manifest["rollouts_resumed"] == 16
    assert rollouts_csv(tmp_path) == rollouts_csv(out)
    assert "chunks from 2 writers: 16 rollouts on 1 x cpu at aaaaaaa; 56 rollouts" in (
        engine.describe(manifest, "run")
    )


@pytest.mark.parametrize(
    "text, why",
    [
        ('[{"id": "x"', "not JSON"),
        ('{"id": "x"}', "expected a list of writer records, got dict"),
        (
            '[{"id": "x"}]',
            "record 0 lacks started_at, finished_at, host, devices, git, command, rollout_ranges",
        ),
        (
            '[{"id": "x", "started_at": "", "finished_at": "", "host": "", "devices": [], '
            '"git": "a", "command": [], "rollout_ranges": []}]',
            "record 0: git must hold commit and dirty",
        ),
        (
            '[{"id": "x", "started_at": "", "finished_at": "", "host": "", "devices": [], '
            '"git": {"commit": "a", "dirty": false}, "command": [], "rollout_ranges": [[16, 0]]}]',
            "record 0: rollout_ranges must be [start, stop] pairs",
        ),
        (
            '[{"id": "x", "started_at": "", "finished_at": "", "host": "", "devices": [], '
            '"git": {"commit": "a", "dirty": false}, "command": [], "rollout_ranges": 16}]',
            "record 0: rollout_ranges must be [start, stop] pairs",
        ),
        (
            '[{"id": "x", "started_at": "", "finished_at": "", "host": "", "devices": [], '
            '"git": {"commit": "a", "dirty": false}, "command": [], '
            '"rollout_ranges": [[false, true]]}]',
            "record 0: rollout_ranges must be [start, stop] pairs",
        ),
    ],
)
def test_resuming_over_a_broken_writers_file_names_what_is_wrong(tmp_path, monkeypatch, text, why):
    interrupt(tmp_path, monkeypatch, after_calls=1)
    (tmp_path / store.WRITERS_FILE).write_text(text)
    with pytest.raises(ValueError, match=re.escape(f"{tmp_path / store.WRITERS_FILE}: {why}")):
        engine.run(tiny(), tmp_path, progress=False)
    assert store.finished_ranges(tmp_path) == [(0, 16)]


@pytest.mark.slow
def test_killed_sweep_resumes_with_another_batch_size(reference, tmp_path):
    out, _ = reference
    spec_path = tmp_path / "tiny.toml"
    spec_path.write_text(spec.to_toml(tiny()))
    script = (
        "import sys; from gaitlab.sweep import backends; from gaitlab.cli import app; "
        "backends.BACKENDS['toy'] = 'toy_backend'; app.main(sys.argv[1:])"
    )
    # Killed as it launches the fifth batch: the fourth, launched before the third was
    # written (engine._run_chunks), dies with the process; the first three are on disk.
    env = {
        **os.environ,
        "TOY_KILL_AFTER_CALLS": "4",
        "JAX_PLATFORMS": "cpu",
        "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]),
    }
    killed = subprocess.run(
        [
            sys.executable,
            "-c",
            script,
            "sweep",
            str(spec_path),
            "--out",
            str(tmp_path / "run"),
            "--quiet",
            "--no-plots",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert killed.returncode == -9, killed.stderr
    assert store.finished_ranges(tmp_path / "run") == [(0, 16), (16, 32), (32, 48)]
    assert not (tmp_path / "run" / store.ROLLOUTS_FILE).exists()
    [killed_writer] = store.read_writers(tmp_path / "run")
    assert killed_writer["rollout_ranges"] == [[0, 16], [16, 32], [32, 48]]
    manifest = engine.run(tiny(batch_size=8), tmp_path / "run", progress=False)
    assert np.concatenate(toy_backend.calls).tolist() == list(range(48, 72))
    assert manifest["rollouts_resumed"] == 48 and manifest["batch_size"] == 8
    assert rollouts_csv(tmp_path / "run") == rollouts_csv(out)


def test_resuming_into_a_folder_of_another_spec_is_an_error(reference, tmp_path):
    out, _ = reference
    with pytest.raises(
        ValueError,
        match=re.escape(
            f"out: {out} holds a sweep of another spec (differs in seed, axes.push_force_n)"
        ),
    ):
        engine.run(
            tiny(seed=1, axes={**tiny_spec()["axes"], "push_force_n": [0.0, 50.0]}),
            out,
            progress=False,
        )
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="is not empty and holds no spec.toml"):
        engine.run(tiny(), tmp_path, progress=False)


# --------------------------------------------------------------------------- backend interface


def test_backend_registry_errors(monkeypatch):
    with pytest.raises(ValueError, match="sim: unknown 'bullet'; allowed: lipm"):
        backends.load("bullet")
    monkeypatch.setitem(backends.BACKENDS, "gone", "gaitlab.no_such_backend")
    with pytest.raises(
        ValueError,
        match=re.escape("sim: backend 'gone' (gaitlab.no_such_backend) cannot be imported"),
    ):
        backends.load("gone")
    monkeypatch.setitem(backends.BACKENDS, "nobatch", "json")
    with pytest.raises(ValueError, match="has no run_batch function"):
        backends.load("nobatch")


def _good_results(n=4):
    return {
        "outcome": np.array([0, 1, 2, 0]),
        "failure_time_s": np.array([np.nan, 1.0, 2.0, np.nan]),
        "steps_to_recover": np.arange(n),
    }


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda r: r.pop("failure_time_s"), "result column 'failure_time_s' missing"),
        (lambda r: r.update(steps_to_recover=np.arange(3)), "has shape (3,), expected (4,)"),
        (lambda r: r.update(outcome=np.array([0, 1, 9, 0])), "outcome 9 in row 2 is not a code"),
        (lambda r: r.update(outcome=np.array([0, -1, 2, 0])), "outcome -1 in row 1 is not a code"),
        (lambda r: r.update(outcome=np.array([0.0, 1, 2, 0])), "outcome must hold integer codes"),
        (
            lambda r: r.update(failure_time_s=np.array([0.5, 1.0, 2.0, np.nan])),
            "failure_time_s must be NaN exactly for successful rollouts; row 0 has outcome success",
        ),
        (
            lambda r: r.update(gap_width_m=np.zeros(4)),
            "result column 'gap_width_m' must be an identifier other than the cell columns",
        ),
        (lambda r: r.update(label=np.array(list("abcd"))), "'label' has dtype <U1"),
    ],
)
def test_backend_results_are_checked(change, message):
    results = _good_results()
    change(results)
    with pytest.raises(ValueError, match=re.escape(message)) as error:
        backends.check_results("toy", results, np.ones(4, bool))
    assert str(error.value).startswith("backend 'toy': ")


def test_padding_rows_are_not_checked():
    results = _good_results()
    results["outcome"][3] = 99
    host = backends.check_results("toy", results, np.array([True, True, True, False]))
    assert host["outcome"].tolist() == [0, 1, 2, 99]


# --------------------------------------------------------------------------- command line


def test_cli_sweep_default_out_and_errors(tmp_path, monkeypatch, capsys):
    spec_path = tmp_path / "tiny.toml"
    spec_path.write_text(spec.to_toml(tiny()))
    monkeypatch.chdir(tmp_path)
    cli.main(["sweep", str(spec_path), "--batch-size", "24", "--quiet", "--no-plots"])
    printed = capsys.readouterr().out
    assert "results/tiny: 72 rollouts of tiny (toy), 72 run now, 0 resumed" in printed
    assert "in 3 calls of 24" in printed and "env-steps/s" in printed
    assert (tmp_path / "results" / "tiny" / store.GRID_FILE).exists()
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["sweep", str(spec_path), "--batch-size", "0"])
    assert exit_info.value.code == 2
    assert (
        f"gaitlab sweep: error: {spec_path}: batch_size: must be an integer >= 1"
        in capsys.readouterr().err
    )


def test_cli_sweep_help_reads_well(capsys):
    with pytest.raises(SystemExit):
        cli.main(["sweep", "--help"])
    text = capsys.readouterr().out
    for phrase in ("Wilson 95% intervals", "sweeps/default.toml", "--batch-size B", "--out DIR"):
        assert phrase in text


def test_git_state_marks_code_changes_dirty_and_not_results(tmp_path):
    """Manifests' git state: clean after a commit, dirty after a code edit or a new code file,
    clean again after a results-only edit; None outside a checkout."""
    assert provenance.git_state(tmp_path / "gaitlab") == {"commit": None, "dirty": None}
    for rel in ("gaitlab/a.py", "results/r.csv", "pyproject.toml"):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text("x\n")
    git = ["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run(git + ["init", "-q"], check=True)
    subprocess.run(git + ["add", "."], check=True)
    subprocess.run(git + ["commit", "-q", "-m", "c"], check=True)
    state = lambda: provenance.git_state(tmp_path / "gaitlab")  # noqa: E731
    assert state()["dirty"] is False and len(state()["commit"]) == 40
    (tmp_path / "results/r.csv").write_text("y\n")
    assert state()["dirty"] is False
    (tmp_path / "gaitlab/a.py").write_text("y\n")
    assert state()["dirty"] is True
    subprocess.run(git + ["checkout", "-q", "gaitlab/a.py"], check=True)
    (tmp_path / "gaitlab/b.py").write_text("new\n")
    assert state()["dirty"] is True


def test_package_versions_of_a_source_tree_not_installed(monkeypatch):
    import gaitlab

    def version(name):
        if name in ("gaitlab", "brax"):
            raise provenance.importlib.metadata.PackageNotFoundError(name)
        return "1.0"

    monkeypatch.setattr(provenance.importlib.metadata, "version", version)
    got = provenance.package_versions(("gaitlab", "brax", "jax"))
    assert got == {"gaitlab": gaitlab.__version__, "brax": None, "jax": "1.0"}
