"""Worker processes that build a batch's host-side inputs in parallel (layouts, regions,
initial states), so that a random layout per rollout keeps up with the device.

Each row's inputs depend on its cell alone, so a batch split into parts and built in several
processes equals the batch built in one. The workers are spawned once per process (not
forked: the parent's JAX holds threads and an accelerator) and run JAX on the CPU only.
GAITLAB_HOST_WORKERS sets their number (0 or 1: build in the calling process); by default,
with an accelerator (on a CPU the cores already run the rollouts), batches of at least
MIN_ROWS rows use min(MAX_WORKERS, cpu count - 2) workers. Spawned workers import the main
module again: a script that runs a sweep needs the `if __name__ == "__main__":` idiom;
where the workers cannot start, the batch is built in the calling process, with a warning.
"""

import concurrent.futures
import functools
import multiprocessing
import os
import warnings

import numpy as np

MIN_ROWS = 2048  # smaller batches are built in the calling process (a part's overhead)
MAX_WORKERS = 12


def workers_for(n_rows: int) -> int:
    """Worker processes for a batch of n_rows rows (0: build it in the calling process)."""
    given = os.environ.get("GAITLAB_HOST_WORKERS")
    if given is not None:
        try:
            return max(0, int(given))
        except ValueError:
            raise ValueError(f"GAITLAB_HOST_WORKERS: must be an integer, got {given!r}") from None
    import jax

    if n_rows < MIN_ROWS or jax.default_backend() == "cpu":
        return 0
    workers = min(MAX_WORKERS, (os.cpu_count() or 1) - 2)
    return workers if workers >= 2 else 0


def _init_worker() -> None:
    import jax

    jax.config.update("jax_platforms", "cpu")


@functools.cache
def _pool(workers: int) -> concurrent.futures.ProcessPoolExecutor:
    return concurrent.futures.ProcessPoolExecutor(
        workers, mp_context=multiprocessing.get_context("spawn"), initializer=_init_worker
    )


def map_parts(fn, columns: dict, workers: int, *args) -> list:
    """[fn(part, *args) for each part], the rows of columns (a dict of (B, ...) arrays) split
    into `workers` consecutive parts, each call in a worker process (fn and args picklable);
    one call in the calling process where workers <= 1."""
    if workers <= 1:
        return [fn(columns, *args)]
    n_rows = len(next(iter(columns.values())))
    parts = [p for p in np.array_split(np.arange(n_rows), workers) if p.size]
    try:
        futures = [
            _pool(workers).submit(fn, {k: v[p] for k, v in columns.items()}, *args) for p in parts
        ]
        return [f.result() for f in futures]
    except concurrent.futures.process.BrokenProcessPool:
        _pool.cache_clear()
        os.environ["GAITLAB_HOST_WORKERS"] = "0"  # once is enough
        warnings.warn(
            "host workers: the worker processes could not start (a script without "
            '`if __name__ == "__main__":`?); building the inputs in this process '
            "(GAITLAB_HOST_WORKERS=0 does so without trying)",
            stacklevel=3,
        )
        return [fn(columns, *args)]
