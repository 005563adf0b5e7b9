"""Timing helpers shared by the benchmarks, and the JSON they write (device named)."""

import json
import pathlib
import platform
import time

import jax
import numpy as np

from gaitlab import provenance


def timed(fn, *args, repeats=3, to_host=False):
    """(median run time [s], compile time [s]) of fn(*args): first call minus the median;
    to_host: each call until its result is copied to the host (else until it is ready)."""
    finish = jax.device_get if to_host else jax.block_until_ready
    t0 = time.perf_counter()
    finish(fn(*args))
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        finish(fn(*args))
        times.append(time.perf_counter() - t0)
    med = float(np.median(times))
    return med, first - med


def device_name() -> str:
    dev = jax.devices()[0]
    return (
        getattr(dev, "device_kind", dev.platform)
        if dev.platform != "cpu"
        else (
            f"cpu ({platform.processor() or platform.machine()}, {jax.local_device_count()} device)"
        )
    )


def write(rows, out: pathlib.Path, benchmark: str = "math"):
    """Write {benchmark, device, jax, git (the commit and whether the code differed from it),
    rows} as JSON; returns the document."""
    out.parent.mkdir(parents=True, exist_ok=True)
    doc = dict(
        benchmark=benchmark,
        device=device_name(),
        jax=jax.__version__,
        git=provenance.git_state(),
        rows=rows,
    )
    out.write_text(json.dumps(doc, indent=2))
    return doc
