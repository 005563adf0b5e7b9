"""decide_footstep's strategy switch over all seven strategies: the other published methods
through it equal their own modules' decisions, and a batch mixing strategies gives every robot
the decision it gets alone (bit for bit)."""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gaitlab.core import capture_region, dcm_timing
from gaitlab.core import footstep as F
from gaitlab.core import polygon as P

W = 3.13
SOLE = (-0.095, 0.115, -0.065, 0.065)
METHODS = {
    F.Strategy.CAPTURE_REGION: capture_region.decide,
    F.Strategy.DCM_TIMING: dcm_timing.decide,
}
# decide_footstep on a batch of robots, each under its own traced strategy code (as in the
# rollouts, where each env carries its strategy): one jitted function for every call below.
DECIDE = jax.jit(jax.vmap(F.decide_footstep, in_axes=(0, 0, None, None, None)))
BATCH = 70


def every(code):
    """(BATCH,) codes, all `code`."""
    return jnp.full(BATCH, int(code), jnp.int32)


def inputs(batch, seed=0):
    """float32 states around a ditch's two regions and a slanted third one, the reach limit on."""
    rng = np.random.default_rng(seed)
    f = lambda v: jnp.asarray(v, jnp.float32)  # noqa: E731
    states = F.StepState(
        cp_m=f(rng.uniform([-0.1, -0.3], [0.6, 0.4], (batch, 2))),
        omega_per_s=f(np.full(batch, W)),
        foot_pos_m=f(rng.uniform(-0.02, 0.02, (batch, 2))),
        foot_yaw_rad=f(rng.uniform(-0.3, 0.3, batch)),
        nominal_landing_m=f(rng.uniform([-0.1, 0.1], [0.4, 0.3], (batch, 2))),
        time_to_liftoff_s=f(rng.uniform(0.2, 0.8, batch)),
        t_min_s=f(np.full(batch, 0.2)),
        t_max_s=f(np.full(batch, 1.5)),
        swing_foot_m=f(rng.uniform(-0.3, 0.0, (batch, 2))),
        swing_s_per_m=f(np.full(batch, 0.6)),
        lead_s=f(np.full(batch, 0.1)),
    )
    regs = P.stack(
        [
            P.rectangle(-0.3, 0.2, 0.05, 0.35, n_max=8),
            P.rectangle(0.5, 1.2, 0.05, 0.35, n_max=8),
            P.from_points([(0.2, -0.4), (0.6, -0.3), (0.5, 0.0), (0.25, -0.05)], 8),
        ],
        4,
        8,
    )
    return states, P.rectangle(*SOLE, n_max=8), regs, F.step_params(torque_max_nm=(21.0, 130.0))


def assert_same(a, b):
    for name, x in vars(a).items():
        np.testing.assert_array_equal(np.asarray(x), np.asarray(getattr(b, name)), err_msg=name)


@pytest.mark.slow
@pytest.mark.parametrize("code", sorted(METHODS))
def test_the_switch_gives_the_method_s_own_decision(code):
    states, sole, regs, params = inputs(BATCH)
    own = jax.jit(jax.vmap(METHODS[code], in_axes=(0, None, None, None)))(
        states, sole, regs, params
    )
    by_int = jax.jit(jax.vmap(lambda s: F.decide_footstep(int(code), s, sole, regs, params)))(
        states
    )
    traced = DECIDE(every(code), states, sole, regs, params)
    assert_same(by_int, own)
    np.testing.assert_allclose(traced.landing_m, own.landing_m, atol=1e-6)
    np.testing.assert_allclose(traced.time_to_liftoff_s, own.time_to_liftoff_s, atol=1e-6)
    np.testing.assert_array_equal(traced.region, own.region)
    # The methods change something in this set-up: a test of the switch, not of no-ops.
    paper = DECIDE(every(F.Strategy.POSITION_TIME), states, sole, regs, params)
    assert np.any(np.abs(np.asarray(own.landing_m) - np.asarray(paper.landing_m)) > 1e-3)
    assert np.all(np.asarray(own.cog_torque_nm) == 0.0)


@pytest.mark.slow
def test_a_batch_mixing_all_seven_strategies_decides_each_robot_as_alone():
    states, sole, regs, params = inputs(BATCH, seed=1)
    codes = jnp.asarray(np.arange(BATCH) % len(F.Strategy), jnp.int32)
    mixed = DECIDE(codes, states, sole, regs, params)
    for code in F.Strategy:
        # every robot under this one code (rows decide independently), then its rows
        rows = np.flatnonzero(np.asarray(codes) == int(code))
        pick = functools.partial(lambda x, rows: x[rows], rows=rows)
        alone = DECIDE(every(code), states, sole, regs, params)
        assert_same(jax.tree.map(pick, mixed), jax.tree.map(pick, alone))


def test_every_strategy_has_a_name():
    assert sorted(int(s) for s in F.STRATEGY_NAMES.values()) == [int(s) for s in F.Strategy]
    assert F.strategy_from_name("capture-region") == F.Strategy.CAPTURE_REGION
    assert F.strategy_from_name("dcm-timing") == F.Strategy.DCM_TIMING
