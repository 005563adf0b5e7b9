"""Fault injection on a sweep's results folder (toy backend): chunks cut short, damaged or from
elsewhere, a process killed between writing a chunk and recording it, two writers at once,
resumes across batch sizes. Every case ends with the table of an uninterrupted run, each rollout
in it once, and each rollout credited to one writer."""

import os
import pathlib
import platform
import re
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import toy_backend
from toy_backend import interrupt, tiny_spec, toy_registered  # noqa: F401 (a fixture)

from gaitlab import errors
from gaitlab.sweep import backends, engine, spec, store

pytestmark = pytest.mark.usefixtures("toy_registered")
TESTS = pathlib.Path(__file__).resolve().parent
N = 72  # rollouts of the tiny spec


def tiny(**overrides) -> spec.SweepSpec:
    return spec.from_dict(tiny_spec(**overrides))


def chunk(run_dir, start, stop) -> pathlib.Path:
    return pathlib.Path(run_dir) / store.CHUNKS_DIR / f"rollouts-{start:09d}-{stop:09d}.npz"


def table(run_dir) -> bytes:
    return (pathlib.Path(run_dir) / store.ROLLOUTS_FILE).read_bytes()


def credited(run_dir) -> list[int]:
    """Every rollout id the writers' records credit, with repeats, sorted."""
    return sorted(
        i for s in store.read_writers(run_dir) for a, b in s["rollout_ranges"] for i in range(a, b)
    )


def ran() -> list[int]:
    return np.concatenate(toy_backend.calls).tolist() if toy_backend.calls else []


def assert_whole(run_dir, reference) -> None:
    """The folder's table is the uninterrupted run's, each rollout once, credited once."""
    rows = store.read_csv(pathlib.Path(run_dir) / store.ROLLOUTS_FILE)
    assert rows["rollout_id"].tolist() == list(range(N))
    assert table(run_dir) == reference
    assert credited(run_dir) == list(range(N))


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> bytes:
    """rollouts.csv of one uninterrupted run of the tiny spec."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(backends.BACKENDS, "toy", "toy_backend")
        out = tmp_path_factory.mktemp("reference")
        engine.run(tiny(), out, progress=False)
    return table(out)


# A `gaitlab sweep` in a process of its own; FAULT picks where it dies (SIGKILL):
#   replace:NAME  just before a file named NAME is moved into place (its .tmp is on disk)
#   record:K      just before the K-th update of writers.json (the K-th chunk is on disk)
RUNNER = """
import os, signal, sys
from gaitlab.cli import app
from gaitlab.sweep import backends, store
backends.BACKENDS["toy"] = "toy_backend"
kind, _, arg = os.environ.get("FAULT", "").partition(":")
if kind == "replace":
    real_replace = os.replace
    def replace(src, dst, *args, **kwargs):
        if str(dst).endswith(arg):
            os.kill(os.getpid(), signal.SIGKILL)
        return real_replace(src, dst, *args, **kwargs)
    os.replace = replace
elif kind == "record":
    real_record, count = store.record_writer, [0]
    def record(*args, **kwargs):
        count[0] += 1
        if count[0] == int(arg):
            os.kill(os.getpid(), signal.SIGKILL)
        return real_record(*args, **kwargs)
    store.record_writer = record
app.main(sys.argv[1:])
"""


def sweep_process(tmp_path, out, *, fault="", delay_s=0.0, batch_size=16, wait=True):
    spec_path = tmp_path / "tiny.toml"
    spec_path.write_text(spec.to_toml(tiny(batch_size=batch_size)))
    env = {
        **os.environ,
        "FAULT": fault,
        "TOY_CALL_DELAY_S": str(delay_s),
        "JAX_PLATFORMS": "cpu",
        "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]),
    }
    command = [
        sys.executable,
        "-c",
        RUNNER,
        "sweep",
        str(spec_path),
        "--out",
        str(out),
        "--quiet",
        "--no-plots",
    ]
    if not wait:
        return subprocess.Popen(
            command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
    return subprocess.run(command, env=env, capture_output=True, text=True, timeout=180)


# --------------------------------------------------------------------------- damaged chunks


def _cut_in_half(path):
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


DAMAGE = {
    "cut in half": _cut_in_half,
    "zero bytes": lambda path: path.write_bytes(b""),
    "random bytes": lambda path: path.write_bytes(np.random.default_rng(0).bytes(3000)),
}


@pytest.mark.parametrize("damage", list(DAMAGE))
def test_a_damaged_chunk_is_named_moved_aside_and_run_again(
    reference, tmp_path, monkeypatch, damage
):
    interrupt(tmp_path, monkeypatch, after_calls=3)
    DAMAGE[damage](chunk(tmp_path, 16, 32))
    with pytest.warns(UserWarning, match=re.escape(str(chunk(tmp_path, 16, 32)))) as warned:
        engine.run(tiny(), tmp_path, progress=False)
    assert ran() == list(range(16, 32)) + list(range(48, N))
    assert_whole(tmp_path, reference)
    message = next(str(w.message) for w in warned if "16-31" in str(w.message))
    assert "run again" in message
    moved = list((tmp_path / store.CHUNKS_DIR / store.DAMAGED_DIR).iterdir())
    assert [p.name for p in moved] == ["rollouts-000000016-000000032.npz"]
    assert store.finished_ranges(tmp_path) == [(0, 16), (16, 32), (32, 48), (48, 64), (64, 72)]


def _rows_of_another_range(run_dir):
    shutil.copyfile(chunk(run_dir, 0, 16), chunk(run_dir, 16, 32))


def _half_its_rows(run_dir):
    with np.load(chunk(run_dir, 16, 32)) as f:
        columns = {name: (f[name][:8] if f[name].ndim else f[name]) for name in f.files}
    np.savez(chunk(run_dir, 16, 32), **columns)


def _of_another_spec(run_dir):
    other = run_dir.parent / f"{run_dir.name}-seed1"
    engine.run(tiny(seed=1), other, progress=False)
    shutil.copyfile(chunk(other, 16, 32), chunk(run_dir, 16, 32))


@pytest.mark.parametrize("foreign", [_rows_of_another_range, _half_its_rows, _of_another_spec])
def test_a_chunk_whose_content_does_not_match_its_name_is_moved_aside(
    reference, tmp_path, monkeypatch, foreign
):
    run = tmp_path / "run"
    interrupt(run, monkeypatch, after_calls=3)
    foreign(run)
    toy_backend.calls.clear()
    with pytest.warns(UserWarning, match=re.escape(str(chunk(run, 16, 32)))):
        engine.run(tiny(), run, progress=False)
    assert ran() == list(range(16, 32)) + list(range(48, N))
    assert_whole(run, reference)


def test_a_chunk_without_the_store_record_is_still_read(reference, tmp_path, monkeypatch):
    """Chunks written before chunks carried their range, spec and writer (columns only) are
    checked by their rollout ids alone and credited as writers.json says."""
    interrupt(tmp_path, monkeypatch, after_calls=2)
    for start, stop in ((0, 16), (16, 32)):
        with np.load(chunk(tmp_path, start, stop)) as f:
            columns = {name: f[name] for name in f.files if f[name].ndim}
        np.savez(chunk(tmp_path, start, stop), **columns)
    engine.run(tiny(), tmp_path, progress=False)
    assert ran() == list(range(32, N))
    assert_whole(tmp_path, reference)
    assert store.read_writers(tmp_path)[0]["rollout_ranges"] == [[0, 16], [16, 32]]


def test_the_final_table_must_hold_each_rollout_once(tmp_path, monkeypatch):
    real = store.read_chunks

    def doubled(*args, **kwargs):
        columns = real(*args, **kwargs)
        return {
            name: np.concatenate([values[:16], values[:-16]]) for name, values in columns.items()
        }

    monkeypatch.setattr(store, "read_chunks", doubled)
    with pytest.raises(
        errors.GaitlabError,
        match=re.escape(
            f"{tmp_path / store.ROLLOUTS_FILE}: rollouts: ids 0-15 more than once, ids "
            "56-71 missing; expected each of 0-71 once"
        ),
    ):
        engine.run(tiny(), tmp_path, progress=False)
    assert not (tmp_path / store.ROLLOUTS_FILE).exists()


# --------------------------------------------------------------------------- killed writers


@pytest.mark.slow
def test_killed_between_writing_a_chunk_and_moving_it_into_place(reference, tmp_path):
    killed = sweep_process(
        tmp_path, tmp_path / "run", fault="replace:rollouts-000000032-000000048.npz"
    )
    assert killed.returncode == -signal.SIGKILL, killed.stderr
    chunks = tmp_path / "run" / store.CHUNKS_DIR
    assert len(list(chunks.glob("rollouts-000000032-000000048.npz*.tmp"))) == 1
    assert store.finished_ranges(tmp_path / "run") == [(0, 16), (16, 32)]
    engine.run(tiny(), tmp_path / "run", progress=False)
    assert ran() == list(range(32, N))
    assert not list(chunks.glob("*.tmp"))
    assert_whole(tmp_path / "run", reference)


@pytest.mark.slow
@pytest.mark.parametrize("kill_at_record", [1, 3])
def test_a_chunk_on_disk_but_not_in_the_record_is_credited(reference, tmp_path, kill_at_record):
    """SIGKILL after a chunk reached the disk and before writers.json said so (at the first
    chunk: no writers.json at all): the record follows the chunks on disk."""
    killed = sweep_process(tmp_path, tmp_path / "run", fault=f"record:{kill_at_record}")
    assert killed.returncode == -signal.SIGKILL, killed.stderr
    done = [(a, a + 16) for a in range(0, 16 * kill_at_record, 16)]
    assert store.finished_ranges(tmp_path / "run") == done
    assert credited(tmp_path / "run") == list(range(16 * (kill_at_record - 1)))
    with pytest.warns(
        UserWarning,
        match=re.escape(
            f"rollouts {16 * (kill_at_record - 1)}-{16 * kill_at_record - 1} of the writer"
        ),
    ):
        manifest = engine.run(tiny(), tmp_path / "run", progress=False)
    assert ran() == list(range(16 * kill_at_record, N))
    assert_whole(tmp_path / "run", reference)
    first, second = manifest["writers"]
    assert first["rollout_ranges"] == [list(r) for r in done]
    assert first["host"] == platform.node() and first["git"] == second["git"]
    assert first["command"][-4:] == ["--out", str(tmp_path / "run"), "--quiet", "--no-plots"]


# --------------------------------------------------------------------------- two writers


@pytest.mark.slow
def test_a_second_writer_is_refused_with_the_first_ones_pid_host_and_start(reference, tmp_path):
    first = sweep_process(tmp_path, tmp_path / "run", delay_s=1.0, wait=False)
    try:
        deadline = time.monotonic() + 120
        while not chunk(tmp_path / "run", 0, 16).exists():
            assert first.poll() is None and time.monotonic() < deadline, first.communicate()
            time.sleep(0.1)
        with pytest.raises(
            errors.GaitlabError,
            match=re.escape(
                f"out: {tmp_path / 'run'} is being written by another gaitlab sweep (pid "
                f"{first.pid} on {platform.node()}, started "
            ),
        ) as refused:
            engine.run(tiny(), tmp_path / "run", progress=False)
        assert "\n" not in str(refused.value)
        assert first.wait(timeout=180) == 0, first.communicate()
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    assert ran() == []
    assert_whole(tmp_path / "run", reference)
    assert len(store.read_writers(tmp_path / "run")) == 1
    assert not (tmp_path / "run" / store.LOCK_FILE).exists()


def test_the_lock_is_held_for_the_whole_sweep_and_released_after(tmp_path):
    run = tmp_path / "run"
    with store.writer_lock(run):
        text = (run / store.LOCK_FILE).read_text()
        assert f"pid {os.getpid()} on {platform.node()}" in text
        with pytest.raises(
            errors.GaitlabError,
            match=f"is being written by another gaitlab sweep \\(pid {os.getpid()}",
        ):
            engine.run(tiny(), run, progress=False)
    engine.run(tiny(), run, progress=False)
    assert credited(run) == list(range(N))


@pytest.mark.slow
def test_a_lock_file_left_by_a_killed_process_does_not_block(reference, tmp_path):
    killed = sweep_process(tmp_path, tmp_path / "run", fault="record:2")
    assert killed.returncode == -signal.SIGKILL
    stale = tmp_path / "run" / store.LOCK_FILE
    assert stale.exists()
    engine.run(tiny(), tmp_path / "run", progress=False)
    assert_whole(tmp_path / "run", reference)
    assert not stale.exists()


def test_temporary_names_are_unique_per_process(tmp_path):
    target = tmp_path / "writers.json"
    name = store.temporary_path(target).name
    assert name.startswith("writers.json.") and name.endswith(store.TMP_SUFFIX)
    assert f".{os.getpid()}." in name
    assert store.temporary_path(target) != store.temporary_path(target)


# --------------------------------------------------------------------------- batch sizes


def test_faults_across_resumes_of_other_batch_sizes(reference, tmp_path, monkeypatch):
    interrupt(tmp_path, monkeypatch, after_calls=2)  # 0-16, 16-32
    interrupt(tmp_path, monkeypatch, after_calls=2, batch_size=7)  # 32-39, 39-46
    _cut_in_half(chunk(tmp_path, 32, 39))
    (tmp_path / store.WRITERS_FILE).unlink()  # the record is lost
    with pytest.warns(UserWarning, match=re.escape(str(chunk(tmp_path, 32, 39)))):
        engine.run(tiny(batch_size=5), tmp_path, progress=False)
    assert ran() == list(range(32, 39)) + list(range(46, N))
    assert_whole(tmp_path, reference)
    assert [s["rollout_ranges"] for s in store.read_writers(tmp_path)] == [
        [[0, 16], [16, 32]],
        [[39, 46]],
        [[32, 37], [37, 39], [46, 51], [51, 56], [56, 61], [61, 66], [66, 71], [71, 72]],
    ]


def test_a_batch_whose_launch_fails_leaves_the_batch_before_it_written(
    reference, tmp_path, monkeypatch
):
    # The engine launches batch k + 1 before it writes batch k: an error in that launch (a
    # layout the host cannot build, say) must not lose batch k.
    real = toy_backend.run_batch
    toy_backend.calls.clear()

    def failing(spec_, cells):
        if len(toy_backend.calls) == 2:
            raise ValueError("layout: cannot be built")
        return real(spec_, cells)

    with monkeypatch.context() as mp:
        mp.setattr(toy_backend, "run_batch", failing)
        with pytest.raises(ValueError, match="cannot be built"):
            engine.run(tiny(), tmp_path, progress=False)
    assert store.finished_ranges(tmp_path) == [(0, 16), (16, 32)]
    assert credited(tmp_path) == list(range(32))
    toy_backend.calls.clear()
    engine.run(tiny(), tmp_path, progress=False)
    assert ran() == list(range(32, N))
    assert_whole(tmp_path, reference)
