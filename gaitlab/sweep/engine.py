"""Running a sweep: the grid in batches through a backend, resumable, into a results folder.

    manifest = sweep.run(spec, "results/ditch")

Each batch is spec.batch_size rollouts of consecutive ids (the last one padded; a batch_size
above the grid's rollouts is lowered to it), run by the backend of spec.sim
(gaitlab.sweep.backends) and written as a chunk file as soon as its results arrive (the next
batch is launched first, so that host and device work overlap); a sweep killed and started
again with the same folder runs only the chunks that are missing, and those that fail their
check (damaged, cut short, of another range or spec: moved into chunks/damaged/ with a
warning). One sweep writes a folder at
a time: a second one is refused, naming the first (store.writer_lock). When every rollout is
in, the chunks are joined into rollouts.csv and grid.csv and the manifest is written; the
manifest describes the writer that ran the last rollouts, and lists under "writers" each
writer that wrote chunks (device, commit, rollout ranges; kept in writers.json as chunks land),
so a map finished over several machines says where each part ran; the records follow the chunk
files on disk: chunks missing from a folder (one committed without chunks/) run again, and their
old records are dropped, and a chunk its killed writer did not record is credited to it. The
joined table is checked to hold each rollout exactly once before it is written. A finished
folder is left as it is.
"""

import dataclasses
import datetime
import json
import platform
import sys
import time
import uuid
import warnings

import jax
import numpy as np
from tqdm import tqdm

from gaitlab import provenance
from gaitlab.core import footstep
from gaitlab.sim import outcomes, sharding
from gaitlab.sweep import backends, batch_memory, grid, stats, store
from gaitlab.sweep.spec import AXES, SweepSpec

ROLLOUT_COLUMNS = (
    ("rollout_id", "strategy", "strategy_code")
    + AXES
    + ("replicate", "outcome", "outcome_code", "success", "failure_time_s")
)
GRID_KEYS = ("strategy",) + AXES


@dataclasses.dataclass
class Timing:
    """Per batch of this writer: the wall time from the previous batch's results to its own
    (host work, device work and padding included: `_run_chunks`), and the valid rollouts and
    env steps in it (padding rows are not counted)."""

    call_s: list = dataclasses.field(default_factory=list)
    rollouts: list = dataclasses.field(default_factory=list)
    env_steps: list = dataclasses.field(default_factory=list)
    padding: list = dataclasses.field(default_factory=list)

    def summary(self) -> dict:
        """compile_s: first call minus the mean later call (needs two calls); rates, over valid
        rollouts, over the calls after the first when there are several, else over the one
        call; padding_rows: the rows run only to fill the last batch."""
        if not self.call_s:
            return {"calls": 0}
        steady = slice(1, None) if len(self.call_s) > 1 else slice(None)
        run_s = sum(self.call_s[steady])
        out = {
            "calls": len(self.call_s),
            "first_call_s": self.call_s[0],
            "compile_s": (
                max(0.0, self.call_s[0] - float(np.mean(self.call_s[1:])))
                if len(self.call_s) > 1
                else None
            ),
            "run_s": sum(self.call_s),
            "rates_exclude_first_call": len(self.call_s) > 1,
            "rollouts_per_s": sum(self.rollouts[steady]) / run_s,
            "padding_rows": sum(self.padding),
        }
        if self.env_steps and all(s is not None for s in self.env_steps):
            out["env_steps_per_s"] = sum(self.env_steps[steady]) / run_s
        return out


def run(spec: SweepSpec, out_dir, *, progress: bool = True) -> dict:
    """Run (or finish) the sweep of spec into out_dir; returns its manifest.

    Raises GaitlabError (a ValueError), before anything is written, when the batch size does
    not split over the local devices or needs more memory than they have, when out_dir is a
    file, holds another spec or cannot be written, when another sweep is writing it, or when
    the backend refuses the spec; and when the backend breaks its interface.
    """
    started = _now()
    spec = fit_batch_size(spec, sharding.local_mesh().size)
    sharding.check_batch_size(spec.batch_size)
    module = backends.load(spec.sim)
    if hasattr(module, "check_spec"):
        module.check_spec(spec)
    batch_memory.check(spec)
    run_dir = store.check_out(out_dir)
    with store.writer_lock(run_dir):
        return _run_locked(spec, module, run_dir, started, progress)


def fit_batch_size(spec: SweepSpec, n_devices: int) -> SweepSpec:
    """spec with its batch_size lowered to the grid's rollouts (rounded up to a multiple of
    n_devices, as sharding needs) when it is larger, with a warning: the rest would be padding."""
    fit = -(-spec.n_rollouts // n_devices) * n_devices
    if spec.batch_size <= fit:
        return spec
    warnings.warn(
        f"batch_size: {spec.batch_size} is more than the sweep's {spec.n_rollouts} "
        f"rollouts; running batches of {fit}",
        stacklevel=3,
    )
    return spec.with_batch_size(fit)


def _run_locked(spec, module, run_dir, started, progress) -> dict:
    store.prepare(run_dir, spec)
    chunks, damaged = store.check_chunks(run_dir, spec)
    for line in damaged:
        warnings.warn(f"chunks: {line}", stacklevel=3)
    todo = store.missing_ranges(spec.n_rollouts, sorted(chunks), spec.batch_size)
    n_before = spec.n_rollouts - sum(stop - start for start, stop in todo)
    manifest_path = run_dir / store.MANIFEST_FILE
    if (
        not todo
        and manifest_path.exists()
        and (run_dir / store.GRID_FILE).exists()
        and (store.rollouts_path(run_dir).exists())
    ):  # finished earlier: nothing to do
        return json.loads(manifest_path.read_text())
    lost, credited = store.reconcile_writers(run_dir, chunks)
    if lost:
        warnings.warn(
            f"out: {run_dir}: {'; '.join(lost)} (a folder committed or copied "
            "without them, or a chunk deleted or moved aside): they run again, and "
            "writers.json no longer counts them",
            stacklevel=3,
        )
    if credited:
        warnings.warn(
            f"out: {run_dir}: {'; '.join(credited)} (a writer stopped between "
            "writing a chunk and recording it): writers.json now counts them",
            stacklevel=3,
        )
    timing = Timing()
    writer = _start_writer(run_dir, started)
    spec_hash = store.spec_hash(spec)
    with tqdm(
        total=spec.n_rollouts,
        initial=n_before,
        unit="rollout",
        disable=not progress,
        desc=spec.scenario,
        dynamic_ncols=True,
    ) as bar:

        def landed(start, stop):
            writer["rollout_ranges"].append([start, stop])
            writer["finished_at"] = _now()
            store.record_writer(run_dir, writer)
            bar.update(stop - start)
            if len(timing.call_s) == 1:
                bar.set_postfix(first_call=f"{timing.call_s[0]:.1f}s")

        _run_chunks(spec, module, run_dir, todo, timing, spec_hash, writer, landed)
    rollouts = rollouts_table(spec, store.read_chunks(run_dir, spec))
    store.check_rollout_ids(
        rollouts["rollout_id"], spec.n_rollouts, f"{run_dir / store.ROLLOUTS_FILE}: rollouts"
    )
    store.write_csv(run_dir / store.ROLLOUTS_FILE, rollouts)
    store.write_csv(run_dir / store.GRID_FILE, grid_table(rollouts, spec))
    manifest = _manifest(spec, module, run_dir, writer, timing, n_before)
    store.write_json(manifest_path, manifest)
    return manifest


def _start_writer(run_dir, started: str) -> dict:
    """This writer's record (rollout_ranges filled as chunks land); warns when chunks of earlier
    writers ran other code."""
    git = provenance.git_state()
    mismatched = store.other_commits(store.read_writers(run_dir), git)
    if mismatched:
        warnings.warn(
            f"out: {run_dir}: {'; '.join(mismatched)}. The tables join those chunks "
            "with this writer's: they agree only if the rollout code is the same "
            "(the manifest lists each writer)",
            stacklevel=4,
        )
    devices = [
        {"id": d.id, "platform": d.platform, "kind": d.device_kind} for d in jax.local_devices()
    ]
    return {
        "id": uuid.uuid4().hex,
        "started_at": started,
        "finished_at": None,
        "host": platform.node(),
        "devices": devices,
        "git": git,
        "command": sys.argv,
        "rollout_ranges": [],
    }


def _run_chunks(
    spec, module, run_dir, todo, timing: Timing, spec_hash: str, writer: dict, landed
) -> None:
    """Run the batches of `todo` ((start, stop) ranges), each written as a chunk as it lands,
    then landed(start, stop).

    One batch ahead: batch k + 1 is launched (its host work done and its device work queued,
    JAX dispatching asynchronously) before batch k's results are fetched, so the host builds
    the next layouts and inputs while the device runs. timing.call_s holds the wall time
    between one batch's results and the next's (the first: from its launch), host work
    included. An error or Ctrl-C while launching a batch writes the batch in flight first
    (a second Ctrl-C stops that wait; those rollouts then run again on resume).
    """
    pending = None
    clock = time.perf_counter()

    def write_pending(since: float) -> float:
        arrived = _write_chunk(spec, run_dir, *pending, timing, since, spec_hash, writer)
        landed(*pending[:2])
        return arrived

    for start, stop in todo:
        cells = grid.pad(grid.cells(spec, np.arange(start, stop)), spec.batch_size)
        try:
            launched = module.run_batch(spec, cells)
        except BaseException:
            if pending is not None:
                write_pending(clock)
            raise
        if pending is not None:
            clock = write_pending(clock)
        pending = (start, stop, cells, launched)
    if pending is not None:
        write_pending(clock)


def _write_chunk(
    spec,
    run_dir,
    start,
    stop,
    cells,
    launched,
    timing: Timing,
    since: float,
    spec_hash: str,
    writer: dict,
) -> float:
    """Fetch and check a launched batch's results, time it from `since`, write its chunk;
    returns the time its results arrived."""
    results = backends.check_results(spec.sim, launched, cells["valid"])
    arrived = time.perf_counter()
    timing.call_s.append(arrived - since)
    n = stop - start
    timing.rollouts.append(n)
    timing.padding.append(spec.batch_size - n)
    timing.env_steps.append(int(results["env_steps"][:n].sum()) if "env_steps" in results else None)
    store.write_chunk(
        run_dir,
        start,
        stop,
        {
            "rollout_id": cells["rollout_id"][:n],
            **{name: values[:n] for name, values in results.items()},
        },
        spec_hash=spec_hash,
        writer=writer,
    )
    return arrived


def rollouts_table(spec: SweepSpec, results: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """One row per rollout: its cell, strategy and outcome names, success, then the statistics."""
    cells = grid.cells(spec, results["rollout_id"])
    strategy_name = {int(footstep.STRATEGY_NAMES[s]): s for s in spec.strategies}
    code = results["outcome"].astype(np.int32)
    table = {
        "rollout_id": cells["rollout_id"],
        "strategy": np.array([strategy_name[c] for c in cells["strategy"]]),
        "strategy_code": cells["strategy"],
        **{name: cells[name] for name in AXES},
        "replicate": cells["replicate"],
        "outcome": np.array([outcomes.NAMES[c] for c in code]),
        "outcome_code": code,
        "success": code == outcomes.SUCCESS,
        "failure_time_s": results["failure_time_s"],
    }
    table.update(
        {
            name: values
            for name, values in results.items()
            if name not in table and name != "outcome"
        }
    )
    return table


def stat_columns(rollouts: dict[str, np.ndarray]) -> list[str]:
    """The columns of a rollouts table after the fixed ones: failure time and statistics."""
    return ["failure_time_s"] + [name for name in rollouts if name not in ROLLOUT_COLUMNS]


def grid_table(
    rollouts: dict[str, np.ndarray], spec: SweepSpec | None = None
) -> dict[str, np.ndarray]:
    """rollouts aggregated per strategy and cell of the axes (see gaitlab.stats.aggregate).

    A drawn axis of spec (spec.drawn) is aggregated over: its column holds the distribution's
    text (e.g. "uniform(-60, 60)") in every row.
    """
    drawn = {} if spec is None else spec.drawn
    n = len(rollouts["rollout_id"])
    grouped = {**rollouts, **{name: np.full(n, dist.text) for name, dist in drawn.items()}}
    return stats.aggregate(grouped, GRID_KEYS, stat_columns(rollouts))


def _now() -> str:
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


def _manifest(spec, module, run_dir, writer: dict, timing: Timing, n_before: int) -> dict:
    info = module.compile_info(spec) if callable(getattr(module, "compile_info", None)) else None
    return {
        "scenario": spec.scenario,
        "sim": spec.sim,
        "backend": {"module": module.__name__, "info": info},
        "rollouts_total": spec.n_rollouts,
        "rollouts_this_writer": spec.n_rollouts - n_before,
        "rollouts_resumed": n_before,
        "batch_size": spec.batch_size,
        "started_at": writer["started_at"],
        "finished_at": _now(),
        "timing": timing.summary(),
        "devices": writer["devices"],
        "packages": {"python": platform.python_version(), **provenance.package_versions()},
        "command": writer["command"],
        "git": writer["git"],
        "writers": store.read_writers(run_dir),
        "grid_order": list(grid.ORDER),
        "outcome_codes": {str(c): n for c, n in outcomes.NAMES.items()},
        "strategy_codes": {s: int(footstep.STRATEGY_NAMES[s]) for s in spec.strategies},
        "files": {
            "spec": store.SPEC_FILE,
            "rollouts": store.ROLLOUTS_FILE,
            "grid": store.GRID_FILE,
            "chunks": store.CHUNKS_DIR,
            "writers": store.WRITERS_FILE,
        },
    }


def describe(manifest: dict, run_dir) -> str:
    """A few lines for the terminal: what ran, how long compiling and running took, how fast."""
    t = manifest["timing"]
    lines = [
        f"{run_dir}: {manifest['rollouts_total']} rollouts of {manifest['scenario']} "
        f"({manifest['sim']}), {manifest['rollouts_this_writer']} run now, "
        f"{manifest['rollouts_resumed']} resumed"
    ]
    if t["calls"]:
        compile_s = "n/a (one call)" if t["compile_s"] is None else f"{t['compile_s']:.1f} s"
        rate = f"{t['rollouts_per_s']:.3g} rollouts/s"
        if "env_steps_per_s" in t:
            rate += f", {t['env_steps_per_s']:.3g} env-steps/s"
        devices = manifest["devices"]
        padding = (
            f" ({t['padding_rows']} padding rows not counted)" if t.get("padding_rows") else ""
        )
        lines.append(
            f"compile ~{compile_s}, run {t['run_s']:.1f} s in {t['calls']} calls of "
            f"{manifest['batch_size']}; {rate}{padding} on {len(devices)} x "
            f"{devices[0]['kind']}"
        )
    writers = manifest.get("writers", [])
    if len(writers) > 1:
        lines.append(
            f"chunks from {len(writers)} writers: "
            + "; ".join(
                f"{sum(b - a for a, b in s['rollout_ranges'])} rollouts on "
                f"{len(s['devices'])} x {s['devices'][0]['kind']} at {str(s['git']['commit'])[:7]}"
                for s in writers
            )
        )
    return "\n".join(lines)
