"""Step modification of Section V: Fig. 5 cases (a)-(f), strategies, Eq. 26 roots, Eq. 35 sign."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import shapely.geometry as sg
from decisions import BATCH_ROWS, decide, decide_batch, rows
from hypothesis import assume, given
from hypothesis import strategies as st

from gaitlab.core import footstep as F
from gaitlab.core import lipm
from gaitlab.core import polygon as P

pytestmark = pytest.mark.usefixtures("x64")

W = float(np.sqrt(9.80665 / 1.0))
T0, T_MIN, T_MAX = 0.5, 0.3, 1.5
SOLE = (-0.095, 0.115, -0.065, 0.065)
ZMIN, ZMAX = np.array([SOLE[0], SOLE[2]]), np.array([SOLE[1], SOLE[3]])


def params():
    return F.step_params(dtype=jnp.float64)


def support():
    return P.rectangle(*SOLE, n_max=8, dtype=np.float64)


def regions(*rects, m_max=4):
    return P.stack(
        [P.rectangle(*r, n_max=8, dtype=np.float64) for r in rects], m_max, 8, np.float64
    )


def state(cp, nominal, t0=T0, t_min=T_MIN, t_max=T_MAX, foot=(0.0, 0.0), yaw=0.0, swing=None):
    """StepState; swing = (swing foot (2,), s per m, lead s) for the reach limit."""
    f = lambda v: jnp.asarray(v, jnp.float64)  # noqa: E731
    reach = (
        {}
        if swing is None
        else dict(swing_foot_m=f(swing[0]), swing_s_per_m=f(swing[1]), lead_s=f(swing[2]))
    )
    return F.StepState(
        cp_m=f(cp),
        omega_per_s=f(W),
        foot_pos_m=f(foot),
        foot_yaw_rad=f(yaw),
        nominal_landing_m=f(nominal),
        time_to_liftoff_s=f(t0),
        t_min_s=f(t_min),
        t_max_s=f(t_max),
        **reach,
    )


def run(strategy, cp, nominal, regs, **kw):
    return decide(jnp.int32(strategy), state(cp, nominal, **kw), support(), regs, params())


def rcr(cp, t):
    u = np.exp(W * t)
    return u * (np.asarray(cp) - ZMAX) + ZMAX, u * (np.asarray(cp) - ZMIN) + ZMIN


def rect_shape(r):
    return sg.box(r[0], r[2], r[1], r[3])


# Configurations for each case of Fig. 5 (support foot at the origin, region (x0, x1, y0, y1)).
CASE_A = dict(cp=(0.229, -0.087), nominal=(0.237, -0.26), rect=(0.519, 0.834, -0.287, -0.058))
CASE_B = dict(cp=(0.096, 0.078), nominal=(0.274, -0.085), rect=(-0.065, 0.169, 0.277, 0.436))
CASE_C = dict(cp=(0.156, 0.03), nominal=(0.175, -0.067), rect=(0.415, 0.814, 0.007, 0.4))
CASE_D = dict(cp=(0.225, 0.05), nominal=(0.009, 0.263), rect=(0.55, 0.841, -0.169, 0.005))
CASE_E = dict(cp=(0.067, 0.078), nominal=(-0.009, 0.074), rect=(0.372, 0.63, -0.043, 0.125))
CASE_F = dict(cp=(0.4, 0.0), nominal=(0.0, 0.05), rect=(0.5, 0.7, -0.1, 0.1))


def decide_case(cfg, strategy=F.Strategy.FULL):
    return run(strategy, cfg["cp"], cfg["nominal"], regions(cfg["rect"]))


def test_case_a_landing_point_in_region_is_kept():
    d = decide_case(CASE_A)
    assert int(d.case) == F.Case.A_NOTHING
    lo, hi = rcr(CASE_A["cp"], T0)
    p_bal = np.clip(CASE_A["nominal"], lo, hi)
    np.testing.assert_allclose(d.landing_m, p_bal, atol=1e-12)
    assert rect_shape(CASE_A["rect"]).covers(sg.Point(p_bal))
    assert float(d.time_to_liftoff_s) == T0 and np.all(np.asarray(d.cog_torque_nm) == 0)


def _nearest_edge_line(rect, p):
    """Outward normal and offset of the rectangle edge nearest to p (float64 reference)."""
    x0, x1, y0, y1 = rect
    edges = [
        ((0, -1), -y0, ((x0, y0), (x1, y0))),
        ((1, 0), x1, ((x1, y0), (x1, y1))),
        ((0, 1), y1, ((x1, y1), (x0, y1))),
        ((-1, 0), -x0, ((x0, y1), (x0, y0))),
    ]
    dist = [sg.LineString(seg).distance(sg.Point(p)) for _, _, seg in edges]
    n, c, _ = edges[int(np.argmin(dist))]
    return np.asarray(n, float), c


def test_case_b_ccr_meets_region_position_only():
    d = decide_case(CASE_B)
    assert int(d.case) == F.Case.B_POSITION
    u0 = np.exp(W * T0)
    centre = u0 * np.asarray(CASE_B["cp"])
    lo, hi = rcr(CASE_B["cp"], T0)
    n, c = _nearest_edge_line(CASE_B["rect"], np.clip(CASE_B["nominal"], lo, hi))
    # Eq. 21 holds: the CCR circle reaches the nearest edge's line; landing = projection of centre.
    assert abs(n @ centre - c) <= (u0 - 1) * 0.055
    region = rect_shape(CASE_B["rect"])
    nearest = region.exterior.interpolate(region.exterior.project(sg.Point(centre)))
    np.testing.assert_allclose(d.landing_m, nearest.coords[0], atol=1e-12)
    assert float(d.time_to_liftoff_s) == T0


def test_case_c_ccr_tangent_to_edge_line():
    d = decide_case(CASE_C)
    assert int(d.case) == F.Case.C_POSITION_TIME
    # The nearest edge is the region's left edge x = 0.415 (normal (-1, 0), offset -0.415).
    n, c = np.array([-1.0, 0.0]), -CASE_C["rect"][0]
    _, has, u = F.ccr_tangent_u(
        jnp.asarray(n), jnp.asarray(c), jnp.asarray(CASE_C["cp"]), 0.055, np.exp(W * T0)
    )
    u = float(u)
    centre = u * np.asarray(CASE_C["cp"])
    assert bool(has) and u > 1.0
    assert abs(n @ centre - c) == pytest.approx((u - 1) * 0.055, abs=1e-12)  # Eq. 19 tangent
    np.testing.assert_allclose(d.landing_m, centre - (n @ centre - c) * n, atol=1e-12)  # Eq. 27-28
    assert rect_shape(CASE_C["rect"]).exterior.distance(sg.Point(np.asarray(d.landing_m))) < 1e-12


def test_case_d_tangent_point_limited_to_the_edge():
    d = decide_case(CASE_D)
    assert int(d.case) == F.Case.D_LIMITED
    x0, x1, y0, y1 = CASE_D["rect"]
    corners = np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
    assert np.min(np.linalg.norm(corners - np.asarray(d.landing_m), axis=1)) < 1e-12  # Eq. 30


def test_case_e_rcr_step_time_within_limits():
    d = decide_case(CASE_E)
    assert int(d.case) == F.Case.E_RCR_TIME
    t = float(d.time_to_liftoff_s)
    assert T_MIN < t < T_MAX and t != T0
    lo, hi = rcr(CASE_E["cp"], t)
    land = np.asarray(d.landing_m)
    # The landing point is on the RCR boundary at the new time on the binding axis (Eq. 32)...
    assert np.min(np.abs(np.concatenate([land - lo, land - hi]))) < 1e-12
    # ... and inside the RCR on both axes, so no torque is needed.
    assert np.all(land >= lo - 1e-12) and np.all(land <= hi + 1e-12)
    assert np.all(np.asarray(d.cog_torque_nm) == 0)


def test_case_f_time_at_limit_and_torque_for_the_deficient_length():
    d = decide_case(CASE_F)
    assert int(d.case) == F.Case.F_TORQUE
    t = float(d.time_to_liftoff_s)
    assert t == pytest.approx(T_MIN) and int(d.status) & F.STATUS_TIME_AT_MIN
    lo, hi = rcr(CASE_F["cp"], t)
    land = np.asarray(d.landing_m)
    deficient = np.clip(land, lo, hi) - land  # Eq. 33-34
    np.testing.assert_allclose(d.deficient_length_m, deficient, atol=1e-12)
    u = np.exp(W * t)
    mg = 127.0 * 9.80665
    tau_paper = mg * deficient / (1 - u)  # Eq. 35 (both axes)
    # Physical dL/dt about world x, y: (-M g offset_y, M g offset_x) with offset = -tau/(M g).
    np.testing.assert_allclose(d.cog_torque_nm, [tau_paper[1], -tau_paper[0]], atol=1e-9)
    assert deficient[0] > 0 and float(d.cog_torque_nm[1]) > 0


def test_the_torque_bound_clamps_each_sign_on_its_own():
    """A (2, 2) torque_max_nm bounds -tau and +tau of each axis apart: case (f)'s positive tau_y
    is clamped by the +tau_y bound alone, as by the same number given per axis."""
    free = decide_case(CASE_F)
    tau_y = float(free.cog_torque_nm[1])
    assert tau_y > 0 and not int(free.status) & F.STATUS_TORQUE_CLAMPED
    cfg = CASE_F
    st, regs = state(cfg["cp"], cfg["nominal"]), regions(cfg["rect"])
    big = 10.0 * tau_y

    def decided(torque_max_nm):
        step = F.step_params(torque_max_nm=torque_max_nm, dtype=jnp.float64)
        return decide(jnp.int32(F.Strategy.FULL), st, support(), regs, step)

    clamped = decided(((big, big), (big, 0.5 * tau_y)))
    assert float(clamped.cog_torque_nm[1]) == pytest.approx(0.5 * tau_y, rel=1e-12)
    assert int(clamped.status) & F.STATUS_TORQUE_CLAMPED
    per_axis = decided((big, 0.5 * tau_y))
    np.testing.assert_array_equal(per_axis.cog_torque_nm, clamped.cog_torque_nm)
    other_sign = decided(((big, big), (0.5 * tau_y, big)))
    np.testing.assert_allclose(other_sign.cog_torque_nm, free.cog_torque_nm, rtol=1e-12)
    assert not int(other_sign.status) & F.STATUS_TORQUE_CLAMPED
    with pytest.raises(ValueError, match="torque_max_nm"):
        F.step_params(torque_max_nm=np.ones((2, 3)))


LEAD = 0.1  # T_d - T_s of the reach-limit tests [s]


@pytest.mark.slow
@pytest.mark.parametrize("cfg", [CASE_A, CASE_B, CASE_C, CASE_D, CASE_E, CASE_F])
def test_reach_limit_that_never_binds_changes_nothing(cfg):
    """A swing foot at the landing point with no time per metre: the paper's decision exactly."""
    plain = decide_case(cfg)
    reach = run(
        F.Strategy.FULL,
        cfg["cp"],
        cfg["nominal"],
        regions(cfg["rect"]),
        swing=(np.asarray(plain.landing_m), 0.0, LEAD),
    )
    for a, b in zip(jax.tree_util.tree_leaves(plain), jax.tree_util.tree_leaves(reach)):
        np.testing.assert_array_equal(a, b)


@pytest.mark.slow
@pytest.mark.parametrize("cfg", [CASE_A, CASE_B])
def test_reach_limit_raises_a_step_time_the_swing_cannot_make(cfg):
    """Cases (a), (b) keep T0 unless the swing foot, 0.5 m away at 1 m/s, cannot land by then:
    T_d is raised to lead + d / v (case (e), time at its lower limit); the landing is kept and
    a deficiency at the longer time gets the torque of Eq. 35."""
    plain = decide_case(cfg)
    land = np.asarray(plain.landing_m)
    swing_foot = land - np.array([0.5, 0.0])
    regs = regions(cfg["rect"])
    d = run(F.Strategy.FULL, cfg["cp"], cfg["nominal"], regs, swing=(swing_foot, 1.0, LEAD))
    t = LEAD + 0.5
    assert float(d.time_to_liftoff_s) == pytest.approx(t, abs=1e-9) and t > T0
    assert int(d.status) & F.STATUS_TIME_AT_MIN
    np.testing.assert_allclose(d.landing_m, land, atol=1e-12)
    lo, hi = rcr(cfg["cp"], t)
    deficient = np.clip(land, lo, hi) - land
    np.testing.assert_allclose(d.deficient_length_m, deficient, atol=1e-12)
    expected_case = F.Case.F_TORQUE if np.any(np.abs(deficient) > 1e-9) else F.Case.E_RCR_TIME
    assert int(d.case) == expected_case
    pt = run(
        F.Strategy.POSITION_TIME, cfg["cp"], cfg["nominal"], regs, swing=(swing_foot, 1.0, LEAD)
    )
    assert int(pt.case) == F.Case.E_RCR_TIME and float(pt.time_to_liftoff_s) == pytest.approx(t)
    # Strategies that keep the time ignore the limit.
    pr = run(
        F.Strategy.POSITION_REGION, cfg["cp"], cfg["nominal"], regs, swing=(swing_foot, 1.0, LEAD)
    )
    assert float(pr.time_to_liftoff_s) == T0


@pytest.mark.slow
def test_reach_limit_is_the_lower_bound_of_an_rcr_time():
    """Case (f): the RCR asks for a time below t_min; a reach limit above t_min replaces it."""
    plain = decide_case(CASE_F)
    land = np.asarray(plain.landing_m)
    d = run(
        F.Strategy.FULL,
        CASE_F["cp"],
        CASE_F["nominal"],
        regions(CASE_F["rect"]),
        swing=(land - np.array([0.0, 0.4]), 1.0, LEAD),
    )
    assert float(d.time_to_liftoff_s) == pytest.approx(LEAD + 0.4) and LEAD + 0.4 > T_MIN
    assert int(d.case) == F.Case.F_TORQUE and int(d.status) & F.STATUS_TIME_AT_MIN
    # The longer time leaves a longer deficient length, hence more torque.
    assert np.linalg.norm(d.deficient_length_m) > np.linalg.norm(plain.deficient_length_m)


def _flywheel_lipm_cp(cp0, zmp, dLdt, t_end, mass=127.0, g=9.80665, h=1.0, steps=20000):
    """Point mass with a flywheel at constant height, ground force at the ZMP, from first
    principles: M c'' = F, dL/dt = (p - c) x F, F_z = M g. Returns the CP at t_end."""
    c = np.array([0.0, 0.0, h])
    v = np.array([(cp0[0]) * W, (cp0[1]) * W, 0.0])  # COM at origin with CP = cp0
    dt = t_end / steps
    p = np.array([zmp[0], zmp[1], 0.0])
    for _ in range(steps):
        # Solve dL/dt = r x F for F_x, F_y with F_z = M g (r = p - c).
        r = p - c
        fz = mass * g
        # (r x F)_x = r_y F_z - r_z F_y ; (r x F)_y = r_z F_x - r_x F_z
        fy = (r[1] * fz - dLdt[0]) / r[2]
        fx = (dLdt[1] + r[0] * fz) / r[2]
        a = np.array([fx, fy, 0.0]) / mass
        c_mid = c + 0.5 * dt * v
        v = v + dt * a
        c = c_mid + 0.5 * dt * v
    return c[:2] + v[:2] / W


def test_eq35_torque_sign_on_a_simulated_lipm_with_flywheel():
    """The decided torque, applied by a flywheel while the ZMP sits at the sole edge, brings the
    CP to the decided landing point at the decided time (the sign of Eq. 35 made explicit)."""
    d = decide_case(CASE_F)
    t = float(d.time_to_liftoff_s)
    u = np.exp(W * t)
    land = np.asarray(d.landing_m)
    cp = np.asarray(CASE_F["cp"])
    deficient = np.asarray(d.deficient_length_m)
    # ZMP: at the limiting edge on a deficient axis; elsewhere the ZMP that lands the CP exactly.
    zmp = np.where(deficient > 0, ZMAX, np.where(deficient < 0, ZMIN, (land - u * cp) / (1 - u)))
    cp_end = _flywheel_lipm_cp(cp, zmp, np.asarray(d.cog_torque_nm), t)
    np.testing.assert_allclose(cp_end, land, atol=2e-4)
    # Without the torque the CP misses by the deficient length (up to sign convention).
    miss = _flywheel_lipm_cp(cp, zmp, np.zeros(2), t) - land
    np.testing.assert_allclose(miss, deficient, atol=2e-4)


@given(
    st.floats(-1, 1),
    st.floats(-1, 1),
    st.floats(0, 2 * np.pi),
    st.floats(-0.6, 0.6),
    st.floats(0.02, 0.08),
    st.floats(0.1, 1.0),
)
def test_ccr_root_is_the_feasible_time_nearest_the_nominal(cpx, cpy, angle, offset, r, t0):
    """Eq. 25-26 as intended: both signs of A; the root bounds the set of meeting times."""
    n = np.array([np.cos(angle), np.sin(angle)])
    cp = np.array([cpx, cpy]) * 0.3
    u0 = np.exp(W * t0)
    meets_now, has, u = F.ccr_tangent_u(jnp.asarray(n), jnp.asarray(offset), jnp.asarray(cp), r, u0)
    us = np.exp(W * np.linspace(1e-4, 3.0, 60001))
    meets = np.abs(us * (n @ cp) - offset) <= (us - 1) * r  # circle meets the line
    assert bool(meets_now) == (abs(u0 * (n @ cp) - offset) <= (u0 - 1) * r)
    assume(not bool(meets_now))
    flips = np.nonzero(np.diff(meets.astype(int)))[0]
    assume(len(flips) == 0 or np.min(np.abs(np.log(us[flips]) - np.log(u0))) > 1e-3)
    if len(flips) == 0:
        assume(not meets.any())
        return
    assert bool(has)
    boundary_t = np.log(us[flips]) / W
    nearest_t = boundary_t[np.argmin(np.abs(boundary_t - t0))]
    assert np.log(float(u)) / W == pytest.approx(nearest_t, abs=2e-4)
    centre = float(u) * cp
    assert abs(n @ centre - offset) == pytest.approx((float(u) - 1) * r, abs=1e-9)


def test_ccr_handles_both_signs_of_a():
    n, r = jnp.asarray([1.0, 0.0]), 0.055
    # A > 0: |n . cp| < r, CP nearly still; line ahead: meeting set is u >= root.
    _, has, u = F.ccr_tangent_u(n, jnp.asarray(0.4), jnp.asarray([0.01, 0.0]), r, 2.0)
    assert bool(has) and float(u) > 2.0
    # A < 0: |n . cp| > r, CP running away; meeting set is a bounded interval of u.
    _, has, u = F.ccr_tangent_u(n, jnp.asarray(0.4), jnp.asarray([0.2, 0.0]), r, 20.0)
    assert bool(has) and float(u) < 20.0


def test_rcr_lower_time_wins_on_two_axes():
    """Pitfall: a second binding axis must not overwrite the first; the lower time wins."""
    cp = jnp.asarray([0.2, 0.15])
    u0 = np.exp(W * 0.8)
    p_hat = jnp.asarray([0.5, 0.3])  # both axes overshoot at u0
    modified, t = F.rcr_step_time(p_hat, cp, jnp.asarray(ZMIN), jnp.asarray(ZMAX), W, u0)
    tx = np.log((0.5 - ZMAX[0]) / (0.2 - ZMAX[0])) / W
    ty = np.log((0.3 - ZMAX[1]) / (0.15 - ZMAX[1])) / W
    assert bool(modified)
    assert float(t) == pytest.approx(min(tx, ty)) and tx != pytest.approx(ty)
    swapped, t2 = F.rcr_step_time(
        p_hat[::-1], cp[::-1], jnp.asarray(ZMIN[::-1]), jnp.asarray(ZMAX[::-1]), W, u0
    )
    assert float(t2) == pytest.approx(float(t))


PUSHED = dict(cp=(0.2, 0.02), nominal=(0.0, 0.2))
DITCH_NEAR, DITCH_FAR = (-0.4, 0.2, 0.1, 0.35), (1.5, 1.9, 0.1, 0.35)


def test_each_strategy_changes_only_what_it_may():
    regs = regions(DITCH_NEAR, DITCH_FAR)
    out = {s: run(s, PUSHED["cp"], PUSHED["nominal"], regs) for s in F.Strategy}
    lo, hi = rcr(PUSHED["cp"], T0)
    p_bal = np.clip(PUSHED["nominal"], lo, hi)
    ditch = sg.box(0.2, 0.1, 1.5, 0.35)
    # none: nominal kept.
    np.testing.assert_allclose(out[F.Strategy.NONE].landing_m, PUSHED["nominal"])
    # position: CP-based point, regions ignored (here it falls into the ditch).
    np.testing.assert_allclose(out[F.Strategy.POSITION].landing_m, p_bal, atol=1e-12)
    assert ditch.contains(sg.Point(p_bal))
    for s in (F.Strategy.NONE, F.Strategy.POSITION, F.Strategy.POSITION_REGION):
        assert float(out[s].time_to_liftoff_s) == T0
        assert np.all(np.asarray(out[s].cog_torque_nm) == 0)
    # position+region: projected onto a region, time kept.
    land = np.asarray(out[F.Strategy.POSITION_REGION].landing_m)
    assert any(rect_shape(r).covers(sg.Point(land)) for r in (DITCH_NEAR, DITCH_FAR))
    # position+time: time changes, no torque; full: same place and time plus torque.
    pt, full = out[F.Strategy.POSITION_TIME], out[F.Strategy.FULL]
    assert float(pt.time_to_liftoff_s) != T0
    assert np.all(np.asarray(pt.cog_torque_nm) == 0)
    np.testing.assert_allclose(full.landing_m, pt.landing_m)
    assert float(full.time_to_liftoff_s) == float(pt.time_to_liftoff_s)
    assert np.any(np.asarray(pt.deficient_length_m) != 0) == np.any(
        np.asarray(full.cog_torque_nm) != 0
    )


@pytest.mark.slow
def test_eq36_prefers_the_walking_direction_and_eq37_weighs_safety():
    regs = regions(DITCH_NEAR, DITCH_FAR)
    st_ = state(PUSHED["cp"], PUSHED["nominal"])
    d36 = decide(jnp.int32(F.Strategy.FULL), st_, support(), regs, params())
    assert int(d36.region) == 1  # the far side lies along the balance direction
    safety = jnp.asarray([10.0, 0.0, 0.0, 0.0])
    heavy = F.step_params(safety_weight=1.0, dtype=jnp.float64)
    d37 = decide(jnp.int32(F.Strategy.FULL), st_, support(), regs, heavy, safety)
    assert int(d37.region) == 0


def test_eq36_chooses_by_direction_and_the_distance_weight_or_cosine_by_nearness():
    # A sideways balance point (x = -0.02 m, y beyond both regions) that no region holds: a
    # sliver 0.3 m behind the support foot and a region level with the balance point. Eq. 36's
    # inner product prefers the sliver (it lies a little along the balance point's -x); with a
    # distance weight, or compared by the cosine, the level region wins (the narrow ditch's
    # bridging region, force-gap).
    behind, level = (-0.30, -0.29, 0.15, 0.45), (-0.18, 0.585, 0.15, 0.45)
    regs = regions(behind, level)
    st_ = state((0.0, 0.6), (-0.02, 0.6))
    d36 = decide(jnp.int32(F.Strategy.POSITION_REGION), st_, support(), regs, params())
    assert int(d36.region) == 0 and float(d36.landing_m[0]) == pytest.approx(-0.29)
    near = F.step_params(distance_weight=1.0, dtype=jnp.float64)
    dw = decide(jnp.int32(F.Strategy.POSITION_REGION), st_, support(), regs, near)
    assert int(dw.region) == 1
    np.testing.assert_allclose(dw.landing_m, [-0.02, 0.45], atol=1e-12)
    cosine = F.step_params(region_cosine=1.0, dtype=jnp.float64)
    dc = decide(jnp.int32(F.Strategy.POSITION_REGION), st_, support(), regs, cosine)
    assert int(dc.region) == 1  # the level region's direction is nearer the balance point's


def test_world_frame_rotation_and_translation_commute():
    cfg = CASE_F
    rot = np.array([[np.cos(0.7), -np.sin(0.7)], [np.sin(0.7), np.cos(0.7)]])
    shift = np.array([3.0, -1.0])
    tf = lambda x: np.asarray(x) @ rot.T + shift  # noqa: E731
    rect = cfg["rect"]
    corners = [(rect[0], rect[2]), (rect[1], rect[2]), (rect[1], rect[3]), (rect[0], rect[3])]
    regs = P.stack([P.from_points(tf(corners), 8, np.float64)], 4, 8, np.float64)
    sup = P.from_points(
        tf([(SOLE[0], SOLE[2]), (SOLE[1], SOLE[2]), (SOLE[1], SOLE[3]), (SOLE[0], SOLE[3])]),
        8,
        np.float64,
    )
    st_ = state(tf(cfg["cp"]), tf(cfg["nominal"]), foot=shift, yaw=0.7)
    moved = decide(jnp.int32(F.Strategy.FULL), st_, sup, regs, params())
    ref = decide_case(cfg)
    np.testing.assert_allclose(moved.landing_m, tf(ref.landing_m), atol=1e-9)
    assert float(moved.time_to_liftoff_s) == pytest.approx(float(ref.time_to_liftoff_s))
    np.testing.assert_allclose(moved.cog_torque_nm, rot @ np.asarray(ref.cog_torque_nm), atol=1e-6)
    assert int(moved.case) == int(ref.case)


@pytest.mark.slow
def test_padding_of_the_region_set_never_changes_a_result():
    """The single decision (4 regions of 8 rows, a sole of 8) against a row of the batch's (the
    regions padded to decisions.BATCH_REGIONS, the sole's 4 corners unpadded)."""
    small = regions(DITCH_NEAR, DITCH_FAR)
    st_ = state(PUSHED["cp"], PUSHED["nominal"])
    sole = P.rectangle(*SOLE, n_max=4, dtype=np.float64)
    for s in F.Strategy:
        a = run(s, PUSHED["cp"], PUSHED["nominal"], small)
        b = decide_batch(jnp.int32(s), rows(st_), rows(sole), rows(small), params())
        for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)):
            np.testing.assert_allclose(x, y[0], atol=1e-12)


@pytest.mark.slow
def test_jit_and_vmap_equal_the_plain_call():
    regs = regions(DITCH_NEAR, DITCH_FAR)
    n = BATCH_ROWS  # test_footstep_rounding's batch: one compiled decide_batch
    cps = jnp.asarray(np.random.default_rng(0).uniform([-0.1, -0.1], [0.4, 0.1], (n, 2)))
    f = lambda v: jnp.asarray(np.broadcast_to(v, (n, *np.shape(v))), jnp.float64)  # noqa: E731
    batch = F.StepState(
        cp_m=cps,
        omega_per_s=f(W),
        foot_pos_m=f([0.0, 0.0]),
        foot_yaw_rad=f(0.0),
        nominal_landing_m=f([0.0, 0.2]),
        time_to_liftoff_s=f(T0),
        t_min_s=f(T_MIN),
        t_max_s=f(T_MAX),
    )
    sole = P.rectangle(*SOLE, n_max=4, dtype=np.float64)  # the rounding test's sole rows
    out = decide_batch(jnp.int32(F.Strategy.FULL), batch, rows(sole), rows(regs), params())
    pick = lambda i: jax.tree_util.tree_map(lambda x: x[i], batch)  # noqa: E731
    plain = F.decide_footstep(F.Strategy.FULL, pick(3), support(), regs, params())  # eager
    np.testing.assert_allclose(out.landing_m[3], plain.landing_m, atol=1e-12)
    cases = set()
    for i in range(0, n, 25):
        one = decide(jnp.int32(F.Strategy.FULL), pick(i), support(), regs, params())
        for name, x in vars(one).items():
            np.testing.assert_allclose(getattr(out, name)[i], x, atol=1e-12, err_msg=name)
        cases.add(int(one.case))
    assert len(cases) >= 3, cases  # the rows compared decide by several of Fig. 5's cases


@pytest.mark.slow
def test_bad_inputs_give_status_codes_and_finite_outputs():
    regs = regions(DITCH_NEAR, DITCH_FAR)
    finite = lambda d: all(np.all(np.isfinite(x)) for x in jax.tree_util.tree_leaves(d))  # noqa
    d = run(F.Strategy.FULL, (np.nan, 0.0), (0.0, 0.2), regs)
    assert int(d.status) & F.STATUS_BAD_INPUT and finite(d)
    np.testing.assert_allclose(d.landing_m, (0.0, 0.2))
    empty = P.stack([], 4, 8, np.float64)
    d = run(F.Strategy.FULL, PUSHED["cp"], PUSHED["nominal"], empty)
    assert int(d.status) & F.STATUS_NO_REGION and int(d.region) == -1 and finite(d)
    degenerate = P.Polygon(jnp.zeros((8, 2)).at[1].set([1.0, 0.0]), jnp.int32(2))
    d = decide(
        jnp.int32(F.Strategy.FULL),
        state(PUSHED["cp"], PUSHED["nominal"]),
        degenerate,
        regs,
        params(),
    )
    assert int(d.status) & F.STATUS_BAD_SUPPORT and finite(d)
    # A degenerate region among good ones is skipped.
    mixed = P.Polygon(jnp.asarray(regs.vertices_m).at[0].set(0.0), regs.count)
    d = run(F.Strategy.FULL, PUSHED["cp"], PUSHED["nominal"], mixed)
    assert int(d.region) == 1 and finite(d)
    # CP exactly on an edge and on a vertex of the region; omega at its limits.
    for cp in [(0.8 / np.exp(W * T0), 0.2), (0.8 / np.exp(W * T0), 0.1 / np.exp(W * T0))]:
        assert finite(run(F.Strategy.FULL, cp, cp, regs))
    for w in [float(lipm.omega(5.0)), float(lipm.omega(0.0))]:
        st_ = state(PUSHED["cp"], PUSHED["nominal"]).replace(
            omega_per_s=jnp.asarray(w, jnp.float64)
        )
        assert finite(decide(jnp.int32(F.Strategy.FULL), st_, support(), regs, params()))


def test_strategy_names_and_param_validation():
    assert F.strategy_from_name("position+time") == F.Strategy.POSITION_TIME
    with pytest.raises(ValueError, match="none, position, position\\+region"):
        F.strategy_from_name("fast")
    with pytest.raises(ValueError, match="mass_kg"):
        F.step_params(mass_kg=-1.0)
    with pytest.raises(ValueError, match="distance_weight"):
        F.step_params(distance_weight=-1.0)
    with pytest.raises(ValueError, match="region_cosine"):
        F.step_params(region_cosine=0.5)


@pytest.mark.slow
def test_float32_in_float32_out():
    f32 = lambda x: jnp.asarray(x, jnp.float32)  # noqa: E731
    st32 = jax.tree_util.tree_map(f32, state(PUSHED["cp"], PUSHED["nominal"]))
    regs32 = P.stack([P.rectangle(*r, n_max=8) for r in (DITCH_NEAR, DITCH_FAR)], 4, 8)
    d32 = decide(
        jnp.int32(F.Strategy.FULL), st32, P.rectangle(*SOLE, n_max=8), regs32, F.step_params()
    )
    d64 = run(F.Strategy.FULL, PUSHED["cp"], PUSHED["nominal"], regions(DITCH_NEAR, DITCH_FAR))
    assert d32.landing_m.dtype == jnp.float32
    np.testing.assert_allclose(d32.landing_m, d64.landing_m, atol=1e-5)
    assert float(d32.time_to_liftoff_s) == pytest.approx(float(d64.time_to_liftoff_s), abs=1e-5)
