"""Whether a sweep's batch fits in memory, checked before anything is allocated.

A batch of B rollouts holds B rows of the engine's host arrays (cells, their padded copy, the
results and the chunk being written) and, on the devices, B rollouts' state of the backend. The
estimate is per rollout and deliberately low (it refuses only what cannot fit), so that a batch
size far too large for the machine is refused in one line rather than by an allocation error.
"""

import os

import jax

from gaitlab.errors import GaitlabError

# Host bytes per batch row: cell columns (61 B) twice, results (~20 columns of 8 B) twice, the
# chunk's bytes, and a backend's host-side inputs (the pendulum's padded regions, 544 B).
HOST_BYTES_PER_ROLLOUT = 1024
# Device bytes per rollout, by `sim`: the pendulum's from XLA's memory analysis of its compiled
# batched rollout (arguments, outputs and temporaries: 6.5e3 B a row at batch 64 to 256, CPU);
# the humanoid's from its GPU memory in use at batch 32768 with capped contacts (1.49 GB).
DEVICE_BYTES_PER_ROLLOUT = {"lipm": 6_500, "mjx": 45_000}


def available_bytes() -> dict:
    """{"host": physical memory [B], "device": the local devices' memory limits summed [B], or
    None where they do not report one (CPU devices share the host's)}."""
    host = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    limits = []
    for d in jax.local_devices():
        stats = d.memory_stats() if callable(getattr(d, "memory_stats", None)) else None
        limits.append((stats or {}).get("bytes_limit"))
    device = sum(limits) if limits and all(limits) else None
    return {"host": host, "device": device}


def _gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB"


def check(spec) -> None:
    """GaitlabError naming the memory a batch of spec.batch_size rollouts needs when it is more
    than the machine has, with the largest batch_size that fits."""
    have = available_bytes()
    on_device = DEVICE_BYTES_PER_ROLLOUT.get(spec.sim, 0)
    needs = [("host", HOST_BYTES_PER_ROLLOUT + (0 if have["device"] else on_device))]
    if have["device"]:
        needs.append(("device", on_device))
    for where, per_rollout in needs:
        need = spec.batch_size * per_rollout
        if per_rollout and need > have[where]:
            raise GaitlabError(
                f"batch_size: {spec.batch_size} rollouts per call need about {_gib(need)} of "
                f"{where} memory ({per_rollout} B a rollout for sim = {spec.sim!r}), more than "
                f"the {_gib(have[where])} here; use a batch_size of at most "
                f"{have[where] // per_rollout}"
            )
