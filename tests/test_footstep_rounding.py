"""Rounding at the RCR bound and at the deficient-length threshold (Eq. 31-35), float32 and float64.

A landing point clipped to the RCR at the nominal time (Eq. 14) and then projected onto a region
sits on the RCR bound of one axis up to rounding; the decision must not depend on which side of
the bound the rounding puts it. Likewise a deficient length (Eq. 34) below the rounding of the
lengths it is computed from is no deficiency (case (e), no torque).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from decisions import BATCH_ROWS, decide, decide_batch

from gaitlab.core import footstep as F
from gaitlab.core import polygon as P

# long: many compiled float32 and float64 decisions
pytestmark = [pytest.mark.usefixtures("x64"), pytest.mark.slow]

W = float(np.sqrt(9.80665))
# The configuration of a decision where the balance point is clipped to the RCR's lower y bound
# at the nominal time and projected onto the left edge (x = 0.443) of a region ahead.
CP = (-0.085, 0.1177)
SOLE = (-0.09, 0.124, -0.067, 0.072)  # x_min, x_max, y_min, y_max of the support sole
T0, T_MIN, T_MAX = 0.2734, 0.2, 2.0
EDGE_X = 0.443


def _lo_y(dtype):
    """The RCR's lower y bound at T0 as the decision computes it in dtype (Eq. 14)."""
    f = lambda v: jnp.asarray(v, dtype)  # noqa: E731
    u0 = jnp.exp(jnp.minimum(f(W) * f(T0), F.MAX_OMEGA_T))
    return u0 * (f(CP[1]) - f(SOLE[3])) + f(SOLE[3])


def _ulps(x, k):
    """x moved by k ulps of its own dtype (k may be negative)."""
    x = np.asarray(x)
    for _ in range(abs(k)):
        x = np.nextafter(x, np.array(np.inf if k > 0 else -np.inf, x.dtype))
    return x


@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
def test_rcr_step_time_does_not_flip_within_rounding_of_the_bound(dtype):
    """Eq. 31-32 over both axes: y on its bound needs no new time, so x's time holds; a point a
    few ulps beyond the bound counts as on it (else y's time, ~T0, wins as the lower one)."""
    f = lambda v: jnp.asarray(v, dtype)  # noqa: E731
    zmin, zmax = f([SOLE[0], SOLE[2]]), f([SOLE[1], SOLE[3]])
    u0 = jnp.exp(jnp.minimum(f(W) * f(T0), F.MAX_OMEGA_T))
    lo_y = np.asarray(_lo_y(dtype))
    # x alone: the point beyond the upper x bound needs u* = (x - zmin_x) / (cp_x - zmin_x).
    t_x = np.log((EDGE_X - SOLE[0]) / (CP[0] - SOLE[0])) / W
    for k in range(-4, 5):
        p = jnp.stack([f(EDGE_X), f(_ulps(lo_y, k))])
        modified, t = F.rcr_step_time(p, f(CP), zmin, zmax, f(W), u0)
        assert bool(modified)
        assert float(t) == pytest.approx(t_x, rel=1e-5), k


def _decide(dtype, region_top_y):
    """The clipped-then-projected decision (full strategy) with the region's top edge at
    region_top_y: the landing's y is min(lo_y, region_top_y) up to rounding."""
    f = lambda v: jnp.asarray(v, dtype)  # noqa: E731
    state = F.StepState(
        cp_m=f(CP),
        omega_per_s=f(W),
        foot_pos_m=f([0.0, 0.0]),
        foot_yaw_rad=f(0.0),
        nominal_landing_m=f([-0.2, 0.0]),
        time_to_liftoff_s=f(T0),
        t_min_s=f(T_MIN),
        t_max_s=f(T_MAX),
    )
    top = np.asarray(region_top_y).astype(np.float64)  # exact in either dtype
    corners = np.array([[EDGE_X, top - 0.3], [0.7, top - 0.3], [0.7, top], [EDGE_X, top]])
    verts = np.concatenate([corners, np.repeat(corners[-1:], 4, axis=0)])
    # In a set of 4 regions (3 empty) and a sole of 8 rows: test_footstep.py's decision shapes.
    regions = P.Polygon(
        vertices_m=f(np.concatenate([verts[None], np.zeros((3, 8, 2))])),
        count=jnp.asarray([4, 0, 0, 0], jnp.int32),
    )
    support = P.rectangle(*SOLE, n_max=8, dtype=np.float64)
    support = P.Polygon(vertices_m=f(support.vertices_m), count=jnp.asarray(support.count))
    return decide(jnp.int32(F.Strategy.FULL), state, support, regions, F.step_params(dtype=dtype))


@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
def test_decision_is_continuous_across_the_rcr_bound(dtype):
    """Moving the landing point by a few ulps across the RCR bound (via the region's top edge)
    changes the step time and the torque by a small amount, not by a jump to another time."""
    lo_y = np.asarray(_lo_y(dtype))
    ref = _decide(dtype, lo_y)
    assert int(ref.region) == 0 and int(ref.case) == F.Case.F_TORQUE
    for k in range(-8, 9):
        d = _decide(dtype, _ulps(lo_y, k))
        np.testing.assert_allclose(d.landing_m, ref.landing_m, atol=1e-6)
        assert float(d.time_to_liftoff_s) == pytest.approx(
            float(ref.time_to_liftoff_s), abs=1e-5
        ), k
        np.testing.assert_allclose(d.cog_torque_nm, ref.cog_torque_nm, atol=1e-2, err_msg=str(k))
        assert int(d.case) == int(ref.case)


# ------------------------------------------------------------------ random decisions, both dtypes


def random_decisions(n, seed=0, m_max=4, n_max=8):
    """n random decisions (StepState, support, regions batched over n) as float32-exact float64
    NumPy arrays: CP, nominal landing and nominal time around a support foot anywhere with yaw 0,
    a randomly sized sole and 1-4 axis-aligned rectangular regions. Axis-aligned in the foot
    frame so that a landing point on an RCR bound is on it in exact arithmetic too."""
    rng = np.random.default_rng(seed)
    foot = rng.uniform(-1.0, 1.0, (n, 2))
    sole_lo = -rng.uniform([0.08, 0.06], [0.1, 0.07], (n, 2))
    sole_hi = rng.uniform([0.11, 0.06], [0.13, 0.075], (n, 2))
    cp = foot + rng.uniform([-0.1, -0.15], [0.4, 0.15], (n, 2))
    nominal = foot + rng.uniform([-0.1, -0.3], [0.4, 0.3], (n, 2))
    t0 = rng.uniform(0.2, 0.6, n)
    centre = foot[:, None] + rng.uniform([-0.2, -0.5], [0.9, 0.5], (n, m_max, 2))
    half = rng.uniform(0.03, 0.3, (n, m_max, 2))
    count = np.where(np.arange(m_max)[None] < rng.integers(1, m_max + 1, n)[:, None], 4, 0)

    def rect(lo, hi, n_rows):  # CCW from the lowest-then-leftmost corner, padded
        x0, y0, x1, y1 = lo[..., 0], lo[..., 1], hi[..., 0], hi[..., 1]
        c = np.stack(
            [
                np.stack([x0, y0], -1),
                np.stack([x1, y0], -1),
                np.stack([x1, y1], -1),
                np.stack([x0, y1], -1),
            ],
            axis=-2,
        )
        pad = np.repeat(c[..., -1:, :], n_rows - 4, axis=-2)
        return np.concatenate([c, pad], axis=-2)

    r32 = lambda x: np.asarray(x, np.float32).astype(np.float64)  # noqa: E731
    support = (r32(rect(foot + sole_lo, foot + sole_hi, 4)), np.full(n, 4, np.int32))
    regions = (r32(rect(centre - half, centre + half, n_max)), count.astype(np.int32))
    state = dict(
        cp_m=r32(cp),
        omega_per_s=r32(np.full(n, W)),
        foot_pos_m=r32(foot),
        foot_yaw_rad=np.zeros(n),
        nominal_landing_m=r32(nominal),
        time_to_liftoff_s=r32(t0),
        t_min_s=r32(np.full(n, 0.2)),
        t_max_s=r32(np.full(n, 1.5)),
    )
    return state, support, regions


def decide_random(decisions, dtype, strategy=F.Strategy.FULL):
    """The decisions of `random_decisions` computed in dtype (NumPy outputs)."""
    state, support, regions = decisions
    f = lambda v: jnp.asarray(v, dtype)  # noqa: E731
    st = F.StepState(**{k: f(v) for k, v in state.items()})
    sup = P.Polygon(vertices_m=f(support[0]), count=jnp.asarray(support[1]))
    reg = P.Polygon(vertices_m=f(regions[0]), count=jnp.asarray(regions[1]))
    return jax.device_get(
        decide_batch(jnp.int32(strategy), st, sup, reg, F.step_params(dtype=dtype))
    )


def test_float32_decisions_agree_with_float64_on_random_decisions():
    """Same (float32-exact) inputs, both dtypes: the same step time and torque, and the same
    Fig. 5 case except where float64's deficient length is within float32's rounding of the
    threshold (a deficiency float32 cannot resolve)."""
    decisions = random_decisions(BATCH_ROWS, seed=1)
    d32, d64 = decide_random(decisions, jnp.float32), decide_random(decisions, jnp.float64)
    dt = np.abs(d32.time_to_liftoff_s - d64.time_to_liftoff_s)
    assert np.sum(dt > 1e-3) == 0, np.nonzero(dt > 1e-3)
    dtau = np.max(np.abs(d32.cog_torque_nm - d64.cog_torque_nm), axis=1)
    assert np.sum(dtau > 0.5) == 0, np.nonzero(dtau > 0.5)
    # float64's deficient length in float32 ulps of the lengths it comes from (Eq. 34: the
    # landing, the sole's bound and e^{w T} (cp - bound), e^{w T} with relative error ~(1 + w T)).
    state, support, _ = decisions
    foot, t = state["foot_pos_m"], d64.time_to_liftoff_s
    cp, sole = state["cp_m"] - foot, support[0] - foot[:, None]
    zmin, zmax, u = sole.min(axis=1), sole.max(axis=1), np.exp(W * t)[:, None]
    scale = (
        np.abs(d64.landing_m - foot)
        + np.maximum(np.abs(zmin), np.abs(zmax))
        + (1 + W * t)[:, None] * u * np.maximum(np.abs(cp - zmin), np.abs(cp - zmax))
    )
    ulps = np.max(np.abs(d64.deficient_length_m) / (np.finfo(np.float32).eps * scale), axis=1)
    unresolved = (d64.case == F.Case.F_TORQUE) & (ulps < 64)
    differ = d32.case != d64.case
    assert np.sum(differ & ~unresolved) == 0, np.nonzero(differ & ~unresolved)
    # Both labels (e) and (f) occur, and few decisions are left out of the comparison.
    assert np.sum(d64.case == F.Case.E_RCR_TIME) > 100 and np.sum(d64.case == F.Case.F_TORQUE) > 100
    assert np.sum(unresolved) <= 8
