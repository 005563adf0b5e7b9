"""controller.pelvis_drop (reach-aware pelvis height, opt-in): in double support the pelvis is
lowered, at a bounded rate and by a bounded amount, so that the rear foot stays within reach;
omega (Eq. 2) follows the COM height commanded. Disabled (the default), nothing changes."""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gaitlab.core import lipm
from gaitlab.humanoid import gait, robot
from gaitlab.humanoid.params import ControllerParams
from gaitlab.humanoid.pelvis_drop import commanded_omega, pelvis_drop

DT = robot.TIMESTEP_S
PELVIS_Z = robot.NOMINAL_PELVIS_HEIGHT_M  # commanded pelvis height over a floor at z = 0
REAR_X = 0.0


def _double_support(front_x=0.6):
    """Left foot in front (the next support), right foot behind at REAR_X, double support."""
    feet = jnp.asarray(
        [[front_x, 0.09, robot.ANKLE_HEIGHT_M], [REAR_X, -0.09, robot.ANKLE_HEIGHT_M]], jnp.float32
    )
    return gait.GaitState.standing(feet).replace(
        phase=jnp.int32(gait.PHASE_DOUBLE), stance_side=jnp.int32(0), steps_done=jnp.int32(1)
    )


@functools.cache
def _drop_fn(**overrides):
    params = ControllerParams.make("full", **overrides)
    return jax.jit(lambda xy, g, prev: pelvis_drop(xy, jnp.float32(PELVIS_Z), g, prev, params, DT))


def _need(pelvis_x, margin):
    """The lowering that puts the rear hip exactly thigh + shank - margin from its ankle."""
    reach = robot.THIGH_LENGTH_M + robot.SHANK_LENGTH_M - margin
    dh = pelvis_x - REAR_X  # hip and foot at the same y
    hip_z = PELVIS_Z + robot.HIP_OFFSET_M[1, 2]
    return max(hip_z - robot.ANKLE_HEIGHT_M - np.sqrt(reach**2 - dh**2), 0.0)


def test_disabled_by_default_gives_no_lowering():
    fn = _drop_fn()
    d = fn(jnp.asarray([0.5, 0.0], jnp.float32), _double_support(), jnp.float32(0.0))
    assert float(d) == 0.0


def test_lowering_follows_the_rear_legs_need_at_the_bounded_rate():
    margin, rate = 0.02, 0.1
    fn = _drop_fn(pelvis_reach_margin_m=margin, pelvis_drop_rate_mps=rate)
    g, xy = _double_support(), jnp.asarray([0.45, 0.0], jnp.float32)
    need = _need(0.45, margin)
    assert 0.02 < need < 0.1
    d, ds = jnp.float32(0.0), []
    for _ in range(400):
        d = fn(xy, g, d)
        ds.append(float(d))
    assert np.max(np.diff(np.r_[0.0, ds])) <= rate * DT * (1 + 1e-4)  # never faster than rate
    assert ds[-1] == pytest.approx(need, abs=1e-5)  # then exactly the need
    # Within reach (pelvis over the middle) it comes back up at the same rate.
    up = fn(jnp.asarray([0.25, 0.0], jnp.float32), g, d)
    assert float(d) - float(up) == pytest.approx(rate * DT, rel=1e-3)


def test_only_the_rear_foot_in_double_support_counts_and_the_lowering_is_bounded():
    fn = _drop_fn(pelvis_reach_margin_m=0.02, pelvis_drop_max_m=0.05, pelvis_drop_rate_mps=100.0)
    g = _double_support(front_x=1.2)
    # Pelvis right over the rear foot: the front (landing) foot, 1.2 m away, does not count.
    assert float(fn(jnp.asarray([REAR_X, 0.0], jnp.float32), g, jnp.float32(0.0))) == 0.0
    # Far beyond the rear foot: lowered by the bound only.
    out = fn(jnp.asarray([0.8, 0.0], jnp.float32), g, jnp.float32(0.0))
    assert float(out) == pytest.approx(0.05)
    # Single support: nothing to keep on the ground (it returns towards 0).
    ss = g.replace(phase=jnp.int32(gait.PHASE_SINGLE))
    assert float(fn(jnp.asarray([0.8, 0.0], jnp.float32), ss, jnp.float32(0.0))) == 0.0


def test_commanded_omega_is_eq_2_at_the_lowered_com_height():
    params = ControllerParams.make("full")
    np.testing.assert_allclose(
        float(commanded_omega(0.04, params)),
        np.sqrt(lipm.GRAVITY_MPS2 / (params.com_height_m - 0.04)),
        rtol=1e-6,
    )


@pytest.mark.parametrize(
    "field, value",
    [("pelvis_reach_margin_m", -0.01), ("pelvis_drop_max_m", -0.1), ("pelvis_drop_rate_mps", 0.0)],
)
def test_bad_pelvis_drop_fields_are_refused_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        ControllerParams.make("full", **{field: value}).check()
