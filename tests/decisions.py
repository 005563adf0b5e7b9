"""The jitted decide_footstep programs that tests/test_footstep.py and
tests/test_footstep_rounding.py share (conftest.SHARED_PROGRAMS runs both in one worker): a
single decision and a batch of them, each compiled once per dtype."""

import jax
import jax.numpy as jnp

from gaitlab.core import footstep as F

_decide = jax.jit(F.decide_footstep)

# Every argument but the strategy and the params batched (the rounding test's random decisions,
# each with its own sole and regions).
decide_batch = jax.jit(jax.vmap(F.decide_footstep, in_axes=(None, 0, 0, 0, None)))


def decide(strategy, state, support, regions, params, region_safety=None):
    """The jitted decision; a call without region safety passes zeros (Eq. 37's term vanishes),
    so that the calls with and without it share one program."""
    if region_safety is None:
        region_safety = jnp.zeros(regions.count.shape, state.cp_m.dtype)
    return _decide(strategy, state, support, regions, params, region_safety)
