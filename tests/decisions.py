"""The jitted decide_footstep programs that tests/test_footstep.py and
tests/test_footstep_rounding.py share (conftest.SHARED_PROGRAMS runs both in one worker): a
single decision and a batch of them, each compiled once per dtype. The batch's region sets are
padded to BATCH_REGIONS, past the single decisions' 4 x 8, so that every batched decision also
checks that padding changes nothing."""

import jax
import jax.numpy as jnp
import numpy as np

from gaitlab.core import footstep as F
from gaitlab.core import polygon as P

BATCH_ROWS = 800  # decisions per batch
BATCH_REGIONS = (7, 12)  # (regions, vertices) of the batch's region sets

_decide = jax.jit(F.decide_footstep)

# Every argument but the strategy and the params batched (the rounding test's random decisions,
# each with its own sole and regions).
_decide_batch = jax.jit(jax.vmap(F.decide_footstep, in_axes=(None, 0, 0, 0, None)))


def decide(strategy, state, support, regions, params, region_safety=None):
    """The jitted decision; a call without region safety passes zeros (Eq. 37's term vanishes),
    so that the calls with and without it share one program."""
    if region_safety is None:
        region_safety = jnp.zeros(regions.count.shape, state.cp_m.dtype)
    return _decide(strategy, state, support, regions, params, region_safety)


def pad_regions(regions: P.Polygon, m_max: int, n_max: int) -> P.Polygon:
    """A batch of region sets (B, M, N, 2) padded as polygon.stack pads them: each polygon's
    last row repeated up to n_max rows, unused slots (count 0) up to m_max."""
    v, count = np.asarray(regions.vertices_m), np.asarray(regions.count)
    v = np.concatenate([v, np.repeat(v[..., -1:, :], n_max - v.shape[-2], axis=-2)], axis=-2)
    empty = m_max - v.shape[-3]
    v = np.concatenate([v, np.zeros((*v.shape[:-3], empty, *v.shape[-2:]), v.dtype)], axis=-3)
    count = np.concatenate([count, np.zeros((*count.shape[:-1], empty), count.dtype)], axis=-1)
    return P.Polygon(vertices_m=jnp.asarray(v), count=jnp.asarray(count))


def rows(tree):
    """Each leaf of tree repeated along a leading batch axis of BATCH_ROWS."""
    return jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (BATCH_ROWS, *jnp.shape(x))), tree)


def decide_batch(strategy, states, supports, regions, params):
    """The jitted batch of decisions (every argument but the strategy and params with a leading
    batch axis of BATCH_ROWS), the region sets padded to BATCH_REGIONS."""
    return _decide_batch(strategy, states, supports, pad_regions(regions, *BATCH_REGIONS), params)
