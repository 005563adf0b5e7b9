"""Strategy dcm-timing (Khadiv et al.'s QP) against scipy, a closed form and its constraints."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.optimize
import shapely.geometry as sg
import shapely.ops
from scipy.spatial import ConvexHull

from gaitlab.core import dcm_timing as D
from gaitlab.core import footstep as F
from gaitlab.core import polygon as P

pytestmark = pytest.mark.usefixtures("x64")

W = float(np.sqrt(9.80665 / 1.0))
SOLE = (-0.095, 0.115, -0.065, 0.065)
WEIGHTS = (D.DEFAULT.step_weight, D.DEFAULT.tau_weight, D.DEFAULT.offset_weight)
solve_regions = jax.jit(D.solve_regions, static_argnames="config")
decide = jax.jit(D.decide, static_argnames="config")


def support():
    return P.rectangle(*SOLE, n_max=8, dtype=np.float64)


def stack(polys, m_max=4, n_max=8):
    return P.stack([P.from_points(p, n_max, np.float64) for p in polys], m_max, n_max, np.float64)


def state(cp, nominal, t0=0.5, t_min=0.3, t_max=1.5, foot=(0.0, 0.0), yaw=0.0):
    f = lambda v: jnp.asarray(v, jnp.float64)  # noqa: E731
    return F.StepState(
        cp_m=f(cp),
        omega_per_s=f(W),
        foot_pos_m=f(foot),
        foot_yaw_rad=f(yaw),
        nominal_landing_m=f(nominal),
        time_to_liftoff_s=f(t0),
        t_min_s=f(t_min),
        t_max_s=f(t_max),
    )


def scipy_reference(cp, nominal, t0, t_min, t_max, region=None, box=None):
    """The 5-variable QP of the module docstring, (u_x, u_y, tau, b_x, b_y) with its equality
    u + b = x_CP tau, solved by SLSQP (float64). Returns (u, T, cost)."""
    a_u, a_t, a_b = WEIGHTS
    cp, nominal = np.asarray(cp, float), np.asarray(nominal, float)
    tau_nom, lo, hi = np.exp(W * t0), np.exp(W * t_min), np.exp(W * t_max)
    scale = a_t * tau_nom**2  # keep the objective of order 1 for the line search

    def cost(v):
        u, tau, b = v[:2], v[2], v[3:]
        return (
            a_u * np.sum((u - nominal) ** 2) + a_t * (tau - tau_nom) ** 2 + a_b * np.sum(b**2)
        ) / scale

    cons = [
        dict(type="eq", fun=lambda v: v[:2] + v[3:] - cp * v[2]),
        dict(type="ineq", fun=lambda v: np.array([v[2] - lo, hi - v[2]])),
    ]
    if region is not None:
        e = np.roll(region, -1, axis=0) - region
        normal = np.stack([e[:, 1], -e[:, 0]], 1) / np.linalg.norm(e, axis=1, keepdims=True)
        offset = np.sum(normal * region, axis=1)
        cons.append(dict(type="ineq", fun=lambda v: offset - normal @ v[:2]))
    if box is not None:
        cons.append(
            dict(
                type="ineq",
                fun=lambda v: np.array(
                    [v[0] - box[0], box[1] - v[0], v[1] - box[2], box[3] - v[1]]
                ),
            )
        )
    start = np.concatenate([nominal, [tau_nom], cp * tau_nom - nominal])
    res = scipy.optimize.minimize(
        cost, start, method="SLSQP", constraints=cons, options=dict(ftol=1e-15, maxiter=2000)
    )
    return res.x[:2], np.log(res.x[2]) / W, cost(res.x) * scale


def structured_reference(cp, nominal, t0, t_min, t_max, region):
    """The exact minimizer by the problem's structure (float64 NumPy and shapely): for fixed
    tau the best u_T is the projection onto the region of u_bar(tau) = (a_u u_nom + a_b x_CP
    tau) / (a_u + a_b), so the cost is a convex, C1, piecewise quadratic function of tau whose
    pieces (inside, nearest an edge, nearest a vertex) have closed-form stationary points."""
    a_u, a_t, a_b = WEIGHTS
    cp, nominal = np.asarray(cp, float), np.asarray(nominal, float)
    tau_nom, lo, hi = np.exp(W * t0), np.exp(W * t_min), np.exp(W * t_max)
    k, s = a_u * a_b / (a_u + a_b), a_u + a_b
    u0, gv = a_u * nominal / s, a_b * cp / s
    shape = sg.Polygon(region)

    def value(tau):
        ubar = u0 + tau * gv
        near = np.asarray(shapely.ops.nearest_points(shape, sg.Point(ubar))[0].coords[0])
        return (
            a_t * (tau - tau_nom) ** 2
            + k * np.sum((nominal - cp * tau) ** 2)
            + s * np.sum((ubar - near) ** 2)
        ), near

    base_num, base_den = a_t * tau_nom + k * cp @ nominal, a_t + k * cp @ cp
    cands = [lo, hi, base_num / base_den]
    e = np.roll(region, -1, axis=0) - region
    normal = np.stack([e[:, 1], -e[:, 0]], 1) / np.linalg.norm(e, axis=1, keepdims=True)
    for n_, v in zip(normal, region):
        alpha, beta = n_ @ (u0 - v), n_ @ gv  # edge line: alpha + beta tau
        cands.append((base_num - s * alpha * beta) / (base_den + s * beta * beta))
        d = u0 - v  # vertex: |d + tau gv|^2
        cands.append((base_num - s * d @ gv) / (base_den + s * gv @ gv))
    cands = np.clip(cands, lo, hi)
    vals = [value(t)[0] for t in cands]
    tau = cands[int(np.argmin(vals))]
    return value(tau)[1], np.log(tau) / W, min(vals)


def random_convex(rng, centre, size):
    pts = centre + rng.uniform(-size, size, (7, 2))
    return pts[ConvexHull(pts).vertices]


def random_instance(rng):
    cp = rng.uniform([-0.1, -0.2], [0.4, 0.3])
    nominal = rng.uniform([-0.1, 0.1], [0.3, 0.3])
    t0 = rng.uniform(0.3, 0.8)
    t_min, t_max = rng.uniform(0.15, t0), rng.uniform(t0, 1.6)
    region = random_convex(rng, rng.uniform([-0.2, -0.2], [0.8, 0.5]), rng.uniform(0.05, 0.3))
    return cp, nominal, t0, t_min, t_max, region


def run_one(cp, nominal, t0, t_min, t_max, region, config=D.DEFAULT):
    regs = stack([region], m_max=1)
    valid = jnp.asarray([True])
    land, theta, cost, feas, conv = solve_regions(
        jnp.asarray(cp),
        jnp.asarray(nominal),
        jnp.asarray(W),
        jnp.asarray(t0),
        jnp.asarray(t_min),
        jnp.asarray(t_max),
        regs,
        valid,
        config=config,
    )
    t = t0 + np.log(float(theta[0])) / W
    return np.asarray(land[0]), t, float(cost[0]), bool(feas[0]), bool(conv[0])


@pytest.mark.slow
def test_random_instances_match_scipy_and_the_structured_solution_to_1e6():
    rng = np.random.default_rng(0)
    for _ in range(40):
        inst = random_instance(rng)
        u, t, cost, feasible, converged = run_one(*inst)
        assert feasible and converged
        u_s, t_s, cost_s = structured_reference(*inst)
        np.testing.assert_allclose(u, u_s, atol=1e-6)
        assert t == pytest.approx(t_s, abs=1e-6)
        assert cost == pytest.approx(cost_s, rel=1e-6, abs=1e-9)
        u_q, t_q, cost_q = scipy_reference(*inst)
        np.testing.assert_allclose(u, u_q, atol=1e-6)
        assert t == pytest.approx(t_q, abs=1e-6)


@pytest.mark.slow
def test_the_interior_point_solver_gives_the_exact_solution():
    qp_config = D.DcmTimingConfig(solver="qp")
    rng = np.random.default_rng(5)
    for _ in range(20):
        inst = random_instance(rng)
        u, t, cost, _, _ = run_one(*inst)
        u_q, t_q, cost_q, feasible, converged = run_one(*inst, config=qp_config)
        assert feasible and converged
        np.testing.assert_allclose(u_q, u, atol=1e-6)
        assert t_q == pytest.approx(t, abs=1e-6)
        assert cost_q == pytest.approx(cost, rel=1e-6, abs=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("solver", ["exact", "qp"])
def test_the_kinematic_box_is_a_constraint(solver):
    box = (-0.1, 0.25, 0.05, 0.3)
    config = D.DcmTimingConfig(box_m=box, solver=solver)
    rng = np.random.default_rng(1)
    for _ in range(10):
        cp, nominal, t0, t_min, t_max, region = random_instance(rng)
        big = np.array([[-2.0, -2.0], [2.0, -2.0], [2.0, 2.0], [-2.0, 2.0]])
        u, t, _, feasible, _ = run_one(cp, nominal, t0, t_min, t_max, big, config)
        assert feasible
        assert box[0] - 1e-9 <= u[0] <= box[1] + 1e-9 and box[2] - 1e-9 <= u[1] <= box[3] + 1e-9
        u_q, t_q, _ = scipy_reference(cp, nominal, t0, t_min, t_max, box=box)
        np.testing.assert_allclose(u, u_q, atol=1e-6)
        assert t == pytest.approx(t_q, abs=1e-6)


def test_without_constraints_the_closed_form():
    """Free u_T: u = (a_u u_nom + a_b x_CP tau) / (a_u + a_b) and
    tau = (a_tau tau_nom + K x_CP . u_nom) / (a_tau + K |x_CP|^2), K = a_u a_b / (a_u + a_b)."""
    a_u, a_t, a_b = WEIGHTS
    cp, nominal, t0 = np.array([0.12, -0.03]), np.array([0.05, 0.2]), 0.5
    big = np.array([[-5.0, -5.0], [5.0, -5.0], [5.0, 5.0], [-5.0, 5.0]])
    u, t, _, _, _ = run_one(cp, nominal, t0, 0.01, 3.0, big)
    k = a_u * a_b / (a_u + a_b)
    tau = (a_t * np.exp(W * t0) + k * cp @ nominal) / (a_t + k * cp @ cp)
    assert t == pytest.approx(np.log(tau) / W, abs=1e-9)
    np.testing.assert_allclose(u, (a_u * nominal + a_b * cp * tau) / (a_u + a_b), atol=1e-9)


@pytest.mark.slow
def test_a_robot_on_its_plan_keeps_the_nominal_step():
    nominal, t0 = np.array([0.1, 0.2]), 0.6
    cp = nominal * np.exp(-W * t0)  # the CP that reaches the landing point at T_d
    regs = stack([[(-0.2, 0.1), (0.4, 0.1), (0.4, 0.4), (-0.2, 0.4)]])
    d = decide(state(cp, nominal, t0=t0), support(), regs, F.step_params(dtype=jnp.float64))
    np.testing.assert_allclose(d.landing_m, nominal, atol=1e-8)
    assert float(d.time_to_liftoff_s) == pytest.approx(t0, abs=1e-8)
    assert int(d.region) == 0 and int(d.status) == 0
    assert np.all(np.asarray(d.cog_torque_nm) == 0.0)


def test_the_lowest_cost_region_wins_and_time_stays_in_its_bounds():
    rng = np.random.default_rng(2)
    for _ in range(8):
        cp, nominal, t0, t_min, t_max, _ = random_instance(rng)
        polys = [random_convex(rng, rng.uniform([-0.2, -0.2], [0.8, 0.5]), 0.15) for _ in range(3)]
        costs = [structured_reference(cp, nominal, t0, t_min, t_max, p) for p in polys]
        d = decide(
            state(cp, nominal, t0, t_min, t_max),
            support(),
            stack(polys),
            F.step_params(dtype=jnp.float64),
        )
        best = int(np.argmin([c[2] for c in costs]))
        assert int(d.region) == best
        np.testing.assert_allclose(d.landing_m, costs[best][0], atol=1e-6)
        assert t_min - 1e-9 <= float(d.time_to_liftoff_s) <= t_max + 1e-9


def test_world_frame_rotation_and_translation_commute():
    rng = np.random.default_rng(3)
    cp, nominal, t0, t_min, t_max, region = random_instance(rng)
    yaw, shift = 0.8, np.array([2.0, -1.0])
    rot = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    tf = lambda x: np.asarray(x) @ rot.T + shift  # noqa: E731
    params = F.step_params(dtype=jnp.float64)
    ref = decide(state(cp, nominal, t0, t_min, t_max), support(), stack([region]), params)
    sup = P.from_points(
        tf([(SOLE[0], SOLE[2]), (SOLE[1], SOLE[2]), (SOLE[1], SOLE[3]), (SOLE[0], SOLE[3])]),
        8,
        np.float64,
    )
    moved = decide(
        state(tf(cp), tf(nominal), t0, t_min, t_max, foot=shift, yaw=yaw),
        sup,
        stack([tf(region)]),
        params,
    )
    np.testing.assert_allclose(moved.landing_m, tf(ref.landing_m), atol=1e-7)
    assert float(moved.time_to_liftoff_s) == pytest.approx(float(ref.time_to_liftoff_s), abs=1e-7)


@pytest.mark.slow
def test_no_region_solves_with_the_box_alone_and_says_so():
    empty = P.stack([], 3, 8, np.float64)
    d = decide(state((0.15, 0.0), (0.0, 0.2)), support(), empty, F.step_params(dtype=jnp.float64))
    assert int(d.region) == -1 and int(d.status) & F.STATUS_NO_REGION
    assert np.all(np.isfinite(np.asarray(d.landing_m)))


@pytest.mark.slow
def test_the_reach_limit_raises_the_step_time():
    regs = stack([[(-0.2, 0.1), (0.6, 0.1), (0.6, 0.4), (-0.2, 0.4)]])
    f = lambda v: jnp.asarray(v, jnp.float64)  # noqa: E731
    base = state((0.2, 0.05), (0.0, 0.2), t0=0.5, t_min=0.3, t_max=1.5)
    slow = base.replace(swing_foot_m=f((-0.5, 0.2)), swing_s_per_m=f(1.0), lead_s=f(0.1))
    d = decide(slow, support(), regs, F.step_params(dtype=jnp.float64))
    reach = 0.1 + np.linalg.norm(np.asarray(d.landing_m) - (-0.5, 0.2))
    assert float(d.time_to_liftoff_s) >= reach - 1e-9


def test_bad_input_gives_the_nominal_step_and_a_flag():
    regs = stack([[(-0.2, 0.1), (0.4, 0.1), (0.4, 0.4), (-0.2, 0.4)]])
    params = F.step_params(dtype=jnp.float64)
    d = decide(state((np.nan, 0.0), (0.0, 0.2)), support(), regs, params)
    np.testing.assert_allclose(d.landing_m, (0.0, 0.2))
    assert int(d.status) & F.STATUS_BAD_INPUT
    flat = P.Polygon(vertices_m=jnp.zeros((8, 2), jnp.float64), count=jnp.asarray(4, jnp.int32))
    d = decide(state((0.1, 0.0), (0.0, 0.2)), flat, regs, params)
    assert int(d.status) & F.STATUS_BAD_SUPPORT
    np.testing.assert_allclose(d.landing_m, (0.0, 0.2))


@pytest.mark.slow
def test_float32_agrees_with_float64():
    rng = np.random.default_rng(4)
    for _ in range(20):
        cp, nominal, t0, t_min, t_max, region = random_instance(rng)
        ref = decide(
            state(cp, nominal, t0, t_min, t_max),
            support(),
            stack([region]),
            F.step_params(dtype=jnp.float64),
        )
        f32 = lambda v: jnp.asarray(v, jnp.float32)  # noqa: E731
        st32 = F.StepState(
            cp_m=f32(cp),
            omega_per_s=f32(W),
            foot_pos_m=f32((0, 0)),
            foot_yaw_rad=f32(0.0),
            nominal_landing_m=f32(nominal),
            time_to_liftoff_s=f32(t0),
            t_min_s=f32(t_min),
            t_max_s=f32(t_max),
        )
        sup32 = P.rectangle(*SOLE, n_max=8)
        regs32 = P.stack([P.from_points(region, 8)], 4, 8)
        d = decide(st32, sup32, regs32, F.step_params())
        assert d.landing_m.dtype == jnp.float32
        np.testing.assert_allclose(d.landing_m, ref.landing_m, atol=1e-4)
        assert float(d.time_to_liftoff_s) == pytest.approx(float(ref.time_to_liftoff_s), abs=1e-4)
        assert int(d.status) & F.STATUS_QP_INACCURATE == 0


def test_config_validation_names_the_field():
    with pytest.raises(ValueError, match="offset_weight"):
        D.DcmTimingConfig(offset_weight=0.0)
    with pytest.raises(ValueError, match="box_m"):
        D.DcmTimingConfig(box_m=(0.3, 0.1, 0.0, 0.2))
    with pytest.raises(ValueError, match="solver"):
        D.DcmTimingConfig(solver="osqp")
