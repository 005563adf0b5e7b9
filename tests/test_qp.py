"""gaitlab.core.qp against a brute-force KKT enumeration and scipy, in float64."""

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.optimize
from hypothesis import given, settings
from hypothesis import strategies as st

from gaitlab.core import qp

pytestmark = pytest.mark.usefixtures("x64")

solve = jax.jit(qp.solve)


def kkt_reference(h, g, a, b):
    """The exact minimizer by enumerating active sets of at most n rows (float64 NumPy): the
    one whose KKT point is primal and dual feasible with the least objective."""
    n, m = len(g), len(b)
    best = None
    for k in range(min(n, m) + 1):
        for rows in itertools.combinations(range(m), k):
            rows = list(rows)
            kkt = np.zeros((n + k, n + k))
            kkt[:n, :n] = h
            kkt[:n, n:], kkt[n:, :n] = a[rows].T, a[rows]
            try:
                sol = np.linalg.solve(kkt, np.concatenate([-g, b[rows]]))
            except np.linalg.LinAlgError:
                continue
            x, lam = sol[:n], sol[n:]
            if np.all(lam >= -1e-10) and np.all(a @ x - b <= 1e-10):
                f = 0.5 * x @ h @ x + g @ x
                if best is None or f < best[0]:
                    best = (f, x)
    return best[1]


def random_qp(rng, n, m, spread=3.0):
    low = rng.normal(size=(n, n))
    h = (low @ low.T + 0.05 * np.eye(n)) * 10.0 ** rng.uniform(-1.0, spread)
    g = rng.normal(size=n) * 10.0
    a = rng.normal(size=(m, n))
    b = a @ rng.normal(size=n) + rng.uniform(0.0, 2.0, m)  # feasible by construction
    return h, g, a, b


M_MAX = 12
OWN_N = 4  # the unknowns of the instances also solved at their own shape


@pytest.mark.slow
def test_random_instances_match_the_kkt_enumeration_to_1e6():
    # Each instance as the solver's users pass it, its m rows padded to M_MAX with inactive
    # ones (a compile per n), and at its own shape where n is OWN_N and m is 1 or M_MAX (a
    # compile each).
    rng, pad_rng = np.random.default_rng(0), np.random.default_rng(10)
    own_shapes = set()
    for _ in range(150):
        n, m = int(rng.integers(2, 6)), int(rng.integers(1, M_MAX + 1))
        h, g, a, b = random_qp(rng, n, m)
        ref = kkt_reference(h, g, a, b)
        pad_a = np.concatenate([a, pad_rng.normal(size=(M_MAX - m, n))])
        pad_b = np.concatenate([b, pad_rng.normal(size=M_MAX - m) - 10.0])  # violated if active
        runs = [(h, g, pad_a, pad_b, np.arange(M_MAX) < m)]
        if n == OWN_N and m in (1, M_MAX):
            runs.append((h, g, a, b))
            own_shapes.add(m)
        for args in runs:
            out = solve(*map(jnp.asarray, args))
            assert bool(out.converged)
            np.testing.assert_allclose(out.x, ref, atol=1e-6 * (1.0 + np.max(np.abs(ref))))
            assert float(out.objective) == pytest.approx(
                0.5 * ref @ h @ ref + g @ ref, rel=1e-9, abs=1e-9
            )
    assert own_shapes == {1, M_MAX}  # both unpadded shapes were drawn


@pytest.mark.slow
def test_random_instances_match_scipy_slsqp():
    rng = np.random.default_rng(1)
    for _ in range(40):
        h, g, a, b = random_qp(rng, 3, 12, spread=2.0)
        out = solve(*map(jnp.asarray, (h, g, a, b)))
        scale = np.abs(h).max()  # SLSQP's line search wants an objective of order 1
        ref = scipy.optimize.minimize(
            lambda x, h=h, g=g, s=scale: (0.5 * x @ h @ x + g @ x) / s,
            np.zeros(3),
            jac=lambda x, h=h, g=g, s=scale: (h @ x + g) / s,
            method="SLSQP",
            constraints=[
                dict(type="ineq", fun=lambda x, a=a, b=b: b - a @ x, jac=lambda x, a=a: -a)
            ],
            options=dict(ftol=1e-14, maxiter=1000),
        )
        # (SLSQP may end on "positive directional derivative" at the optimum: check feasibility)
        assert np.all(a @ ref.x - b <= 1e-9)
        np.testing.assert_allclose(out.x, ref.x, atol=1e-6 * (1.0 + np.max(np.abs(ref.x))))


def test_multipliers_satisfy_the_kkt_conditions():
    rng = np.random.default_rng(2)
    h, g, a, b = random_qp(rng, 3, 10)
    out = solve(*map(jnp.asarray, (h, g, a, b)))
    x, z = np.asarray(out.x), np.asarray(out.z)
    np.testing.assert_allclose(h @ x + g + a.T @ z, 0.0, atol=1e-7 * (1 + np.abs(g).max()))
    assert np.all(z >= 0.0)
    np.testing.assert_allclose(z * (b - a @ x), 0.0, atol=1e-8 * (1 + np.abs(b).max()))


def test_unconstrained_and_inactive_problems_give_the_closed_form():
    rng = np.random.default_rng(3)
    h, g, a, b = random_qp(rng, 3, 5)
    none = solve(*map(jnp.asarray, (h, g, a, b)), jnp.zeros(5, bool))
    np.testing.assert_allclose(none.x, -np.linalg.solve(h, g), rtol=1e-12)
    assert bool(none.converged) and float(none.max_violation) == 0.0
    loose = solve(*map(jnp.asarray, (h, g, a, a @ -np.linalg.solve(h, g) + 1.0)))
    np.testing.assert_allclose(loose.x, -np.linalg.solve(h, g), rtol=1e-9)


@pytest.mark.slow
@settings(max_examples=50)
@given(st.integers(0, 2**31 - 1), st.sampled_from([1, 6]))  # a compile per padding
def test_inactive_rows_do_not_change_a_result(seed, extra):
    rng = np.random.default_rng(seed)
    h, g, a, b = random_qp(rng, 3, 6)
    small = solve(*map(jnp.asarray, (h, g, a, b)))
    pad_a = np.concatenate([a, rng.normal(size=(extra, 3))])
    pad_b = np.concatenate([b, rng.normal(size=extra) - 10.0])  # would be violated if active
    active = np.arange(6 + extra) < 6
    big = solve(*map(jnp.asarray, (h, g, pad_a, pad_b, active)))
    # Equal to the solver's accuracy (a reduction over more rows may sum in another order, so
    # that the iterations stop one step apart).
    np.testing.assert_allclose(small.x, big.x, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(small.z, big.z[:6], rtol=1e-4, atol=1e-6)
    assert np.all(np.asarray(big.z[6:]) == 0.0)


@pytest.mark.slow
def test_an_infeasible_problem_is_flagged_and_finite():
    h, g = np.eye(2), np.zeros(2)
    a = np.array([[1.0, 0.0], [-1.0, 0.0]])
    b = np.array([-1.0, -1.0])  # x <= -1 and x >= 1
    out = solve(*map(jnp.asarray, (h, g, a, b)))
    assert not bool(out.converged) and float(out.max_violation) > 0.1
    assert np.all(np.isfinite(out.x)) and np.isfinite(float(out.objective))


@pytest.mark.slow
def test_vmap_equals_the_plain_call():
    rng = np.random.default_rng(4)
    probs = [random_qp(rng, 3, 8) for _ in range(6)]
    batch = [jnp.asarray(np.stack(x)) for x in zip(*probs)]
    out = jax.jit(jax.vmap(qp.solve))(*batch)
    for i, p in enumerate(probs):
        one = solve(*map(jnp.asarray, p))
        np.testing.assert_allclose(out.x[i], one.x, rtol=1e-12, atol=1e-12)


@pytest.mark.slow
def test_float32_solves_a_well_scaled_instance():
    rng = np.random.default_rng(5)
    h, g, a, b = random_qp(rng, 3, 10, spread=0.5)
    ref = kkt_reference(h, g, a, b)
    out = solve(*(jnp.asarray(x, jnp.float32) for x in (h, g, a, b)))
    assert out.x.dtype == jnp.float32
    np.testing.assert_allclose(out.x, ref, atol=2e-4 * (1.0 + np.max(np.abs(ref))))
