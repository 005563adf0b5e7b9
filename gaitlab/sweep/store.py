"""A sweep's results folder: its spec, atomic chunk files of rollouts, the CSV tables, and the
record of which process wrote which chunks."""

import contextlib
import csv
import datetime
import fcntl
import gzip
import hashlib
import io
import json
import os
import pathlib
import platform
import re
import uuid
import zipfile
import zlib

import numpy as np

from gaitlab.errors import GaitlabError
from gaitlab.sweep import spec as spec_lib

SPEC_FILE = "spec.toml"
CHUNKS_DIR = "chunks"
ROLLOUTS_FILE = "rollouts.csv"
GRID_FILE = "grid.csv"
MANIFEST_FILE = "manifest.json"
WRITERS_FILE = "writers.json"
FIGURES_DIR = "figures"
LOCK_FILE = "sweep.lock"
DAMAGED_DIR = "damaged"  # chunks/damaged/: chunk files that failed their check
CHUNK_RECORD = "__chunk__"  # a chunk's own record (JSON text) beside its columns
TMP_SUFFIX = ".tmp"
_CHUNK = re.compile(r"rollouts-(\d+)-(\d+)\.npz")
_STORE_FILES = (SPEC_FILE, ROLLOUTS_FILE, GRID_FILE, MANIFEST_FILE, WRITERS_FILE)


def check_out(out_dir) -> pathlib.Path:
    """The results folder path, refused (GaitlabError) before anything is written when it is a
    file, a folder holding other files, or a folder this process cannot write to."""
    run_dir = pathlib.Path(out_dir)
    if run_dir.exists() and not run_dir.is_dir():
        raise GaitlabError(
            f"out: {run_dir} is a file; expected a results folder (a new or "
            "empty one, or one of this spec's sweep)"
        )
    if not run_dir.exists():
        return run_dir
    if not (run_dir / SPEC_FILE).exists() and _foreign_files(run_dir):
        raise GaitlabError(
            f"out: {run_dir} exists, is not empty and holds no {SPEC_FILE}; choose another --out"
        )
    for folder in (run_dir, run_dir / CHUNKS_DIR):
        if folder.is_dir():
            _check_writable(folder)
    return run_dir


def _foreign_files(run_dir: pathlib.Path) -> list[str]:
    return [p.name for p in run_dir.iterdir() if p.name != LOCK_FILE]


def _check_writable(folder: pathlib.Path) -> None:
    """GaitlabError unless a file can be made in folder. A probe file, not os.access alone:
    root passes os.access everywhere, and a read-only file system refuses root too."""
    try:
        probe = temporary_path(folder / ".write-probe")
        probe.touch(exist_ok=False)
        probe.unlink()
    except OSError as err:
        raise GaitlabError(
            f"out: {folder} is not writable ({err.strerror or err}); make it "
            "writable or choose another --out"
        ) from None


def prepare(out_dir, spec: spec_lib.SweepSpec) -> pathlib.Path:
    """Create the results folder for spec, or check that an existing one holds the same spec.

    Called while holding `writer_lock`. A folder that exists without a spec.toml must be empty
    (but for the lock file). Temporary files of a killed sweep are removed. Raises GaitlabError
    on a different spec (batch_size may differ).
    """
    run_dir = check_out(out_dir)
    spec_path = run_dir / SPEC_FILE
    if spec_path.exists():
        saved = spec_lib.load(spec_path)
        changed = spec_lib.differences(saved, spec)
        if changed:
            raise GaitlabError(
                f"out: {run_dir} holds a sweep of another spec (differs in "
                f"{', '.join(changed)}); choose another --out or remove the "
                "folder"
            )
    else:
        _make_dir(run_dir)
        write_text(spec_path, spec_lib.to_toml(spec))
    _make_dir(run_dir / CHUNKS_DIR)
    for stale in [
        *(run_dir / CHUNKS_DIR).glob(f"*{TMP_SUFFIX}"),
        *(p for p in run_dir.glob(f"*{TMP_SUFFIX}") if p.name.startswith(_STORE_FILES)),
    ]:
        stale.unlink()
    return run_dir


def _make_dir(path: pathlib.Path) -> None:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise GaitlabError(
            f"out: cannot create {path} ({err.strerror or err}); choose another --out"
        ) from None


def read_spec(run_dir) -> spec_lib.SweepSpec:
    """The spec of a results folder; GaitlabError naming the path when it is not one."""
    run_dir = pathlib.Path(run_dir)
    if not run_dir.exists():
        raise GaitlabError(f"{run_dir}: no such results folder")
    if not run_dir.is_dir():
        raise GaitlabError(
            f"{run_dir}: a file, not a results folder (the folder `gaitlab sweep --out` wrote)"
        )
    if not (run_dir / SPEC_FILE).is_file():
        raise GaitlabError(
            f"{run_dir / SPEC_FILE}: no such file; {run_dir} is not a sweep's results folder"
        )
    return spec_lib.load(run_dir / SPEC_FILE)


@contextlib.contextmanager
def writer_lock(run_dir):
    """Hold the results folder for this process: an exclusive flock on <run>/sweep.lock, which
    names this process (pid, host, start time) for a second sweep's refusal (GaitlabError).
    The kernel releases the lock of a killed process, so a lock file it left does not block;
    the file is removed on release. Creates the folder if needed."""
    run_dir = pathlib.Path(run_dir)
    _make_dir(run_dir)
    path = run_dir / LOCK_FILE
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as err:
            raise GaitlabError(
                f"out: {run_dir} is not writable ({err.strerror or err}); make "
                "it writable or choose another --out"
            ) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 1000, 0).decode(errors="replace").strip() or "pid unknown"
            os.close(fd)
            raise GaitlabError(
                f"out: {run_dir} is being written by another gaitlab sweep "
                f"({holder}); wait for it to end or choose another --out"
            ) from None
        # Its last holder may have removed the file between our open and flock: lock anew.
        try:
            if os.path.samestat(os.fstat(fd), os.stat(path)):
                break
        except FileNotFoundError:
            pass
        os.close(fd)
    try:
        started = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()} on {platform.node()}, started {started}\n".encode(), 0)
        yield path
    finally:
        path.unlink(missing_ok=True)  # while still locked, so no one holds a removed file
        os.close(fd)


def temporary_path(path: pathlib.Path) -> pathlib.Path:
    """A temporary name beside path, unique to this process and call: <name>.<pid>.<hex>.tmp."""
    path = pathlib.Path(path)
    return path.with_name(f"{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}{TMP_SUFFIX}")


def write_bytes(path: pathlib.Path, data: bytes) -> None:
    """Write data to path atomically (a temporary file of this process in the same folder, then
    os.replace)."""
    tmp = temporary_path(path)
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_text(path: pathlib.Path, text: str) -> None:
    write_bytes(path, text.encode())


def write_json(path: pathlib.Path, obj) -> None:
    write_text(path, json.dumps(obj, indent=2) + "\n")


def spec_hash(spec: spec_lib.SweepSpec) -> str:
    """A short hash of the resolved spec but its batch_size (which a resume may change): what a
    chunk records of the sweep it belongs to."""
    data = spec.to_dict()
    data.pop("batch_size")
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


WRITER_RECORD_KEYS = ("id", "started_at", "host", "devices", "git", "command")


def write_chunk(
    run_dir, start: int, stop: int, columns: dict[str, np.ndarray], *, spec_hash: str, writer: dict
) -> None:
    """Results of rollout ids [start, stop), one row each, as chunks/rollouts-<start>-<stop>.npz,
    with the chunk's record: its range, spec_hash and the writing writer's record
    (WRITER_RECORD_KEYS of writer), so the chunk can be checked and credited on its own."""
    if not np.array_equal(columns["rollout_id"], np.arange(start, stop)):
        raise GaitlabError(f"chunk: rollout_id must be {start}..{stop - 1} in order")
    record = {
        "start": start,
        "stop": stop,
        "spec_hash": spec_hash,
        "writer": {k: writer[k] for k in WRITER_RECORD_KEYS},
        "written_at": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
    }
    buffer = io.BytesIO()
    np.savez(buffer, **columns, **{CHUNK_RECORD: np.array(json.dumps(record))})
    write_bytes(_chunk_path(run_dir, start, stop), buffer.getvalue())


def _chunk_path(run_dir, start: int, stop: int) -> pathlib.Path:
    return pathlib.Path(run_dir) / CHUNKS_DIR / f"rollouts-{start:09d}-{stop:09d}.npz"


class _Damaged(Exception):
    """A chunk file that fails its check (the message says why)."""


def _load_chunk(
    path: pathlib.Path, start: int, stop: int, expected_hash: str | None, n_rollouts: int | None
) -> tuple[dict[str, np.ndarray], dict | None]:
    """(columns, record) of one chunk file, checked against its name [start, stop), the spec
    (expected_hash; None: not checked) and the grid size; _Damaged says what is wrong. A chunk
    written before chunks carried a record gives record None (checked by its ids alone)."""
    if not start < stop or (n_rollouts is not None and stop > n_rollouts):
        raise _Damaged(
            f"its name's range {start}-{stop - 1} is empty or beyond the grid's "
            f"{n_rollouts} rollouts"
        )
    try:
        f = np.load(path, allow_pickle=False)
        if not hasattr(f, "files"):
            raise _Damaged("is a .npy array, not a chunk's .npz archive")
        with f:
            columns = {name: f[name] for name in f.files}
    except (OSError, EOFError, ValueError, zipfile.BadZipFile, KeyError, zlib.error) as err:
        why = str(err).split(". ")[0] or type(err).__name__
        raise _Damaged(
            f"cannot be read ({type(err).__name__}: {why}), e.g. a copy cut short"
        ) from None
    record = None
    if CHUNK_RECORD in columns:
        try:
            record = json.loads(str(columns.pop(CHUNK_RECORD)))
            recorded = (record["start"], record["stop"], record["spec_hash"])
        except (ValueError, TypeError, KeyError):
            raise _Damaged("has an unreadable chunk record") from None
        if recorded[:2] != (start, stop):
            raise _Damaged(
                f"holds rollouts {recorded[0]}-{recorded[1] - 1} by its record "
                "(renamed or copied over)"
            )
        if expected_hash is not None and recorded[2] != expected_hash:
            raise _Damaged(
                f"was written for another spec (hash {recorded[2]}, this folder's {expected_hash})"
            )
    n = stop - start
    if "rollout_id" not in columns:
        raise _Damaged("has no rollout_id column")
    for name, values in columns.items():
        if values.shape != (n,):
            raise _Damaged(
                f"column {name} has shape {values.shape}, expected ({n},) for its {n} rollouts"
            )
    ids = columns["rollout_id"]
    if not np.array_equal(ids, np.arange(start, stop)):
        raise _Damaged(
            f"holds rollout ids {ids.min()}-{ids.max()}, not {start}-{stop - 1} in order"
        )
    return columns, record


def _chunk_files(run_dir) -> list[tuple[int, int, pathlib.Path]]:
    return sorted(
        (int(m[1]), int(m[2]), p)
        for p in (pathlib.Path(run_dir) / CHUNKS_DIR).iterdir()
        if (m := _CHUNK.fullmatch(p.name))
    )


def _check_overlaps(files) -> None:
    for (_a0, a1, pa), (b0, b1, pb) in zip(files, files[1:]):
        if b0 < a1:
            raise GaitlabError(
                f"chunks: {pa} and {pb} overlap (rollouts {b0}-{min(a1, b1) - 1} "
                "in both); move one of them out of the folder"
            )


def finished_ranges(run_dir) -> list[tuple[int, int]]:
    """Sorted [start, stop) rollout ranges of the chunk files; GaitlabError if two overlap."""
    files = _chunk_files(run_dir)
    _check_overlaps(files)
    return [(a, b) for a, b, _ in files]


def check_chunks(run_dir, spec: spec_lib.SweepSpec) -> tuple[dict, list[str]]:
    """Read every chunk file and check it against its name and spec (`_load_chunk`): one that
    fails is moved into chunks/damaged/, so its rollouts run again. Returns ({(start, stop):
    the chunk's record, or None for a chunk without one}, one line per chunk moved, naming it,
    why, and where it went). GaitlabError where two good chunks overlap."""
    expected, good, lines = spec_hash(spec), [], []
    for start, stop, path in _chunk_files(run_dir):
        try:
            _, record = _load_chunk(path, start, stop, expected, spec.n_rollouts)
        except _Damaged as why:
            moved = _move_aside(path)
            lines.append(
                f"{path} {why}: moved to {moved}, its rollouts {start}-{stop - 1} run again"
            )
            continue
        good.append((start, stop, path, record))
    _check_overlaps([g[:3] for g in good])
    return {(a, b): record for a, b, _, record in good}, lines


def _move_aside(path: pathlib.Path) -> pathlib.Path:
    folder = path.parent / DAMAGED_DIR
    folder.mkdir(exist_ok=True)
    target, i = folder / path.name, 1
    while target.exists():
        target, i = folder / f"{path.name}.{i}", i + 1
    os.replace(path, target)
    return target


def missing_ranges(n_rollouts: int, finished, batch_size: int) -> list[tuple[int, int]]:
    """The [start, stop) ranges, of at most batch_size rollouts, not covered by finished ones."""
    todo, cursor = [], 0
    for start, stop in list(finished) + [(n_rollouts, n_rollouts)]:
        todo += [(a, min(a + batch_size, start)) for a in range(cursor, start, batch_size)]
        cursor = max(cursor, stop)
    return todo


def read_chunks(run_dir, spec: spec_lib.SweepSpec) -> dict[str, np.ndarray]:
    """All chunk files joined in rollout_id order, each checked against its name and spec;
    GaitlabError naming the file that fails, or unless they cover ids 0..n-1 exactly."""
    n_rollouts, expected = spec.n_rollouts, spec_hash(spec)
    files = _chunk_files(run_dir)
    _check_overlaps(files)
    covered = sum(stop - start for start, stop, _ in files)
    if covered != n_rollouts or (files and files[-1][1] != n_rollouts):
        raise GaitlabError(
            f"chunks: {covered} of {n_rollouts} rollouts in {run_dir}; run the "
            "sweep again with the same --out to finish it"
        )
    parts = []
    for start, stop, path in files:
        try:
            parts.append(_load_chunk(path, start, stop, expected, n_rollouts)[0])
        except _Damaged as why:
            raise GaitlabError(
                f"{path} {why}; run the sweep again with the same --out to run it again"
            ) from None
    names = list(parts[0])
    for (start, stop, _), part in zip(files, parts):
        if sorted(part) != sorted(names):
            raise GaitlabError(
                f"chunks: rollouts {start}-{stop} have columns {sorted(part)}, "
                f"the first chunk {sorted(names)}; the backend changed between "
                "runs"
            )
    return {name: np.concatenate([part[name] for part in parts]) for name in names}


def check_rollout_ids(ids, n_rollouts: int, where: str) -> None:
    """GaitlabError unless ids hold each of 0..n_rollouts-1 exactly once (in any order), naming
    the ids repeated, missing or outside the grid."""
    ids = np.asarray(ids)
    if ids.size and not np.issubdtype(ids.dtype, np.integer):
        raise GaitlabError(f"{where}: rollout_id must hold integers, got {ids.dtype}")
    if ids.size == n_rollouts and np.array_equal(np.sort(ids), np.arange(n_rollouts)):
        return
    inside = ids[(ids >= 0) & (ids < n_rollouts)]
    counts = np.bincount(inside.astype(np.int64), minlength=n_rollouts)
    problems = []
    if (counts > 1).any():
        problems.append(f"ids {_id_ranges(np.flatnonzero(counts > 1))} more than once")
    if (counts == 0).any():
        problems.append(f"ids {_id_ranges(np.flatnonzero(counts == 0))} missing")
    if inside.size < ids.size:
        problems.append(f"ids outside 0-{n_rollouts - 1} (e.g. {ids[~np.isin(ids, inside)][0]})")
    if problems:
        raise GaitlabError(
            f"{where}: {', '.join(problems)}; expected each of 0-{n_rollouts - 1} once"
        )


def _id_ranges(ids, most: int = 3) -> str:
    """Sorted ids as 'a-b' runs: [0, 1, 2, 7] -> '0-2, 7' (the first `most` runs, then '...')."""
    ids = np.asarray(ids)
    starts = np.flatnonzero(np.diff(ids, prepend=ids[0] - 2) != 1)  # where a run begins
    ends = np.append(starts[1:], ids.size) - 1
    text = [
        f"{ids[a]}-{ids[b]}" if b > a else f"{ids[a]}" for a, b in zip(starts[:most], ends[:most])
    ]
    return ", ".join(text + (["..."] if starts.size > most else []))


WRITER_KEYS = (
    "id",
    "started_at",
    "finished_at",
    "host",
    "devices",
    "git",
    "command",
    "rollout_ranges",
)


def read_writers(run_dir) -> list[dict]:
    """The records of the sweep writers that wrote this folder's chunks, oldest first; a file
    that is not such a list (edited by hand, cut short) is refused with what is wrong in it."""
    path = pathlib.Path(run_dir) / WRITERS_FILE
    if not path.exists():
        return []
    try:
        writers = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise _bad_writers(path, f"not JSON ({err})") from None
    if not isinstance(writers, list):
        raise _bad_writers(path, f"expected a list of writer records, got {type(writers).__name__}")
    for i, s in enumerate(writers):
        missing = [k for k in WRITER_KEYS if not isinstance(s, dict) or k not in s]
        if missing:
            raise _bad_writers(path, f"record {i} lacks {', '.join(missing)}")
        if not (isinstance(s["git"], dict) and {"commit", "dirty"} <= s["git"].keys()):
            raise _bad_writers(path, f"record {i}: git must hold commit and dirty")
        ranges = s["rollout_ranges"]
        if not isinstance(ranges, list) or not all(
            isinstance(r, list)
            and len(r) == 2
            and all(type(v) is int for v in r)
            and 0 <= r[0] < r[1]
            for r in ranges
        ):
            raise _bad_writers(
                path,
                f"record {i}: rollout_ranges must be [start, stop] pairs "
                "of rollout ids with start < stop",
            )
    return writers


def _bad_writers(path, why: str) -> GaitlabError:
    return GaitlabError(
        f"{path}: {why}. It only records which writer ran which chunks (the "
        "chunks hold the results): restore it, or remove it to start the record "
        "anew"
    )


def record_writer(run_dir, writer: dict) -> list[dict]:
    """Store writer (a dict with an "id") in writers.json, replacing the record of the same id;
    returns all records. Called after each chunk, so a killed writer's record names its chunks."""
    writers = [s for s in read_writers(run_dir) if s["id"] != writer["id"]] + [writer]
    write_json(pathlib.Path(run_dir) / WRITERS_FILE, writers)
    return writers


def reconcile_writers(run_dir, chunks: dict) -> tuple[list[str], list[str]]:
    """Make writers.json follow the chunk files on disk (chunks as from `check_chunks`).

    A chunk with a record is credited to the writer it names, whatever writers.json says: a
    writer killed after writing a chunk and before recording it gets it (its record rebuilt
    from the chunk's when writers.json lacks it). A chunk without a record keeps the writer
    that writers.json gives it (the latest, should two claim it). Ranges without a chunk file
    (a folder committed or copied without chunks/, a chunk moved aside) are dropped, and so are
    records left with none, so that rollouts run again are not counted for two writers.
    Rewrites writers.json if that changed it. Returns (one line per record that lost
    rollouts, one line per record credited with rollouts it did not list).
    """
    records = read_writers(run_dir)
    legacy = [[a, b] for (a, b), record in sorted(chunks.items()) if record is None]
    owned, rebuilt = {}, {}
    for (a, b), record in sorted(chunks.items()):
        if record is not None:
            sid = record["writer"]["id"]
            owned.setdefault(sid, []).append([a, b])
            rebuilt.setdefault(sid, {**record["writer"], "finished_at": None})
            rebuilt[sid]["finished_at"] = max(
                rebuilt[sid]["finished_at"] or "", record["written_at"]
            )
    claimed, present = [], {}
    for s in reversed(records):  # the latest record keeps a doubly listed range
        mine = _subtract(_intersect(s["rollout_ranges"], legacy), claimed)
        claimed += mine
        present[s["id"]] = sorted(mine + owned.get(s["id"], []))
    known = {s["id"] for s in records}
    new = [{**rebuilt[sid], "rollout_ranges": []} for sid in owned if sid not in known]
    kept, lost_lines, credited_lines = [], [], []
    for s in sorted(records + new, key=lambda s: s["started_at"]):
        ranges = present.get(s["id"], owned.get(s["id"], []))
        commit = str(s["git"]["commit"])[:7]
        lost = _total(_subtract(s["rollout_ranges"], ranges))
        if lost:
            lost_lines.append(
                f"{lost} rollouts of the writer at commit {commit} have no chunk "
                f"file in {CHUNKS_DIR}/"
            )
        gained = _subtract(ranges, s["rollout_ranges"])
        if gained:
            ids = ", ".join(f"{a}-{b - 1}" for a, b in _merged(map(tuple, gained)))
            credited_lines.append(
                f"rollouts {ids} of the writer at commit {commit} (started "
                f"{s['started_at']} on {s['host']}) are in {CHUNKS_DIR}/ but "
                f"were not in {WRITERS_FILE}"
            )
        if ranges:
            finished = max(
                filter(None, (s["finished_at"], rebuilt.get(s["id"], {}).get("finished_at"))),
                default=None,
            )
            kept.append({**s, "finished_at": finished, "rollout_ranges": ranges})
    if kept != records:
        write_json(pathlib.Path(run_dir) / WRITERS_FILE, kept)
    return lost_lines, credited_lines


def _intersect(ranges, others) -> list[list[int]]:
    return [[max(a, c), min(b, d)] for a, b in ranges for c, d in others if max(a, c) < min(b, d)]


def _subtract(ranges, others) -> list[list[int]]:
    """The parts of [start, stop) ranges that no range of others covers."""
    out = []
    for a, b in ranges:
        pieces = [[a, b]]
        for c, d in others:
            pieces = [p for x, y in pieces for p in ([x, min(y, c)], [max(x, d), y]) if p[0] < p[1]]
        out += pieces
    return out


def _total(ranges) -> int:
    return sum(b - a for a, b in ranges)


def other_commits(writers: list[dict], git: dict) -> list[str]:
    """Why the chunks of earlier writers may not match this code (git as from git_state):
    one line per writer that ran another commit, or from a checkout with uncommitted code."""
    lines = []
    for s in writers:
        ranges = ", ".join(f"{a}-{b - 1}" for a, b in _merged(s["rollout_ranges"]))
        if s["git"]["commit"] != git["commit"]:
            lines.append(
                f"rollouts {ranges} ran at commit {s['git']['commit']} "
                f"(this writer: {git['commit']})"
            )
        elif s["git"]["dirty"] or git["dirty"]:
            lines.append(
                f"rollouts {ranges} ran at commit {s['git']['commit']} with "
                "uncommitted code in that writer or this one"
            )
    return lines


def _merged(ranges) -> list[tuple[int, int]]:
    """[start, stop) ranges with the touching ones joined: [[0, 16], [16, 32]] -> [(0, 32)]."""
    out = []
    for a, b in sorted(ranges):
        if out and a == out[-1][1]:
            out[-1] = (out[-1][0], b)
        else:
            out.append((a, b))
    return out


def write_csv(path: pathlib.Path, table: dict[str, np.ndarray]) -> None:
    """A table (dict of equal-length columns) as CSV; floats in their shortest exact form."""
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(table)
    writer.writerows(zip(*(np.asarray(v).astype(str) for v in table.values())))
    write_text(path, text.getvalue())


def rollouts_path(run_dir) -> pathlib.Path:
    """The run's per-rollout table: rollouts.csv, else its gzipped copy rollouts.csv.gz (the
    form a large run is committed in), else the rollouts.csv path (missing)."""
    path = pathlib.Path(run_dir) / ROLLOUTS_FILE
    packed = path.with_name(ROLLOUTS_FILE + ".gz")
    return packed if not path.exists() and packed.exists() else path


def open_text(path):
    """A text file for reading, transparently gunzipped when its name ends in .gz."""
    path = pathlib.Path(path)
    return gzip.open(path, "rt", newline="") if path.suffix == ".gz" else open(path, newline="")


def read_csv(path) -> dict[str, np.ndarray]:
    """A CSV table (or .csv.gz) back as columns: bool (True/False), int64, float64 or str.
    GaitlabError naming the file when it is missing, cut short (no final newline, a row of
    fewer fields than the header, a gzip stream cut off) or has no header."""
    path = pathlib.Path(path)
    try:
        with open_text(path) as f:
            text = f.read()
    except FileNotFoundError:
        raise GaitlabError(
            f"{path}: no such file; is {path.parent} a finished sweep's results folder?"
        ) from None
    except IsADirectoryError:
        raise GaitlabError(f"{path}: a folder, expected a CSV table") from None
    except (OSError, EOFError, UnicodeDecodeError) as err:  # gzip.BadGzipFile is an OSError
        raise GaitlabError(
            f"{path}: cannot be read ({type(err).__name__}: {err}); a copy cut short?"
        ) from None
    rows = list(csv.reader(io.StringIO(text, newline="")))
    if not rows:
        raise GaitlabError(f"{path}: empty file, expected a header row")
    if not text.endswith("\n"):
        raise GaitlabError(
            f"{path}: cut short (its last row has no line end); copy it again or rebuild it"
        )
    header, body = rows[0], rows[1:]
    for i, row in enumerate(body):
        if len(row) != len(header):
            raise GaitlabError(
                f"{path}: row {i + 1} has {len(row)} fields, the header "
                f"{len(header)}; the file is cut short or damaged"
            )
    columns = zip(*body) if body else [()] * len(header)
    return {
        name: _parse_column(np.array(values, dtype=str)) for name, values in zip(header, columns)
    }


def read_rollouts(run_dir, spec: spec_lib.SweepSpec | None = None) -> dict[str, np.ndarray]:
    """A finished run's per-rollout table (rollouts.csv or .csv.gz); GaitlabError naming the
    file unless it holds each rollout of the run's spec exactly once."""
    spec = read_spec(run_dir) if spec is None else spec
    path = rollouts_path(run_dir)
    table = read_csv(path)
    if "rollout_id" not in table:
        raise GaitlabError(f"{path}: no rollout_id column; not a sweep's rollouts table")
    check_rollout_ids(table["rollout_id"], spec.n_rollouts, f"{path}: rollouts")
    return table


def read_grid(
    run_dir, spec: spec_lib.SweepSpec | None = None, n_rollouts_rows: int | None = None
) -> dict[str, np.ndarray]:
    """A finished run's grid table; GaitlabError naming the file unless its cells count the
    spec's rollouts and rollouts.csv holds as many rows (n_rollouts_rows where the caller has
    read it; else its rows are counted), so nothing is summarized that the run lacks."""
    run_dir = pathlib.Path(run_dir)
    spec = read_spec(run_dir) if spec is None else spec
    path = run_dir / GRID_FILE
    cells = read_csv(path)
    if "n" not in cells:
        raise GaitlabError(f"{path}: no n column; not a sweep's grid table")
    counted = int(np.sum(cells["n"]))
    if counted != spec.n_rollouts:
        raise GaitlabError(
            f"{path}: its cells count {counted} rollouts, the spec "
            f"{spec.n_rollouts}; the table is cut short or of another run"
        )
    if n_rollouts_rows is None:
        n_rollouts_rows = _count_rows(rollouts_path(run_dir))
    if n_rollouts_rows != counted:
        raise GaitlabError(
            f"{rollouts_path(run_dir)}: holds {n_rollouts_rows} rollouts, "
            f"{GRID_FILE} and the spec {counted}; the table is cut short: copy "
            "it again, or remove it and manifest.json and run the sweep again "
            "with the same --out to rebuild it from chunks/"
        )
    return cells


def _count_rows(path: pathlib.Path) -> int:
    """Data rows of a CSV table (lines after the header); GaitlabError when missing."""
    try:
        with open_text(path) as f:
            return max(sum(1 for _ in f) - 1, 0)
    except FileNotFoundError:
        raise GaitlabError(
            f"{path}: no such file; is {path.parent} a finished sweep's results folder?"
        ) from None
    except (OSError, EOFError) as err:
        raise GaitlabError(
            f"{path}: cannot be read ({type(err).__name__}: {err}); a copy cut short?"
        ) from None


def read_tables(run_dir) -> tuple[spec_lib.SweepSpec, dict, dict]:
    """(spec, grid table, rollouts table) of a finished run, each checked as read_rollouts and
    read_grid do."""
    spec = read_spec(run_dir)
    rollouts = read_rollouts(run_dir, spec)
    return spec, read_grid(run_dir, spec, len(rollouts["rollout_id"])), rollouts


def _parse_column(values: np.ndarray) -> np.ndarray:
    if values.size and np.all(np.isin(values, ("True", "False"))):
        return values == "True"
    for dtype in (np.int64, np.float64):
        try:
            return values.astype(dtype)
        except ValueError:
            pass
    return values
