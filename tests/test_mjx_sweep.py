"""The MJX sweep's host set-up: the per-layout shared inputs give each rollout exactly the
inputs that gaitlab.sim.mjx.inputs.env_inputs builds for it alone."""

import pathlib

import jax
import numpy as np
import pytest

from gaitlab.sim.mjx import inputs as mjx_inputs
from gaitlab.sweep import backend_mjx, grid, spec

SPEC = pathlib.Path(__file__).resolve().parents[1] / "sweeps" / "force-gap.toml"


@pytest.mark.slow
def test_row_inputs_equal_env_inputs_row_by_row():
    sp = spec.load(SPEC)
    ids = np.array([0, 1, 64, 4865, 30000, 95999])  # shared and distinct layouts
    cells = grid.cells(sp, ids)
    layouts, batch = backend_mjx.row_inputs(sp, cells)
    assert len({id(lay) for lay in layouts}) < len(ids)  # some rows share their layout
    seeds = grid.layout_seeds(sp.seed, ids)
    cfg = backend_mjx.config_for(sp)
    for i, layout in enumerate(layouts):
        alone = mjx_inputs.env_inputs(
            layout,
            cfg,
            int(cells["strategy"][i]),
            float(cells["push_force_n"][i]),
            float(cells["push_duration_s"][i]),
            np.deg2rad(float(cells["push_direction_deg"][i])),
            float(cells["push_onset_s"][i]),
            seed=1 + int(seeds[i]),
        )
        row = jax.tree_util.tree_map(lambda x, i=i: x[i], batch)
        for a, b in zip(jax.tree_util.tree_leaves(alone), jax.tree_util.tree_leaves(row)):
            assert a.dtype == b.dtype and np.array_equal(a, b)
