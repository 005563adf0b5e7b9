"""Strategy capture-region (IHMC's capture region and swing speed-up) against float64 NumPy
and shapely references."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import shapely.geometry as sg
import shapely.ops
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from gaitlab.core import capture_region as C
from gaitlab.core import footstep as F
from gaitlab.core import polygon as P

pytestmark = pytest.mark.usefixtures("x64")

W = float(np.sqrt(9.80665 / 1.0))
SOLE = (-0.095, 0.115, -0.065, 0.065)
FAR = 10.0
region_of = jax.jit(C.capture_region)
polygon_of = jax.jit(C.region_polygon, static_argnames="far_m")
choose = jax.jit(C.choose_landing)
decide = jax.jit(C.decide, static_argnames="config")
speed_up = jax.jit(C.speed_up_time, static_argnames="config")


def sole(n_max=8):
    return P.rectangle(*SOLE, n_max=n_max, dtype=np.float64)


def stack(polys, m_max=4, n_max=8):
    return P.stack([P.from_points(p, n_max, np.float64) for p in polys], m_max, n_max, np.float64)


def state(cp, nominal, t0=0.5, t_min=0.3, t_max=1.5):
    f = lambda v: jnp.asarray(v, jnp.float64)  # noqa: E731
    return F.StepState(
        cp_m=f(cp),
        omega_per_s=f(W),
        foot_pos_m=f((0.0, 0.0)),
        foot_yaw_rad=f(0.0),
        nominal_landing_m=f(nominal),
        time_to_liftoff_s=f(t0),
        t_min_s=f(t_min),
        t_max_s=f(t_max),
    )


def reference_parts(cp, verts, t):
    """The visible vertices' touchdown CPs x_end(v) (in the support's order, from the first
    visible vertex after an invisible one) and the unit rays v -> x_CP, float64 NumPy; None
    when the CP is not outside the polygon."""
    cp, verts = np.asarray(cp, float), np.asarray(verts, float)
    e = np.roll(verts, -1, axis=0) - verts
    normal = np.stack([e[:, 1], -e[:, 0]], 1)
    violated = np.sum(normal * (cp - verts), axis=1) > 0.0
    if not violated.any():
        return None
    visible = violated | np.roll(violated, 1)
    first = int(np.flatnonzero(visible & ~np.roll(visible, 1))[0])
    order = [(first + i) % len(verts) for i in range(int(visible.sum()))]
    away = cp - verts[order]
    rays = away / np.linalg.norm(away, axis=1, keepdims=True)
    return verts[order] + np.exp(W * t) * away, rays  # Eq. 14 with the ZMP at v


def reference_region(cp, verts, t, far=FAR):
    """IHMC's polygon: the touchdown CPs and far points on their rays, convex hull."""
    parts = reference_parts(cp, verts, t)
    if parts is None:
        return None
    touchdown, rays = parts
    reach = np.max(np.linalg.norm(touchdown - np.asarray(cp), axis=1)) + far
    pts = np.concatenate([touchdown, np.asarray(cp) + reach * rays])
    return pts[ConvexHull(pts).vertices]


def reference_shape(cp, verts, t):
    """The region with its far points at infinity (for points within metres of the CP): the
    touchdown CPs, and the arc between the outermost rays at 1e4 m, as a shapely polygon."""
    touchdown, rays = reference_parts(cp, verts, t)
    # Counter-clockwise, the far side runs from the chain's last ray to its first.
    a0, a1 = np.arctan2(rays[-1, 1], rays[-1, 0]), np.arctan2(rays[0, 1], rays[0, 0])
    a1 = a1 + 2 * np.pi * (a1 < a0)
    arc = np.linspace(a0, a1, 200)
    far = np.asarray(cp) + 1e4 * np.stack([np.cos(arc), np.sin(arc)], 1)
    pts = np.concatenate([touchdown, far])
    return sg.Polygon(pts[ConvexHull(pts).vertices])


def in_region(region, x, tol=1e-9):
    n, c, use = (np.asarray(v) for v in (region.normals, region.offsets, region.active))
    return bool(np.all(np.where(use, n @ np.asarray(x) - c <= tol, True)))


def as_cycle(verts):
    """Vertices as a set of rounded tuples (order checked separately by the signed area)."""
    return {tuple(np.round(v, 9)) for v in np.asarray(verts)}


point = st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))


@pytest.mark.slow
@settings(max_examples=60)
@given(point, st.floats(0.0, 1.0))
def test_capture_region_vertices_match_numpy(cp, t):
    region = region_of(jnp.asarray(cp), sole(), jnp.asarray(W), jnp.asarray(t))
    poly = polygon_of(region, jnp.asarray(cp), FAR)
    ref = reference_region(cp, np.asarray(sole().vertices_m)[:4], t)
    assert bool(region.outside) == (ref is not None)
    if ref is None:
        assert int(poly.count) == 0
        return
    got = np.asarray(poly.vertices_m)[: int(poly.count)]
    assert as_cycle(got) == as_cycle(ref)
    assert float(P.area(poly)) > 0.0  # counter-clockwise
    assert float(P.area(poly)) == pytest.approx(sg.Polygon(ref).area, rel=1e-9)


# From t = 0.01 s: at t = 0 the region's edges have zero length and their half-planes no
# direction (the decision never asks for it: its remaining time is at least min_remaining_s).
@settings(max_examples=40)
@given(point, st.floats(0.01, 1.0), st.lists(point, min_size=20, max_size=20))
def test_the_half_planes_are_the_region_with_its_far_points_at_infinity(cp, t, probes):
    region = region_of(jnp.asarray(cp), sole(), jnp.asarray(W), jnp.asarray(t))
    if not bool(region.outside):
        return
    shape = reference_shape(cp, np.asarray(sole().vertices_m)[:4], t)
    for q in probes:
        x = np.asarray(cp) + 3.0 * np.asarray(q)
        if shape.exterior.distance(sg.Point(x)) < 1e-7:
            continue
        assert in_region(region, x) == shape.contains(sg.Point(x))


@settings(max_examples=60)
@given(point, st.floats(0.05, 1.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_every_zmp_of_the_support_sends_the_cp_into_the_region(cp, t, a, b):
    """x_end(z) = z + (x_CP - z) e^{w t} lies in the region for any z of the support polygon:
    the region contains the touchdown CP of every constant ZMP (Eq. 14)."""
    region = region_of(jnp.asarray(cp), sole(), jnp.asarray(W), jnp.asarray(t))
    if not bool(region.outside):
        return
    z = np.array([SOLE[0] + a * (SOLE[1] - SOLE[0]), SOLE[2] + b * (SOLE[3] - SOLE[2])])
    end = z + (np.asarray(cp) - z) * np.exp(W * t)
    assert in_region(region, end)


def test_inside_the_support_polygon_every_landing_is_capturable():
    region = region_of(jnp.asarray([0.01, 0.02]), sole(), jnp.asarray(W), jnp.asarray(0.4))
    assert not bool(region.outside) and not np.any(np.asarray(region.active))


def shapely_landing(nominal, cap, polys):
    """The landing point of the module docstring (item 3), by shapely."""
    pt = sg.Point(nominal)
    best = None
    for k, p in enumerate(polys):
        inter = cap.intersection(sg.Polygon(p))
        if inter.area > 1e-12:
            q = np.asarray(shapely.ops.nearest_points(inter, pt)[0].coords[0])
            d = np.linalg.norm(q - nominal)
            if best is None or d < best[0]:
                best = (d, q, k, True)
    if best is not None:
        return best[1:]
    target = np.asarray(shapely.ops.nearest_points(cap, pt)[0].coords[0])
    back = [
        np.asarray(shapely.ops.nearest_points(sg.Polygon(p), sg.Point(target))[0].coords[0])
        for p in polys
    ]
    k = int(np.argmin([np.linalg.norm(b - target) for b in back]))
    return back[k], k, False


@pytest.mark.slow
def test_landing_is_the_nominal_point_projected_onto_the_nearest_intersection():
    rng = np.random.default_rng(0)
    checked = {True: 0, False: 0}
    for _ in range(60):
        cp = rng.uniform([0.12, -0.3], [0.4, 0.3])
        t = rng.uniform(0.1, 0.6)
        nominal = rng.uniform([-0.1, -0.2], [0.3, 0.3])
        polys = []
        for _ in range(3):
            pts = rng.uniform(-0.25, 0.25, (6, 2)) + rng.uniform([0.0, -1.0], [2.5, 1.0])
            polys.append(pts[ConvexHull(pts).vertices])
        region = region_of(jnp.asarray(cp), sole(), jnp.asarray(W), jnp.asarray(t))
        valid = jnp.asarray([True, True, True, False])
        land, index, capturable = choose(jnp.asarray(nominal), region, stack(polys), valid)
        cap = reference_shape(cp, np.asarray(sole().vertices_m)[:4], t)
        ref_pt, ref_k, ref_cap = shapely_landing(nominal, cap, polys)
        assert bool(capturable) == ref_cap
        np.testing.assert_allclose(land, ref_pt, atol=1e-7)
        assert int(index) == ref_k
        checked[ref_cap] += 1
    assert min(checked.values()) >= 5, checked  # both branches were exercised


def config(threshold=0.0, factor=1.0):
    return C.CaptureRegionConfig(icp_error_threshold_m=threshold, min_speed_up_factor=factor)


def test_speed_up_estimate_is_exact_for_a_cp_ahead_on_its_plan():
    """A CP that is delta ahead on the plan's CP trajectory, x_nom e^{-w (T - delta)}, gives
    the remaining time T - delta (SwingSpeedUpCalculator's closed form)."""
    nominal, t0 = jnp.asarray([0.1, 0.2]), 0.6
    for delta in (0.05, 0.2, 0.35):
        cp = nominal * np.exp(-W * (t0 - delta))
        t, sped, limited = speed_up(
            cp, nominal, jnp.asarray(W), jnp.asarray(t0), jnp.asarray(0.1), config=config()
        )
        assert float(t) == pytest.approx(t0 - delta, abs=1e-12)
        assert bool(sped) and not bool(limited)


def test_speed_up_bounds():
    nominal, t0, t_min = jnp.asarray([0.1, 0.2]), 0.6, 0.4
    w = jnp.asarray(W)
    ahead = lambda d: nominal * np.exp(-W * (t0 - d))  # noqa: E731
    # Down to the lower limit, never below it.
    t, sped, limited = speed_up(
        ahead(0.35), nominal, w, jnp.asarray(t0), jnp.asarray(t_min), config=config()
    )
    assert float(t) == pytest.approx(t_min) and bool(limited)
    # Below the error threshold: no speed-up.
    t, sped, _ = speed_up(
        ahead(0.35), nominal, w, jnp.asarray(t0), jnp.asarray(t_min), config=config(threshold=1.0)
    )
    assert float(t) == t0 and not bool(sped)
    # A factor T / t_est under the minimum factor: none either (IHMC: 1.1).
    t, sped, _ = speed_up(
        ahead(0.03), nominal, w, jnp.asarray(t0), jnp.asarray(0.1), config=config(factor=1.1)
    )
    assert float(t) == t0 and not bool(sped)
    # A CP behind its plan never slows the swing down.
    t, sped, _ = speed_up(
        nominal * np.exp(-W * (t0 + 0.2)),
        nominal,
        w,
        jnp.asarray(t0),
        jnp.asarray(0.1),
        config=config(),
    )
    assert float(t) == t0 and not bool(sped)
    # A degenerate plan (nominal at the support foot): straight to the limit, as IHMC.
    t, sped, _ = speed_up(
        jnp.asarray([0.2, 0.0]),
        jnp.zeros(2),
        w,
        jnp.asarray(t0),
        jnp.asarray(t_min),
        config=config(threshold=0.05),
    )
    assert float(t) == pytest.approx(t_min)
    # A nominal time already under the limit is kept.
    t, _, _ = speed_up(ahead(0.3), nominal, w, jnp.asarray(0.2), jnp.asarray(0.3), config=config())
    assert float(t) == pytest.approx(0.2)


def test_speed_up_does_not_fire_for_a_push_across_a_step_in_place_plan():
    """Stepping in place the plan runs sideways, from the support foot to the next foot beside
    it: a forward push moves the CP across the plan, which IHMC's estimate reads as no progress
    along it (t_est = T), so the swing keeps its time however large the error (this is why
    capture-region times its steps as position+region does in results/methods-lipm). A push
    with a component along the plan speeds it up."""
    nominal, t0, t_min = jnp.asarray([0.0, 0.2]), 0.6, 0.3
    w, default = jnp.asarray(W), C.CaptureRegionConfig()
    desired = nominal * np.exp(-W * t0)
    for forward_m in (0.06, 0.2, 0.5):  # above IHMC's 0.05 m error threshold
        t, sped, _ = speed_up(
            desired + jnp.asarray([forward_m, 0.0]),
            nominal,
            w,
            jnp.asarray(t0),
            jnp.asarray(t_min),
            config=default,
        )
        assert float(t) == t0 and not bool(sped)
    t, sped, _ = speed_up(
        desired + jnp.asarray([0.2, 0.1]),
        nominal,
        w,
        jnp.asarray(t0),
        jnp.asarray(t_min),
        config=default,
    )
    assert bool(sped) and float(t) == pytest.approx(t_min)


@pytest.mark.slow
@settings(max_examples=60)
@given(point, st.floats(0.2, 0.8), st.floats(0.05, 0.8))
def test_the_decision_never_lengthens_the_step_nor_uses_torque(cp, t0, t_min):
    regs = stack(
        [
            [(-0.3, -0.4), (0.3, -0.4), (0.3, 0.5), (-0.3, 0.5)],
            [(0.6, -0.4), (1.2, -0.4), (1.2, 0.5), (0.6, 0.5)],
        ]
    )
    d = decide(
        state(cp, (0.0, 0.2), t0=t0, t_min=t_min), sole(), regs, F.step_params(dtype=jnp.float64)
    )
    t = float(d.time_to_liftoff_s)
    assert t <= t0 + 1e-12
    assert t >= min(t0, t_min) - 1e-12
    assert np.all(np.asarray(d.cog_torque_nm) == 0.0)
    assert int(d.region) in (0, 1)


@pytest.mark.slow
def test_a_push_across_a_ditch_steps_into_the_capture_region_on_the_far_side():
    near, far = (-0.4, 0.2, 0.1, 0.35), (0.5, 1.9, 0.1, 0.35)
    rect = lambda r: [(r[0], r[2]), (r[1], r[2]), (r[1], r[3]), (r[0], r[3])]  # noqa: E731
    regs = stack([rect(near), rect(far)])
    cp, nominal = np.array([0.25, 0.02]), np.array([0.0, 0.2])
    d = decide(state(cp, nominal), sole(), regs, F.step_params(dtype=jnp.float64))
    t = float(d.time_to_liftoff_s)
    region = region_of(jnp.asarray(cp), sole(), jnp.asarray(W), jnp.asarray(t))
    assert int(d.region) == 1
    assert in_region(region, np.asarray(d.landing_m))
    assert int(d.status) & F.STATUS_NOT_CAPTURABLE == 0


@pytest.mark.slow
def test_no_region_meets_the_capture_region_is_flagged():
    regs = stack([[(-0.4, 0.1), (0.2, 0.1), (0.2, 0.35), (-0.4, 0.35)]])
    d = decide(state((0.4, 0.02), (0.0, 0.2)), sole(), regs, F.step_params(dtype=jnp.float64))
    assert int(d.status) & F.STATUS_NOT_CAPTURABLE
    assert int(d.region) == 0
    assert float(np.asarray(d.landing_m)[0]) == pytest.approx(0.2)  # the near edge


@pytest.mark.slow
def test_bad_input_gives_the_nominal_step_and_a_flag():
    regs = stack([[(-0.2, 0.1), (0.4, 0.1), (0.4, 0.4), (-0.2, 0.4)]])
    d = decide(state((np.nan, 0.0), (0.0, 0.2)), sole(), regs, F.step_params(dtype=jnp.float64))
    np.testing.assert_allclose(d.landing_m, (0.0, 0.2))
    assert int(d.status) & F.STATUS_BAD_INPUT


def test_config_validation_names_the_field():
    with pytest.raises(ValueError, match="min_speed_up_factor"):
        C.CaptureRegionConfig(min_speed_up_factor=0.5)
    with pytest.raises(ValueError, match="icp_error_threshold_m"):
        C.CaptureRegionConfig(icp_error_threshold_m=-1.0)
