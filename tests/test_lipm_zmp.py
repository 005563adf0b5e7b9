"""LIPM, capture point and the analytic ZMP against closed forms and numerical references."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from gaitlab.core import lipm, zmp

pytestmark = pytest.mark.usefixtures("x64")

W = float(np.sqrt(9.80665 / 1.0))
analytic_zmp = jax.jit(zmp.analytic_zmp)


def test_omega_and_capture_point_closed_forms():
    assert float(lipm.omega(0.8)) == pytest.approx(np.sqrt(9.80665 / 0.8))
    assert np.isfinite(float(lipm.omega(0.0))) and np.isfinite(float(lipm.omega(-1.0)))
    cp = lipm.capture_point(jnp.array([0.1, -0.2]), jnp.array([0.5, 0.3]), 2.0)
    np.testing.assert_allclose(cp, [0.35, -0.05])
    np.testing.assert_allclose(lipm.cp_velocity(cp, jnp.array([0.0, 0.0]), 2.0), 2.0 * cp)


@given(
    st.floats(-0.3, 0.3),
    st.floats(-1.0, 1.0),
    st.floats(-0.2, 0.2),
    st.floats(-0.5, 0.5),
    st.floats(0.0, 1.0),
)
def test_com_propagation_matches_numerical_integration(x0, v0, z0, zdot, t):
    """Exact COM under constant and linear ZMP (Eq. 1) against scipy's RK45 in float64."""
    sol = solve_ivp(
        lambda s, y: [y[1], W**2 * (y[0] - (z0 + zdot * s))],
        (0, t),
        [x0, v0],
        rtol=1e-11,
        atol=1e-12,
    )
    x, v = lipm.propagate_com_linear_zmp(jnp.asarray(x0), jnp.asarray(v0), z0, zdot, W, t)
    assert float(x) == pytest.approx(sol.y[0, -1], abs=1e-8)
    assert float(v) == pytest.approx(sol.y[1, -1], abs=1e-8)
    # Eq. 14: the CP of the propagated state equals the propagated CP (constant ZMP).
    xc, vc = lipm.propagate_com_constant_zmp(jnp.asarray(x0), jnp.asarray(v0), z0, W, t)
    cp_t = lipm.capture_point(xc, vc, W)
    assert float(cp_t) == pytest.approx(float(lipm.propagate_cp(x0 + v0 / W, z0, W, t)), abs=1e-10)


def test_reference_zmp_eq9():
    cur, nxt = jnp.array([0.0, 0.1]), jnp.array([0.2, -0.1])
    ref = lambda t: np.asarray(zmp.reference_zmp(t, 0.3, 0.4, cur, nxt))  # noqa: E731
    np.testing.assert_allclose(ref(0.0), cur)
    np.testing.assert_allclose(ref(0.3), cur)
    np.testing.assert_allclose(ref(0.35), [0.1, 0.0], atol=1e-15)
    np.testing.assert_allclose(ref(0.4), nxt)
    np.testing.assert_allclose(zmp.reference_zmp(0.2, 0.1, 0.1, cur, nxt), nxt)  # no double support


def _qp_reference_zmp(cp0, z_cur, z_next, x_f, t_s, t_d, k=40000):
    """Problem (5)-(7) solved directly: piecewise-constant ZMP, exact CP map, KKT in closed form."""
    h = t_d / k
    t_mid = (np.arange(k) + 0.5) * h
    frac = np.clip((t_mid - t_s) / max(t_d - t_s, 1e-12), 0.0, 1.0) * (t_mid > t_s)
    zref = z_cur + frac * (z_next - z_cur)
    ends = (np.arange(k) + 1) * h
    g = (1.0 - np.exp(W * h)) * np.exp(W * (t_d - ends))  # cp(T) = e^{wT} cp0 + g . z
    b = x_f - np.exp(W * t_d) * cp0
    lam = (b - g @ zref) / (g @ g / h)
    return zref[0] + lam * g[0] / h


@pytest.mark.parametrize("t_s, t_d", [(0.5, 0.6), (0.3, 0.3), (-0.05, 0.08), (0.05, 0.7)])
def test_eq10_equals_direct_solution_of_problem_5_7(t_s, t_d):
    cp0, z_cur, z_next, x_f = 0.05, 0.0, 0.22, 0.25
    got = float(analytic_zmp(jnp.asarray(cp0), z_cur, z_next, x_f, t_s, t_d, W))
    assert got == pytest.approx(_qp_reference_zmp(cp0, z_cur, z_next, x_f, t_s, t_d), abs=2e-5)


@pytest.mark.parametrize("t_s, t_d", [(0.5, 0.6), (0.45, 0.45), (-0.05, 0.1)])
def test_cp_reaches_landing_point_at_liftoff_under_eq10(t_s, t_d):
    """Integrating the LIPM with the ZMP of Eq. 10, re-evaluated every 0.1 ms from the measured
    CP, brings the CP to the landing point at T_d (both branches of Eq. 10); the error is
    O(dt^2) from the sample-and-hold."""
    dt = 1e-4
    com, vel = np.array([0.0, 0.02]), np.array([0.35, -0.1])
    z_cur, z_next, x_f = np.array([0.0, 0.0]), np.array([0.2, -0.2]), np.array([0.28, -0.18])
    step = jax.jit(
        lambda c, v, ts, td: lipm.propagate_com_constant_zmp(
            c,
            v,
            zmp.analytic_zmp(lipm.capture_point(c, v, W), z_cur, z_next, x_f, ts, td, W),
            W,
            dt,
        )
    )
    n = int(round(t_d / dt))
    c, v = jax.lax.fori_loop(
        0,
        n,
        lambda i, cv: step(*cv, t_s - i * dt, t_d - i * dt),
        (jnp.asarray(com), jnp.asarray(vel)),
    )
    np.testing.assert_allclose(lipm.capture_point(c, v, W), x_f, atol=1e-6)


def test_analytic_zmp_is_finite_at_its_singular_limits():
    args = (jnp.asarray([0.1, 0.0]), jnp.zeros(2), jnp.asarray([0.2, 0.2]), jnp.asarray([0.3, 0.2]))
    for t_s, t_d in [(0.0, 0.0), (-0.1, 0.0), (1e-9, 1e-9), (0.5, 0.5), (5.0, 5.0)]:
        for w in [1e-3, W, 50.0]:
            out = analytic_zmp(*args, t_s, t_d, w)
            assert np.all(np.isfinite(out)), (t_s, t_d, w)


def test_float32_in_float32_out():
    out = analytic_zmp(
        jnp.asarray([0.1, 0.0], jnp.float32),
        jnp.zeros(2, jnp.float32),
        jnp.asarray([0.2, 0.2], jnp.float32),
        jnp.asarray([0.3, 0.2], jnp.float32),
        jnp.float32(0.4),
        jnp.float32(0.5),
        jnp.float32(W),
    )
    assert out.dtype == jnp.float32
    ref = analytic_zmp(
        jnp.asarray([0.1, 0.0]),
        jnp.zeros(2),
        jnp.asarray([0.2, 0.2]),
        jnp.asarray([0.3, 0.2]),
        0.4,
        0.5,
        W,
    )
    np.testing.assert_allclose(out, ref, atol=1e-5)
