"""Splitting a sweep's batch over all local devices with `jax.sharding`.

One 1-D mesh, axis "batch", over `jax.local_devices()`. Per-row arrays (leading axis = batch)
are placed with their rows split evenly over it; a jitted, vmapped rollout of such inputs then
runs on every device at once, and the rows' results do not depend on the device count.
"""

import functools

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

BATCH_AXIS = "batch"


@functools.cache
def local_mesh() -> Mesh:
    """The 1-D mesh over this process's devices, axis BATCH_AXIS."""
    return Mesh(np.array(jax.local_devices()), (BATCH_AXIS,))


def check_batch_size(batch_size: int, mesh: Mesh | None = None) -> None:
    """ValueError unless batch_size splits evenly over the mesh's devices."""
    n = (mesh or local_mesh()).size
    if batch_size % n:
        lower, upper = max(n, batch_size // n * n), (batch_size // n + 1) * n
        raise ValueError(
            f"batch_size: {batch_size} does not split over {n} local devices; use a "
            f"multiple of {n} (e.g. {lower} or {upper})"
        )


def shard_rows(tree, mesh: Mesh | None = None):
    """Every array leaf of a pytree on the mesh, its leading (batch) axis split over the devices."""
    mesh = mesh or local_mesh()
    rows = NamedSharding(mesh, PartitionSpec(BATCH_AXIS))
    for leaf in jax.tree_util.tree_leaves(tree):
        if np.ndim(leaf) == 0:
            raise ValueError("shard_rows: every array needs a leading batch axis; got a scalar")
        check_batch_size(np.shape(leaf)[0], mesh)
    return jax.device_put(tree, rows)
