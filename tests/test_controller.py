"""Controller pieces and the tick: hull, swing trajectory, Eq. 10 wiring, jit/vmap, determinism."""

import functools

import jax
import jax.numpy as jnp
import mjx_batch
import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from gaitlab import terrain
from gaitlab.core import polygon
from gaitlab.humanoid import controller, gait, robot, start_state
from gaitlab.humanoid.footholds import Footholds, landing_pose
from gaitlab.humanoid.params import ControllerParams
from gaitlab.humanoid.support import (
    SAFE_SOLE_HALF_M,
    sole_polygon,
    support_polygon,
)
from gaitlab.scenarios import flat
from gaitlab.sim import mujoco_c, outcomes
from gaitlab.sim.mjx import inputs as mjx_inputs
from gaitlab.sim.mjx.scene import MjxConfig


@pytest.mark.slow
def test_double_support_polygon_is_the_hull_of_both_soles():
    """support_polygon in double support against scipy's hull of the two safe soles, for random
    foot pairs and for feet side by side (the same x) metres along a walk, where the gift
    wrapping before hull_of_translates gave 1 or 8 vertices (its start, x * 1e6 + y, rounded
    onto a point inside the rear edge)."""
    rng = np.random.default_rng(0)
    feet = np.stack(
        [
            rng.uniform(-3, 3, (64, 2)),
            [0.09, -0.09] + rng.uniform(-0.06, 0.06, (64, 2)),
            np.full((64, 2), 0.1),
        ],
        axis=-1,
    )  # (64 pairs, 2 feet, xyz)
    feet[32:, 1, 0] = feet[32:, 0, 0]  # side by side
    support = jax.jit(jax.vmap(lambda f: support_polygon(gait.GaitState.standing(f))))(
        jnp.asarray(feet, jnp.float32)
    )
    for k in range(64):
        n = int(support.count[k])
        v = np.asarray(support.vertices_m[k, :n], np.float64)
        pts = np.concatenate(
            [np.asarray(sole_polygon(jnp.asarray(f, jnp.float32))) for f in feet[k]]
        ).astype(np.float64)
        area = 0.5 * np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
        assert n == len(ConvexHull(pts).vertices), k
        assert area > 0  # counter-clockwise
        assert area == pytest.approx(ConvexHull(pts).volume, rel=1e-5)
        assert (
            int(polygon.validity(polygon.Polygon(support.vertices_m[k], support.count[k])))
            == polygon.POLY_OK
        )


@pytest.mark.slow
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
    m = flat.flat_model()
    d = mujoco.MjData(m)
    d.qpos[:] = start_state.settle_height(m, start_state.nominal_qpos())
    mujoco.mj_forward(m, d)
    return m, d


@pytest.fixture(scope="module")
def ticked():
    """A jitted tick advanced into single support of a step-in-place command on fixed sensors."""
    _, d = _standing_sensordata()
    params = ControllerParams.make("full")
    fh = Footholds.flat(m_max=4)  # the MJX scenes' set (mjx_batch.CFG): one tick program
    cmd = gait.Command.make(gait.MODE_STEP, 0.15, 10)
    sd = jnp.asarray(d.sensordata, jnp.float32)
    st = controller.init_state(sd, params, fh)
    tick = mujoco_c.jit_tick(robot.TIMESTEP_S)  # the MuJoCo C loop's program (test_walk.py)
    for _ in range(300):
        ctrl, st, tel = tick(st, sd, cmd, fh, params)
    return tick, st, sd, cmd, fh, params


@pytest.mark.slow
def test_tick_is_deterministic_and_finite(ticked):
    tick, st, sd, cmd, fh, params = ticked
    out1 = jax.device_get(tick(st, sd, cmd, fh, params))
    out2 = jax.device_get(tick(st, sd, cmd, fh, params))
    for a, b in zip(jax.tree_util.tree_leaves(out1), jax.tree_util.tree_leaves(out2)):
        np.testing.assert_array_equal(a, b)
    assert np.all(np.isfinite(out1[0]))
    assert int(out1[2].phase) == gait.PHASE_SINGLE


@pytest.mark.slow
def test_the_batched_tick_equals_the_tick_alone():
    """tests/mjx_batch.py's rollouts (the controller vmapped inside the MJX program) at its
    PROBE_TICK, each still running: the tick alone on the same inputs (the MuJoCo C loop's
    program) gives the same joint targets, state and telemetry."""
    items, (_, tel, rec, probe), _ = mjx_batch.batch()
    tick = mujoco_c.jit_tick(robot.TIMESTEP_S)
    t = mjx_batch.PROBE_TICK
    running = [
        i
        for i in range(len(items))
        if rec["outcome"][i, t] == outcomes.RUNNING and rec["outcome"][i, t + 1] == outcomes.RUNNING
    ]
    # the pushed, the unpushed and paper-ditch's rollouts; the others have failed by then
    assert running == [mjx_batch.ALONE, mjx_batch.AGREE, *mjx_batch.PAPER], running

    def row(tree, *index):
        return jax.tree_util.tree_map(lambda x: np.asarray(x)[index], tree)

    for i in running:
        _, env, params = items[i]
        alone = tick(
            row(probe.st, i),
            row(probe.sensordata, i),
            row(probe.cmd, i),
            env.footholds,
            params.replace(strategy=env.strategy),
        )
        batched = (row(probe.ctrl, i), row(probe.st_after, i), row(tel, i, t))
        for a, b in zip(jax.tree_util.tree_leaves(alone), jax.tree_util.tree_leaves(batched)):
            np.testing.assert_allclose(np.asarray(a), b, rtol=0, atol=1e-6, err_msg=str(i))
    ctrls = np.asarray(probe.ctrl)[running]
    assert not np.allclose(ctrls[0], ctrls[1])  # the rows are different robots


@pytest.mark.slow
def test_tick_targets_the_tilt_of_a_tilted_region_and_commands_it_to_the_swing_leg(ticked):
    """The floor tilted by ~7 deg: the decision's landing tilt is the floor's, the swing foot
    starts turning towards it (its leg's targets change), the stance foot stays level; on the
    level floor nothing tilts."""
    tick, st, sd, cmd, fh, params = ticked
    normal = terrain.rotation_matrix(np.array([0.08, -0.1, 0.3]))[:, 2].astype(np.float32)
    tilted = fh.replace(normal=fh.normal.at[0].set(jnp.asarray(normal)))  # the floor's region
    ctrl, nst, _ = tick(st, sd, cmd, tilted, params)
    g = nst.gait
    assert int(g.phase) == gait.PHASE_SINGLE
    np.testing.assert_allclose(
        np.asarray(gait.foot_rotation(g.landing_tilt_rad))[:, 2], normal, atol=1e-6
    )
    swing = 1 - int(g.stance_side)
    assert np.any(np.asarray(g.foot_tilt_rad[swing]) != 0.0)  # on its way
    np.testing.assert_array_equal(np.asarray(g.foot_tilt_rad[1 - swing]), 0.0)
    flat_ctrl, flat_st, _ = tick(st, sd, cmd, fh, params)
    swing_act = robot.LEG_ACT_ID[swing]
    assert np.any(np.asarray(ctrl)[swing_act] != np.asarray(flat_ctrl)[swing_act])
    np.testing.assert_array_equal(np.asarray(flat_st.gait.foot_tilt_rad), 0.0)
    np.testing.assert_array_equal(np.asarray(flat_st.gait.landing_tilt_rad), 0.0)


@pytest.mark.slow
def test_desired_zmp_is_inside_the_stance_sole_and_follows_the_cp(ticked):
    tick, st, sd, cmd, fh, params = ticked
    stance = np.asarray(st.gait.foot_pos_m[int(st.gait.stance_side)])
    centre = stance[:2] + robot.SOLE_CENTER_M
    for dv in (-0.3, 0.0, 0.3):  # COM velocity pushes the CP forward or backward
        _, _, tel = tick(st, sd.at[3].set(dv), cmd, fh, params)
        z = np.asarray(tel.zmp_des_m)
        assert np.all(np.abs(z - centre) <= np.array(SAFE_SOLE_HALF_M) + 1e-5)
    back = np.asarray(tick(st, sd.at[3].set(-0.3), cmd, fh, params)[2].zmp_des_m)
    front = np.asarray(tick(st, sd.at[3].set(0.3), cmd, fh, params)[2].zmp_des_m)
    assert front[0] > back[0]  # Eq. 10: the ZMP moves with the measured CP


@pytest.mark.slow
def test_nan_sensors_give_finite_defined_footstep_decision(ticked):
    tick, st, sd, cmd, fh, params = ticked
    _, st_new, tel = tick(st, sd.at[0].set(jnp.nan), cmd, fh, params)
    # footstep.py flags bad input, keeps nominal
    assert np.all(np.isfinite(np.asarray(tel.landing_m)))


def test_level_surface_gives_the_identity_and_the_old_landing_point_exactly():
    """Normal (0, 0, 1): the foot rotation is exactly the identity and the landing point is the
    former one (sole centre minus its offset, top + ankle height), bit for bit in float32."""
    rng = np.random.default_rng(0)
    fh = Footholds.flat()
    pose = jax.jit(landing_pose)
    for _ in range(50):
        top = np.float32(rng.uniform(-0.3, 0.3))
        fh = fh.replace(top_z_m=jnp.asarray([top]))
        xy = jnp.asarray(rng.uniform(-2.0, 2.0, 2), jnp.float32)
        ankle, tilt = pose(fh, jnp.int32(0), xy)
        old = jnp.concatenate(
            [
                xy - jnp.asarray(robot.SOLE_CENTER_M, jnp.float32),
                (jnp.asarray(top) + robot.ANKLE_HEIGHT_M)[None],
            ]
        )
        np.testing.assert_array_equal(np.asarray(ankle), np.asarray(old))
        np.testing.assert_array_equal(np.asarray(tilt), 0.0)
    np.testing.assert_array_equal(np.asarray(jax.jit(gait.foot_rotation)(tilt)), np.eye(3))


def _swinging(liftoff_tilt, landing_tilt, duration_s=0.6):
    g = gait.GaitState.standing(jnp.asarray([[0.0, 0.09, 0.1], [0.0, -0.09, 0.1]]))
    return g.replace(
        phase=jnp.int32(gait.PHASE_SINGLE),
        phase_duration_s=jnp.asarray(duration_s),
        stance_side=jnp.int32(0),
        landing_m=jnp.asarray([0.15, -0.09, 0.15]),
        foot_tilt_rad=g.foot_tilt_rad.at[1].set(liftoff_tilt).at[0].set([0.05, -0.02]),
        landing_tilt_rad=jnp.asarray(landing_tilt),
    )


@jax.jit
def _swing_tilts(a, b):
    """Swing-foot and stance-foot tilts (300, 2) over a 0.6 s swing from tilt a to b whose target
    moves by 0.03 rad and whose step time shortens by 0.1 s after 100 ticks; the final state."""
    dt, params = 0.002, gait.GaitParams()

    def tick(g, k):
        g = jax.lax.cond(
            k == 100,
            lambda g: g.replace(
                landing_tilt_rad=g.landing_tilt_rad + 0.03,
                phase_duration_s=g.phase_duration_s - 0.1,
            ),
            lambda g: g,
            g,
        )
        g = gait.swing_update(g, params, dt)
        return g.replace(phase_time_s=g.phase_time_s + dt), (g.foot_tilt_rad[1], g.foot_tilt_rad[0])

    g, (swing, stance) = jax.lax.scan(tick, _swinging(a, b), jnp.arange(300))
    return swing, stance, g


@pytest.mark.slow
@given(
    a=st.tuples(st.floats(-0.18, 0.18), st.floats(-0.18, 0.18)),
    b=st.tuples(st.floats(-0.18, 0.18), st.floats(-0.18, 0.18)),
)
@settings(max_examples=30)
def test_swing_tilt_goes_smoothly_from_liftoff_to_landing_tilt(a, b):
    """The swing foot's tilt starts at its lift-off tilt at rest, moves without jumps (also when
    the target and step time change mid-swing), ends at the landing tilt at rest, and is kept
    at landing; the stance foot's tilt does not move."""
    with jax.enable_x64(True):
        swing, stance, g = jax.device_get(_swing_tilts(jnp.asarray(a), jnp.asarray(b)))
        target = np.asarray(b) + 0.03
        steps = np.abs(np.diff(np.concatenate([np.asarray(a)[None], swing]), axis=0))
        assert steps[0].max() < 1e-5  # leaves the lift-off tilt at rest
        assert steps.max() < 5e-3  # no jumps (the whole move is up to 0.39 rad)
        np.testing.assert_array_equal(stance, np.broadcast_to([0.05, -0.02], stance.shape))
        np.testing.assert_allclose(swing[-1], target, atol=1e-12)
        np.testing.assert_allclose(g.swing_tilt_vel_rad_s, 0.0, atol=1e-12)
        command = gait.Command.make(gait.MODE_STEP, 0.15, 10, dtype=jnp.float64)
        landed = gait.advance(jax.tree.map(jnp.asarray, g), command, gait.GaitParams(), 0.002)
        assert int(landed.phase) == gait.PHASE_DOUBLE
        np.testing.assert_allclose(np.asarray(landed.foot_tilt_rad[1]), target, atol=1e-12)


@functools.partial(jax.jit, static_argnums=0)
def _swing_path(tail_s):
    """Swing-foot ankle positions (300, 3) over a 0.6 s swing with a landing tail of tail_s."""
    dt, params = 0.002, gait.GaitParams()

    def tick(g, _):
        g = gait.swing_update(g, params, dt, tail_s)
        return g.replace(phase_time_s=g.phase_time_s + dt), g.foot_pos_m[1]

    return jax.lax.scan(tick, _swinging([0.0, 0.0], [0.0, 0.0]), None, length=300)[1]


def test_landing_tail_brings_the_foot_down_vertically_onto_its_target():
    """With a landing tail the horizontal motion ends tail_s before the landing, at the target,
    at rest, while the foot is still above the landing height; both paths end at the target."""
    plain, tailed = (np.asarray(jax.device_get(_swing_path(t))) for t in (0.0, 0.08))
    target = np.asarray([0.15, -0.09, 0.15])
    for path in (plain, tailed):
        np.testing.assert_allclose(path[-1], target, atol=1e-6)
    tail_ticks = round(0.08 / 0.002)
    last = tailed[-tail_ticks:]
    np.testing.assert_allclose(last[:, :2], np.broadcast_to(target[:2], (tail_ticks, 2)), atol=1e-6)
    assert last[0, 2] > target[2] + 0.005  # still up when the horizontal motion ends
    assert np.all(np.diff(last[:, 2]) <= 1e-7)  # then only down
    # Without the tail the foot is still short of the target horizontally at that time.
    assert np.linalg.norm(plain[-tail_ticks, :2] - target[:2]) > 0.001


def test_decision_is_frozen_before_the_landing_tail_begins():
    """The footstep decision closes min_remaining_s before the landing, or landing_tail_s when
    that is longer, so the target cannot move while the foot comes down vertically."""
    g = _swinging([0.0, 0.0], [0.0, 0.0])  # a 0.6 s swing
    at = lambda t: g.replace(phase_time_s=jnp.asarray(t))  # noqa: E731
    plain = ControllerParams.make("full")
    tailed = ControllerParams.make("full", landing_tail_s=0.3)
    assert plain.min_remaining_s == 0.2
    assert bool(controller.decision_open(at(0.35), plain))  # 0.25 s left
    assert not bool(controller.decision_open(at(0.35), tailed))
    assert bool(controller.decision_open(at(0.25), tailed))  # 0.35 s left
    assert not bool(controller.decision_open(at(0.45), plain))  # 0.15 s left


def test_footholds_for_takes_the_normal_of_the_stone_under_each_region():
    lay = terrain.make_layout(
        [[0.0, 0.0, 0.0], [0.6, 0.0, 0.05]],
        [[0.3, 0.3, 0.05], [0.2, 0.2, 0.05]],
        [[0.0, 0.0, 0.4], [0.1, -0.15, 0.3]],
        k_stones=2,
    )
    fh = mjx_inputs.footholds_for(lay, MjxConfig(k_stones=2, m_max=4, n_max=8))
    rot = terrain.rotation_matrix(np.asarray(lay.rpy_rad))
    np.testing.assert_array_equal(
        np.asarray(fh.normal[0]), [0.0, 0.0, 1.0]
    )  # level (yawed) start stone
    np.testing.assert_allclose(np.asarray(fh.normal[1]), rot[1][:, 2], atol=1e-7)
    np.testing.assert_array_equal(np.asarray(fh.normal[2:]), [[0.0, 0.0, 1.0]] * 2)  # unused slots
    assert np.asarray(fh.normal).dtype == np.float32


@pytest.mark.slow
def test_reachable_regions_kept_from_lift_off_equal_those_of_the_current_support_foot():
    """ControllerState.reachable is computed at each lift-off; through tests/mjx_batch.py's
    walks (pushed, in front of ditches, with several regions) it equals, exactly, the regions
    recomputed at every tick of single support."""
    items, (_, tel, rec, _), _ = mjx_batch.batch()
    # each tick after which the rollout still runs, in single support
    running = rec["outcome"][:, 1:] == outcomes.RUNNING
    single = running & (np.asarray(tel.phase)[:, :-1] == gait.PHASE_SINGLE)
    assert np.all(rec["reachable_kept"][:, :-1][single])
    for i in (mjx_batch.ALONE, mjx_batch.AGREE, *mjx_batch.PAPER):  # the walks that go on
        assert set(np.asarray(tel.stance_side)[i, :-1][single[i]]) == {0, 1}, i  # both feet
        assert np.sum(np.asarray(items[i][1].footholds.regions.count) > 0) >= 2, i


@pytest.mark.slow
def test_swing_pelvis_feedback_keeps_the_swing_foot_on_its_world_reference_when_leaning(ticked):
    """The pelvis measured 5 deg pitched forward (and 2 deg rolled): with the compensation the
    swing leg's joint targets, put on the leaning pelvis (MuJoCo kinematics), place the ankle
    at its world reference; without it the ankle is centimetres off; the stance leg's targets
    do not depend on it."""
    tick, st, _, cmd, fh, params = ticked
    m, d = _standing_sensordata()
    lean = terrain.rotation_matrix(np.array([np.deg2rad(2.0), np.deg2rad(5.0), 0.0]))
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, lean.reshape(-1))
    d.qpos[3:7] = q
    mujoco.mj_forward(m, d)
    sd = jnp.asarray(d.sensordata, jnp.float32)
    swing = 1 - int(st.gait.stance_side)
    errors = []
    for w in (0.0, 1.0):
        ctrl, nst, _ = tick(st, sd, cmd, fh, params.replace(swing_pelvis_feedback=w))
        d.qpos[robot.LEG_QPOS_ADR[swing]] = np.asarray(ctrl)[robot.LEG_ACT_ID[swing]]
        mujoco.mj_kinematics(m, d)
        ankle = d.site_xpos[
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, robot.ANKLE_SITES[swing])
        ]
        errors.append(np.linalg.norm(ankle - np.asarray(nst.gait.foot_pos_m[swing])))
        if w == 0.0:
            stance_ctrl = np.asarray(ctrl)[robot.LEG_ACT_ID[1 - swing]]
    assert errors[1] < 1e-3 < 0.03 < errors[0]
    np.testing.assert_array_equal(np.asarray(ctrl)[robot.LEG_ACT_ID[1 - swing]], stance_ctrl)


def test_impulse_bounded_step_caps_the_torque_by_the_impulse_left_over_the_swing_left():
    from gaitlab.humanoid import arm_drive

    off = ControllerParams.make("full", torque_impulse_bound=0.0)
    assert controller.impulse_bounded_step(off, jnp.float32(0.6), jnp.float32(0.5)) is off.step
    on = ControllerParams.make("full")
    assert on.torque_impulse_bound == 1.0
    deliverable = arm_drive.DELIVERABLE[on.arm_momentum_drive]
    table = np.asarray(deliverable.impulse_nms)
    k = deliverable.swing_s.index(0.6)
    # between two measured durations the budget is linear, outside them the nearest one's
    for swing_s, expected in (
        (0.6, table[k]),
        (0.7, 0.5 * (table[k] + table[k + 1])),
        (0.1, table[0]),
        (3.0, table[-1]),
    ):
        got = deliverable.swing_impulse_nms(jnp.float32(swing_s))
        np.testing.assert_allclose(np.asarray(got), expected, rtol=1e-6)
    budget = table[k]
    spent = np.array([[0.5, 0.0], [4.0, 1.0]], np.float32)
    for swing_left_s in (0.05, 0.5):
        left = jnp.float32(swing_left_s)
        got = controller.impulse_bounded_step(on, jnp.float32(0.6), left, spent)
        horizon_s = max(swing_left_s, on.min_remaining_s)
        expected = np.minimum(deliverable.torque_nm, (budget - spent) / horizon_s)
        np.testing.assert_allclose(np.asarray(got.torque_max_nm), expected, rtol=1e-6)
    overspent = controller.impulse_bounded_step(on, 0.6, jnp.float32(0.5), budget + 1.0)
    np.testing.assert_array_equal(np.asarray(overspent.torque_max_nm), 0.0)
    half = ControllerParams.make("full", torque_impulse_bound=0.5)
    got = controller.impulse_bounded_step(half, jnp.float32(0.6), jnp.float32(0.5))
    np.testing.assert_allclose(np.asarray(got.torque_max_nm), 0.5 * budget / 0.5, rtol=1e-6)


def test_one_swing_of_decisions_commands_at_most_the_drive_impulse():
    """Ticks that each ask for the most torque allowed of each sign, over a swing whose decided
    duration grows from 0.6 s to 0.8 s halfway: what they command stays within the longer
    swing's budget, per axis and sign, and spends most of it."""
    from gaitlab.humanoid import arm_drive

    on = ControllerParams.make("full")
    deliverable = arm_drive.DELIVERABLE[on.arm_momentum_drive]
    dt = robot.TIMESTEP_S
    bound = jax.jit(
        lambda swing, left, spent: (
            controller.impulse_bounded_step(on, swing, left, spent).torque_max_nm
        )
    )
    spent = np.zeros((2, 2), np.float32)
    t, duration = 0.0, 0.6
    while duration - t > on.min_remaining_s:
        if t >= 0.3:
            duration = 0.8
        left = jnp.float32(duration - t)
        spent = spent + dt * np.asarray(bound(jnp.float32(duration), left, spent))
        t += dt
    budget = np.asarray(deliverable.swing_impulse_nms(0.8))
    assert np.all(spent <= budget * (1 + 1e-5))
    assert np.all(spent >= 0.6 * budget)
