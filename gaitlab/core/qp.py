"""A small dense convex QP solver for jit and vmap: min 1/2 x'Hx + g'x subject to A x <= b.

For the few-variable, few-constraint problems of a footstep decision, solved for every robot,
region and tick: gaitlab.core.dcm_timing with solver "qp" (3 variables, up to N_MAX + 6 rows); its
default solver uses the problem's structure instead, and the tests check the two against each
other and against scipy. A primal-dual interior-point method with Mehrotra's
predictor-corrector (Wright, "Primal-Dual Interior-Point Methods", SIAM 1997, ch. 10; the QP
form of Nocedal & Wright, "Numerical Optimization", Sec. 16.6), run for a fixed number of
iterations so that one program serves every instance. Each iteration solves one n x n system
by a Cholesky factorization written out for the static n: elementwise operations that batch
and fuse, where a LAPACK call per tiny matrix would loop over the batch.

Why not a library: jaxopt (its OSQP and BoxOSQP) is deprecated and unmaintained, and the JAX
OSQP/ADMM ports are first-order methods whose accuracy after a fixed iteration count depends on
the conditioning (here the weights span 1 to 1000); an interior-point method needs a few tens
of iterations on strictly convex problems of this size, to about 1e-10 in float64.

The iterations stop moving once the mean complementarity is at the dtype's precision (smaller
only ill-conditions the reduced system), and the iterate nearest to the KKT conditions is
returned, so that a float32 solve whose last steps lose precision keeps its best point; in
float32 the accuracy is that of the reduced system, which degrades with the conditioning.
Rows can be switched off with `active` (padding of a region set): they take no part (slack
fixed at 1, multiplier at 0), so padding changes a result only by round-off.
"""

import flax.struct
import jax
import jax.numpy as jnp

ITERATIONS = 30  # Mehrotra steps; float64 reaches round-off well before this on our sizes
STEP_FRACTION = 0.99  # fraction of the step to the boundary of s, z > 0
TOLERANCE = 1e-6  # `converged`: residuals and mean complementarity below this (scaled;
# float32: 1000 eps)
MU_FLOOR = 1.0  # iterations stop once the mean complementarity is below this x eps (scaled)


@flax.struct.dataclass
class Solution:
    """Result of `solve` for one problem.

    x (n,): the minimizer. z (m,): multipliers of A x <= b (0 for inactive rows).
    objective (): 1/2 x'Hx + g'x. converged (): residuals within TOLERANCE (float32: 1000 eps).
    max_violation (): largest (A x - b)_i over active rows (<= 0 when feasible).
    """

    x: jax.Array
    z: jax.Array
    objective: jax.Array
    converged: jax.Array
    max_violation: jax.Array


def _cholesky_solve(k, r):
    """k^-1 r for a symmetric positive definite k (n, n) and r (n,), n static (unrolled)."""
    n = k.shape[-1]
    low = [[None] * n for _ in range(n)]
    for j in range(n):
        d = k[j, j] - sum(low[j][p] * low[j][p] for p in range(j))
        low[j][j] = jnp.sqrt(
            jnp.maximum(d, jnp.finfo(k.dtype).eps * jnp.abs(k[j, j]) + jnp.finfo(k.dtype).tiny)
        )
        for i in range(j + 1, n):
            low[i][j] = (k[i, j] - sum(low[i][p] * low[j][p] for p in range(j))) / low[j][j]
    y = [None] * n
    for i in range(n):
        y[i] = (r[i] - sum(low[i][p] * y[p] for p in range(i))) / low[i][i]
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = (y[i] - sum(low[p][i] * x[p] for p in range(i + 1, n))) / low[i][i]
    return jnp.stack(x)


def _matvec(a, x):
    """a (m, n) times x (n,), as products and one sum (no library call when batched)."""
    return jnp.sum(a * x[None, :], axis=1)


def _rmatvec(a, y):
    """a' y for a (m, n) and y (m,)."""
    return jnp.sum(a * y[:, None], axis=0)


def _max_step(v, dv, active):
    """Largest alpha in (0, 1] with v + alpha dv >= 0 over active entries (v > 0 there)."""
    ratio = jnp.where(active & (dv < 0.0), -v / jnp.where(dv < 0.0, dv, -1.0), jnp.inf)
    return jnp.minimum(1.0, jnp.min(ratio))


def solve(h, g, a, b, active=None, iterations: int = ITERATIONS) -> Solution:
    """Minimize 1/2 x'Hx + g'x subject to A x <= b (one problem; vmap for many).

    Args:
      h: (n, n) symmetric positive definite. g: (n,).
      a: (m, n), b: (m,): the inequality rows.
      active: optional (m,) bool, rows to enforce (default all).
      iterations: fixed number of predictor-corrector steps.
    Returns a Solution. An infeasible problem ends with converged False and
    max_violation > 0; the returned x is then the last iterate (finite).
    """
    dtype = g.dtype
    m = b.shape[0]
    active = jnp.ones((m,), bool) if active is None else jnp.asarray(active, bool)
    a = jnp.where(active[:, None], a, 0.0)
    b = jnp.where(active, b, 1.0)
    n_active = jnp.maximum(jnp.sum(active), 1).astype(dtype)
    eps = jnp.finfo(dtype).eps
    tiny = jnp.finfo(dtype).tiny
    scale = 1.0 + jnp.max(jnp.abs(g)) + jnp.max(jnp.where(active, jnp.abs(b), 0.0))
    mu_floor = MU_FLOOR * eps * scale

    # Start: the unconstrained minimizer, slacks at least 1, multipliers 1 (inactive: 0).
    x = _cholesky_solve(h, -g)
    s = jnp.where(active, jnp.maximum(b - _matvec(a, x), 1.0), 1.0)
    z = jnp.where(active, 1.0, 0.0).astype(dtype)

    def newton(x, s, z, r_d, r_p, r_c):
        """Direction of the KKT system reduced to (H + A' (z/s) A) dx = rhs."""
        w = jnp.where(active, z / s, 0.0)
        k = h + jnp.sum(a[:, :, None] * (w[:, None, None] * a[:, None, :]), axis=0)
        rhs = -r_d - _rmatvec(a, w * r_p - jnp.where(active, r_c / s, 0.0))
        dx = _cholesky_solve(k, rhs)
        dz = jnp.where(active, w * (_matvec(a, dx) + r_p) - r_c / s, 0.0)
        ds = jnp.where(active, -(r_c + s * dz) / z, 0.0)
        return dx, ds, dz

    def residuals(x, s, z):
        r_d = _matvec(h, x) + g + _rmatvec(a, z)
        r_p = jnp.where(active, _matvec(a, x) + s - b, 0.0)
        mu = jnp.sum(jnp.where(active, s * z, 0.0)) / n_active
        return r_d, r_p, mu

    def merit(r_d, r_p, mu):
        """Scaled distance to the KKT conditions, for keeping the best iterate."""
        return (jnp.max(jnp.abs(r_d)) + jnp.max(jnp.abs(r_p)) + mu) / scale

    def step(_, carry):
        (x, s, z), best = carry
        r_d, r_p, mu = residuals(x, s, z)
        here = merit(r_d, r_p, mu)
        best = jax.tree.map(
            lambda new, old: jnp.where(here < best[1], new, old), ((x, s, z), here), best
        )
        # Predictor (affine scaling), then the centring-corrector of Mehrotra.
        dx_a, ds_a, dz_a = newton(x, s, z, r_d, r_p, jnp.where(active, s * z, 0.0))
        alpha_a = jnp.minimum(_max_step(s, ds_a, active), _max_step(z, dz_a, active))
        mu_a = jnp.sum(jnp.where(active, (s + alpha_a * ds_a) * (z + alpha_a * dz_a), 0.0))
        sigma = jnp.clip((mu_a / n_active / jnp.maximum(mu, tiny)) ** 3, 0.0, 1.0)
        r_c = jnp.where(active, s * z + ds_a * dz_a - sigma * mu, 0.0)
        dx, ds, dz = newton(x, s, z, r_d, r_p, r_c)
        alpha = STEP_FRACTION * jnp.minimum(_max_step(s, ds, active), _max_step(z, dz, active))
        # A direction that is not finite (the system has lost its precision) is not taken.
        finite = jnp.all(jnp.isfinite(dx)) & jnp.all(jnp.isfinite(ds)) & jnp.all(jnp.isfinite(dz))
        alpha = jnp.where((mu <= mu_floor) | ~finite, 0.0, jnp.minimum(alpha, 1.0))
        dx, ds, dz = (jnp.where(finite, v, 0.0) for v in (dx, ds, dz))
        s_new = jnp.where(active, jnp.maximum(s + alpha * ds, tiny), 1.0)
        z_new = jnp.where(active, jnp.maximum(z + alpha * dz, 0.0), 0.0)
        return (x + alpha * dx, s_new, z_new), best

    start = (x, s, z)
    last, best = jax.lax.fori_loop(
        0, iterations, step, (start, (start, jnp.asarray(jnp.inf, dtype)))
    )
    final = merit(*residuals(*last))
    x, s, z = jax.tree.map(lambda new, old: jnp.where(final <= best[1], new, old), last, best[0])
    viol = jnp.max(jnp.where(active, _matvec(a, x) - b, -jnp.inf))
    r_d, _, mu = residuals(x, s, z)
    tol = jnp.maximum(TOLERANCE, 1000.0 * eps) * scale
    converged = (jnp.max(jnp.abs(r_d)) <= tol) & (viol <= tol) & (mu <= tol)
    objective = jnp.sum(x * (0.5 * _matvec(h, x) + g))
    return Solution(
        x=x,
        z=z,
        objective=objective,
        converged=converged,
        max_violation=jnp.where(jnp.any(active), viol, 0.0),
    )
