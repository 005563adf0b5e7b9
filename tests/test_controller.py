"""Controller pieces and the tick: hull, swing trajectory, Eq. 10 wiring, jit/vmap, determinism."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from scipy.spatial import ConvexHull

from gaitlab import controller, gait, polygon, robot, scenarios


def test_convex_hull_matches_scipy_on_random_foot_pairs():
    rng = np.random.default_rng(0)
    hull = jax.jit(controller.convex_hull)
    for _ in range(100):
        feet = np.c_[rng.uniform(-0.3, 0.3, 2), [0.09, -0.09] + rng.uniform(-0.06, 0.06, 2), [0.1, 0.1]]
        pts = jnp.concatenate([controller.sole_polygon(jnp.asarray(f, jnp.float32)) for f in feet])
        h = hull(pts)
        n = int(h.count)
        v = np.asarray(h.vertices_m[:n], np.float64)
        area = 0.5 * np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
        assert area > 0  # counter-clockwise
        assert area == pytest.approx(ConvexHull(np.asarray(pts, np.float64)).volume, rel=1e-5)
        assert int(polygon.validity(h)) == polygon.POLY_OK


def test_quintic_swing_lands_at_rest_on_a_moving_target():
    dt = 0.002
    p, v, a = jnp.zeros(2), jnp.zeros(2), jnp.zeros(2)
    t_left = 0.6
    target = jnp.array([0.3, 0.0])
    for k in range(400):
        if k == 100:
            target = jnp.array([0.45, 0.08])  # the landing point moves ...
        if k == 150:
            t_left -= 0.1  # ... and the step time shortens, mid-swing
        p_new, v, a = gait.quintic_step(p, v, a, target, t_left, dt)
        assert float(jnp.max(jnp.abs(p_new - p))) < 0.01  # continuous: no jumps
        p, t_left = p_new, t_left - dt
        if t_left <= 0:
            break
    np.testing.assert_allclose(np.asarray(p), np.asarray(target), atol=1e-6)
    np.testing.assert_allclose(np.asarray(v), 0.0, atol=1e-6)


def _standing_sensordata():
    m = scenarios.flat_model()
    d = mujoco.MjData(m)
    d.qpos[:] = scenarios.settle_height(m, scenarios.nominal_qpos())
    mujoco.mj_forward(m, d)
    return m, d


@pytest.fixture(scope="module")
def ticked():
    """A jitted tick advanced into single support of a step-in-place command on fixed sensors."""
    _, d = _standing_sensordata()
    params = controller.ControllerParams.make("full")
    fh = controller.Footholds.flat()
    cmd = gait.Command.make(gait.MODE_STEP, 0.15, 10)
    sd = jnp.asarray(d.sensordata, jnp.float32)
    st = controller.init_state(sd, params)
    tick = jax.jit(controller.tick)
    for _ in range(300):
        ctrl, st, tel = tick(st, sd, cmd, fh, params)
    return tick, st, sd, cmd, fh, params


def test_tick_is_deterministic_and_finite(ticked):
    tick, st, sd, cmd, fh, params = ticked
    out1 = jax.device_get(tick(st, sd, cmd, fh, params))
    out2 = jax.device_get(tick(st, sd, cmd, fh, params))
    for a, b in zip(jax.tree_util.tree_leaves(out1), jax.tree_util.tree_leaves(out2)):
        np.testing.assert_array_equal(a, b)
    assert np.all(np.isfinite(out1[0]))
    assert int(out1[2].phase) == gait.PHASE_SINGLE


def test_tick_vmap_equals_single(ticked):
    tick, st, sd, cmd, fh, params = ticked
    sd2 = jnp.stack([sd, sd.at[3].add(0.05)])  # second robot: a different COM velocity
    st2 = jax.tree_util.tree_map(lambda x: jnp.stack([x, x]), st)
    batched = jax.jit(jax.vmap(controller.tick, in_axes=(0, 0, None, None, None)))(st2, sd2, cmd, fh, params)
    for i in range(2):
        single = tick(st, sd2[i], cmd, fh, params)
        for a, b in zip(jax.tree_util.tree_leaves(single), jax.tree_util.tree_leaves(batched)):
            np.testing.assert_allclose(np.asarray(b)[i], np.asarray(a), atol=1e-6)
    assert not np.allclose(np.asarray(batched[0][0]), np.asarray(batched[0][1]))


def test_desired_zmp_is_inside_the_stance_sole_and_follows_the_cp(ticked):
    tick, st, sd, cmd, fh, params = ticked
    stance = np.asarray(st.gait.foot_pos_m[int(st.gait.stance_side)])
    centre = stance[:2] + robot.SOLE_CENTER_M
    for dv in (-0.3, 0.0, 0.3):  # COM velocity pushes the CP forward or backward
        _, _, tel = tick(st, sd.at[3].set(dv), cmd, fh, params)
        z = np.asarray(tel.zmp_des_m)
        assert np.all(np.abs(z - centre) <= np.array(controller.SAFE_SOLE_HALF_M) + 1e-5)
    back = np.asarray(tick(st, sd.at[3].set(-0.3), cmd, fh, params)[2].zmp_des_m)
    front = np.asarray(tick(st, sd.at[3].set(0.3), cmd, fh, params)[2].zmp_des_m)
    assert front[0] > back[0]  # Eq. 10: the ZMP moves with the measured CP


def test_nan_sensors_give_finite_defined_footstep_decision(ticked):
    tick, st, sd, cmd, fh, params = ticked
    _, st_new, tel = tick(st, sd.at[0].set(jnp.nan), cmd, fh, params)
    assert np.all(np.isfinite(np.asarray(tel.landing_m)))  # footstep.py flags bad input, keeps nominal
