"""Strategy `dcm-timing`: the step location and timing QP of Khadiv et al.

M. Khadiv, A. Herzog, S. A. A. Moosavian, L. Righetti, "Walking Control Based on Step Timing
Adaptation", IEEE Transactions on Robotics 36(3), 2020 (arXiv:1704.01271), Sec. III; its
open-source implementation is machines-in-motion/reactive_planners (DcmVrpPlanner,
src/dcm_vrp_planner.cpp). Written anew from the formulation below, for one robot in the
support-foot frame (see gaitlab.core.step_frame), so the current stance foot u_0 is the origin.

Every control tick one QP chooses the next footstep u_T (2), the step duration through
tau = e^{w T} (1) and the DCM offset b = x_CP(T) - u_T at touchdown (2):

    minimize   a_u |u_T - u_nom|^2 + a_tau (tau - tau_nom)^2 + a_b |b - b_nom|^2
    subject to u_T + b = (x_CP - u_0) tau + u_0          (the CP of Eq. 14 with the ZMP at u_0)
               l_min <= u_T,x <= l_max, w_min <= u_T,y <= w_max       (the kinematic box)
               e^{w t_min} <= tau <= e^{w t_max}                      (the step time bounds)

with u_nom the nominal landing point, tau_nom = e^{w T_nom} of the nominal T_d, and
b_nom = 0: gaitlab's nominal plan brings the CP onto the landing point at T_d (Eq. 7), where
Khadiv's periodic gait ends its steps with a DCM offset (their b_nom, with the DCM-offset bounds
that reactive_planners keeps as slack-penalized soft constraints; both are left out here). The
weights default to those of reactive_planners' Bolt demo, (1, 5, 1000), and are the same for x
and y. On sparse footholds the QP is solved once per steppable region, u_T constrained to the
region's convex polygon (its edge half-planes), and the lowest cost wins, as the paper's Eq. 36
chooses among its regions; with no valid region, it is solved with the box alone (status
STATUS_NO_REGION). The region set that both backends pass is already cut to the reachable
rectangle (gaitlab.terrain.regions.reachable_regions): that is the kinematic box here, so
decide_footstep passes no other (DcmTimingConfig.box_m None).

The equality eliminates b = x_CP tau - u_T, and tau = tau_nom theta (theta = 1 nominal)
scales the problem. With the weights the same for x and y (as in reactive_planners), the QP
is solved exactly without iterations (`solve_exact`): for fixed theta the best u_T is the
projection onto the region of u_bar(theta) = (a_u u_nom + a_b x_CP tau) / (a_u + a_b), so the
cost is a convex, continuously differentiable, piecewise quadratic function of theta, whose
pieces (u_bar inside the region, nearest an edge, nearest a vertex) have closed-form minima.
The unconstrained minimizer is the piece minimum that lies in its own piece, and clipped to
the time bounds it is the constrained one (a convex function of one variable). The general
solver gaitlab.core.qp (interior point, 3 variables, N_MAX + 6 rows) gives the same answer
(`DcmTimingConfig.solver = "qp"`); the tests check both against scipy. The duration is
T = T_nom + ln(theta) / w, raised to StepState's reach limit of the chosen landing point when
that is longer (at most t_max). No angular momentum: the COG torque is zero.
"""

import dataclasses
import math

import jax
import jax.numpy as jnp

from gaitlab.core import convex, footstep, polygon, qp, step_frame
from gaitlab.errors import GaitlabError


@dataclasses.dataclass(frozen=True)
class DcmTimingConfig:
    """Constants of the method (host side, static).

    step_weight, tau_weight, offset_weight: a_u, a_tau, a_b of the cost (> 0; reactive_planners'
      Bolt demo: 1, 5, 1000).
    box_m: (l_min, l_max, w_min, w_max), the kinematic box of u_T in the support-foot frame
      [m], or None for none beyond the region set's reach.
    solver: "exact" (the structure, no iterations) or "qp" (gaitlab.core.qp's interior point).
    iterations: interior-point iterations of gaitlab.core.qp (solver "qp").
    """

    step_weight: float = 1.0
    tau_weight: float = 5.0
    offset_weight: float = 1000.0
    box_m: tuple[float, float, float, float] | None = None
    solver: str = "exact"
    iterations: int = qp.ITERATIONS

    def __post_init__(self):
        if self.solver not in ("exact", "qp"):
            raise GaitlabError(f"dcm_timing.solver: expected 'exact' or 'qp', got {self.solver!r}")
        for name in ("step_weight", "tau_weight", "offset_weight"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise GaitlabError(f"dcm_timing.{name}: must be finite and > 0, got {v}")
        if self.box_m is not None:
            if len(self.box_m) != 4 or not (
                self.box_m[0] < self.box_m[1] and self.box_m[2] < self.box_m[3]
            ):
                raise GaitlabError(
                    f"dcm_timing.box_m: expected (l_min, l_max, w_min, w_max) "
                    f"with l_min < l_max and w_min < w_max, got {self.box_m}"
                )
        if self.iterations < 1:
            raise GaitlabError(f"dcm_timing.iterations: must be >= 1, got {self.iterations}")


DEFAULT = DcmTimingConfig()


def qp_problem(
    cp_m,
    nominal_m,
    omega_per_s,
    t0_s,
    t_min_s,
    t_max_s,
    region: polygon.Polygon,
    use_region,
    config: DcmTimingConfig,
):
    """The reduced QP of the module docstring for one region, in z = (u_x, u_y, theta).

    cp_m, nominal_m (2,), foot frame; omega_per_s, t0_s, t_min_s, t_max_s (); region: a
    Polygon (N, 2); use_region (): constrain u_T to it (else the box alone).
    Returns (h (3, 3), g (3,), a (N + 6, 3), b (N + 6,), active (N + 6,), constant (),
    tau_nom ()): the cost is 1/2 z'hz + g'z + constant.
    """
    dtype = cp_m.dtype
    w = omega_per_s
    clamp = lambda x: jnp.clip(x, -footstep.MAX_OMEGA_T, footstep.MAX_OMEGA_T)  # noqa: E731
    tau_nom = jnp.exp(clamp(w * t0_s))
    t_hi = jnp.maximum(t_max_s, t_min_s)
    theta_lo, theta_hi = jnp.exp(clamp(w * (t_min_s - t0_s))), jnp.exp(clamp(w * (t_hi - t0_s)))
    a_u, a_tau, a_b = config.step_weight, config.tau_weight, config.offset_weight
    c = cp_m * tau_nom  # the CP at touchdown per unit theta
    kt = a_tau * tau_nom * tau_nom
    eye2 = jnp.eye(2, dtype=dtype)
    h = 2.0 * jnp.concatenate(
        [
            jnp.concatenate([(a_u + a_b) * eye2, -a_b * c[:, None]], axis=1),
            jnp.concatenate([-a_b * c[None, :], (kt + a_b * jnp.sum(c * c))[None, None]], axis=1),
        ]
    )
    g = 2.0 * jnp.concatenate([-a_u * nominal_m, -kt[None]])
    constant = a_u * jnp.sum(nominal_m * nominal_m) + kt

    n = region.n_max
    normals, offsets = jax.vmap(polygon.edge_line, in_axes=(None, 0))(region, jnp.arange(n))
    edge_rows = jnp.concatenate([normals, jnp.zeros((n, 1), dtype)], axis=1)
    edge_active = (jnp.arange(n) < region.count) & jnp.any(normals != 0.0, axis=1) & use_region
    box = (-jnp.inf, jnp.inf, -jnp.inf, jnp.inf) if config.box_m is None else config.box_m
    box_rows = jnp.asarray(
        [
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ],
        dtype,
    )
    box_b = jnp.stack(
        [
            jnp.asarray(box[1], dtype),
            -jnp.asarray(box[0], dtype),
            jnp.asarray(box[3], dtype),
            -jnp.asarray(box[2], dtype),
            theta_hi.astype(dtype),
            -theta_lo.astype(dtype),
        ]
    )
    a = jnp.concatenate([edge_rows, box_rows])
    b = jnp.concatenate([offsets, jnp.where(jnp.isfinite(box_b), box_b, 0.0)])
    active = jnp.concatenate([edge_active, jnp.isfinite(box_b)])
    return h, g, a, b, active, constant, tau_nom


def _piece_minimum(num, den):
    return num / jnp.where(den > 0.0, den, 1.0)


def solve_exact(
    cp_m,
    nominal_m,
    omega_per_s,
    t0_s,
    t_min_s,
    t_max_s,
    region: polygon.Polygon,
    use_region,
    config: DcmTimingConfig,
):
    """The QP for one region by its structure (module docstring), foot frame.

    Same arguments as `qp_problem`. Returns (u_T (2,), theta (), cost ()): the cost of the
    module docstring's objective.
    """
    clamp = lambda x: jnp.clip(x, -footstep.MAX_OMEGA_T, footstep.MAX_OMEGA_T)  # noqa: E731
    w = omega_per_s
    tau_nom = jnp.exp(clamp(w * t0_s))
    t_hi = jnp.maximum(t_max_s, t_min_s)
    theta_lo, theta_hi = jnp.exp(clamp(w * (t_min_s - t0_s))), jnp.exp(clamp(w * (t_hi - t0_s)))
    a_u, a_tau, a_b = config.step_weight, config.tau_weight, config.offset_weight
    s = a_u + a_b
    k = a_u * a_b / s
    c = cp_m * tau_nom  # the CP at touchdown per unit theta
    kt = a_tau * tau_nom * tau_nom
    u0, gv = a_u * nominal_m / s, a_b * c / s  # u_bar(theta) = u0 + theta gv
    num = kt + k * jnp.sum(c * nominal_m)
    den = kt + k * jnp.sum(c * c)

    n = region.n_max
    idx = jnp.arange(n)
    verts = region.vertices_m
    nxt = polygon.cyclic_neighbours(verts, region.count, 1)
    edge = nxt - verts
    length = jnp.sqrt(jnp.sum(edge * edge, axis=1))
    rows = (idx < region.count) & (length > 0.0)
    unit = edge / jnp.maximum(length, 1e-30)[:, None]
    normal = jnp.stack([unit[:, 1], -unit[:, 0]], axis=1)
    offset = jnp.sum(normal * verts, axis=1)
    prev_unit = polygon.cyclic_neighbours(unit, region.count, -1)

    # The minimum of each piece: inside; nearest edge j (its line); nearest vertex j.
    rep = lambda v: jnp.broadcast_to(v, (n, 2))  # noqa: E731
    alpha = jnp.sum(normal * rep(u0), axis=1) - offset
    beta = jnp.sum(normal * rep(gv), axis=1)
    d = rep(u0) - verts
    theta_in = _piece_minimum(num, den)
    theta_edge = _piece_minimum(num - s * alpha * beta, den + s * beta * beta)
    theta_vert = _piece_minimum(num - s * jnp.sum(d * rep(gv), axis=1), den + s * jnp.sum(gv * gv))
    # Does the piece hold its minimizer? (violations, 0 when it does)
    x_in = u0 + theta_in * gv
    viol_in = jnp.maximum(
        jnp.max(jnp.where(rows, jnp.sum(normal * rep(x_in), axis=1) - offset, -jnp.inf)), 0.0
    )
    x_edge = rep(u0) + theta_edge[:, None] * rep(gv)
    along = jnp.sum((x_edge - verts) * unit, axis=1)
    viol_edge = jnp.maximum(jnp.maximum(-(alpha + beta * theta_edge), -along), along - length)
    x_vert = rep(u0) + theta_vert[:, None] * rep(gv)
    rel = x_vert - verts
    viol_vert = jnp.maximum(jnp.sum(rel * unit, axis=1), -jnp.sum(rel * prev_unit, axis=1))
    viol = jnp.concatenate(
        [
            viol_in[None],
            jnp.where(rows, jnp.maximum(viol_edge, 0.0), jnp.inf),
            jnp.where(rows, jnp.maximum(viol_vert, 0.0), jnp.inf),
        ]
    )
    theta_all = jnp.concatenate([theta_in[None], theta_edge, theta_vert])
    theta_free = jnp.where(use_region, theta_all[jnp.argmin(viol)], theta_in)
    theta = jnp.clip(theta_free, theta_lo, theta_hi)  # V is convex in theta

    x = u0 + theta * gv
    u = jnp.where(use_region, convex.nearest_point(region, x)[0], x)
    cost = (
        kt * (theta - 1.0) ** 2
        + k * jnp.sum((nominal_m - c * theta) ** 2)
        + s * jnp.sum((x - u) ** 2)
    )
    return u, theta, cost


def solve_regions(
    cp_m,
    nominal_m,
    omega_per_s,
    t0_s,
    t_min_s,
    t_max_s,
    regions: polygon.Polygon,
    region_valid,
    config: DcmTimingConfig = DEFAULT,
):
    """The QP for every region and once with no region (foot frame, one robot).

    Returns (landing (M + 1, 2), theta (M + 1,), cost (M + 1,), feasible (M + 1,),
    converged (M + 1,)): row M is the problem without a region (the kinematic box alone).
    The exact solver is always feasible and converged.
    """
    polys = polygon.Polygon(
        vertices_m=jnp.concatenate([regions.vertices_m, regions.vertices_m[:1]]),
        count=jnp.concatenate([regions.count, regions.count[:1]]),
    )
    use = jnp.concatenate([region_valid, jnp.zeros((1,), bool)])
    args = (cp_m, nominal_m, omega_per_s, t0_s, t_min_s, t_max_s)

    if config.solver == "qp":

        def one(region, use_region):
            h, g, a, b, active, constant, _ = qp_problem(*args, region, use_region, config)
            sol = qp.solve(h, g, a, b, active, iterations=config.iterations)
            scale = 1.0 + jnp.max(jnp.where(active, jnp.abs(b), 0.0))
            feasible = sol.max_violation <= 1e-5 * scale
            return sol.x[:2], sol.x[2], sol.objective + constant, feasible, sol.converged

        return jax.vmap(one)(polys, use)

    if config.box_m is not None:  # each region cut to the box; the free problem: the box
        x0, x1, y0, y1 = config.box_m
        box_n = jnp.asarray([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]], cp_m.dtype)
        box_c = jnp.asarray([x1, -x0, y1, -y0], cp_m.dtype)
        corners = jnp.asarray([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], cp_m.dtype)
        n = polys.n_max + 4
        verts = jnp.concatenate(
            [
                polys.vertices_m,
                jnp.broadcast_to(polys.vertices_m[:, -1:], (polys.vertices_m.shape[0], 4, 2)),
            ],
            axis=1,
        )
        verts = verts.at[-1].set(
            jnp.concatenate([corners, jnp.broadcast_to(corners[-1], (n - 4, 2))])
        )
        count = polys.count.at[-1].set(4)

        def cut(v, cnt):
            for j in range(4):
                v, cnt = convex.clip(v, cnt, box_n[j], box_c[j])
            return v, cnt

        verts, count = jax.vmap(cut)(verts, count)
        polys = polygon.Polygon(vertices_m=verts, count=count)
        use = use.at[-1].set(True)
        use = use & (jax.vmap(polygon.validity)(polys) == polygon.POLY_OK)

    def one(region, use_region):
        u, theta, cost = solve_exact(*args, region, use_region, config)
        return u, theta, cost, jnp.asarray(True), jnp.asarray(True)

    return jax.vmap(one)(polys, use)


def decide(
    state: footstep.StepState,
    support: polygon.Polygon,
    regions: polygon.Polygon,
    params: footstep.StepParams,
    region_safety=None,
    config: DcmTimingConfig = DEFAULT,
) -> footstep.FootstepDecision:
    """Landing point and step time of strategy `dcm-timing` for one robot (world frame).

    Same inputs and outputs as footstep.decide_footstep (without its strategy); params and
    region_safety are not used. The COG torque is zero; case: (a) nothing changed, (b) the
    landing point, (e) the step time.
    """
    del params, region_safety
    f = step_frame.prepare(state, support, regions)
    m = regions.count.shape[0]
    landing_k, theta_k, cost_k, feasible_k, converged_k = solve_regions(
        f.cp_m,
        f.nominal_m,
        f.omega_per_s,
        f.t0_s,
        f.t_min_s,
        f.t_max_s,
        f.regions,
        f.region_valid,
        config,
    )
    any_valid = jnp.any(f.region_valid)
    candidate = jnp.concatenate([f.region_valid, jnp.logical_not(any_valid)[None]])
    usable = candidate & feasible_k
    # Lowest cost among the feasible; were none feasible (a numerical failure), the one of the
    # candidates that violates its constraints least (kept finite, flagged).
    best = jnp.where(
        jnp.any(usable), jnp.argmin(jnp.where(usable, cost_k, jnp.inf)), jnp.argmax(candidate)
    )
    landing = landing_k[best]
    theta = jnp.maximum(theta_k[best], jnp.finfo(theta_k.dtype).tiny)
    t_qp = f.t0_s + jnp.log(theta) / f.omega_per_s
    t_hi = jnp.maximum(f.t_max_s, f.t_min_s)
    t_qp = jnp.clip(t_qp, f.t_min_s, t_hi)
    reach = jnp.minimum(step_frame.reach_time(f, landing), t_hi)
    t = jnp.maximum(t_qp, reach)
    tol = 1e-6 * (1.0 + jnp.abs(f.t0_s))
    status = (
        jnp.where((t_qp <= f.t_min_s + tol) | (reach > t_qp), footstep.STATUS_TIME_AT_MIN, 0)
        | jnp.where(t >= t_hi - tol, footstep.STATUS_TIME_AT_MAX, 0)
        | jnp.where(any_valid, 0, footstep.STATUS_NO_REGION)
        | jnp.where(converged_k[best] & usable[best], 0, footstep.STATUS_QP_INACCURATE)
    )
    index = jnp.where(best < m, best, -1)
    return step_frame.finish(
        f, state, landing, t, index, step_frame.change_case(f, landing, t), status
    )
