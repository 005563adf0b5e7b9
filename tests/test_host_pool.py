"""A batch's host-side inputs built in worker processes equal those built in one process (the
MJX backend's layouts, regions, initial states and pushes, bit for bit)."""

import jax
import numpy as np
import pytest

from gaitlab.sweep import backend_mjx, grid, host_pool
from gaitlab.sweep import spec as sweep_spec


@pytest.mark.slow
def test_row_inputs_in_two_workers_equal_those_built_in_process():
    spec = sweep_spec.load("sweeps/field-push-cpu.toml")
    cells = grid.cells(spec, np.arange(0, spec.n_rollouts, 3))  # 20 rows, fields and pushes
    layouts, env = backend_mjx.row_inputs(spec, cells, workers=0)
    layouts2, env2 = backend_mjx.row_inputs(spec, cells, workers=2)
    leaves, leaves2 = jax.tree_util.tree_leaves(env), jax.tree_util.tree_leaves(env2)
    assert len(leaves) == len(leaves2) > 10
    for a, b in zip(leaves, leaves2):
        assert a.dtype == b.dtype and np.array_equal(a, b)
    for a, b in zip(layouts, layouts2, strict=True):
        assert np.array_equal(a.top_center_m, b.top_center_m)
        assert np.array_equal(a.rpy_rad, b.rpy_rad)


def test_workers_by_default_and_from_the_environment(monkeypatch):
    monkeypatch.delenv("GAITLAB_HOST_WORKERS", raising=False)
    assert host_pool.workers_for(100_000) == 0  # a CPU backend: the cores run rollouts
    monkeypatch.setenv("GAITLAB_HOST_WORKERS", "3")
    assert host_pool.workers_for(10) == 3
    monkeypatch.setenv("GAITLAB_HOST_WORKERS", "many")
    with pytest.raises(ValueError, match="GAITLAB_HOST_WORKERS: must be an integer"):
        host_pool.workers_for(10)
