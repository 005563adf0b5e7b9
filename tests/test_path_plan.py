"""Nominal footstep plans: gait.nominal_landing with a (P,) plan, push.path_step_plan on the
stepping-stone path (host-side geometry and one small jitted function; no MJX)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gaitlab import terrain
from gaitlab.core import polygon
from gaitlab.humanoid import gait, robot
from gaitlab.scenarios import push
from gaitlab.terrain import regions


def _landing(lengths, steps_done, num_steps=10):
    feet = jnp.asarray([[0.3, 0.09, 0.1], [0.2, -0.09, 0.1]], jnp.float32)
    state = gait.GaitState.standing(feet).replace(
        steps_done=jnp.int32(steps_done), stance_side=jnp.int32(0)
    )
    cmd = gait.Command.make(gait.MODE_STEP, lengths, num_steps)
    return np.asarray(jax.jit(gait.nominal_landing)(state, cmd, gait.GaitParams()))


def test_a_plan_gives_step_k_its_own_length_and_repeats_the_last():
    plan = (0.1, 0.5, 0.2)
    for k, want in [(0, 0.1), (1, 0.5), (2, 0.2), (3, 0.2), (7, 0.2)]:
        got = _landing(plan, k)
        assert got[0] == pytest.approx(0.3 + want, abs=1e-6)  # ahead of the left stance
        assert got[1] == pytest.approx(0.09 - 0.18, abs=1e-6)  # the right foot's side
    # The closing step lands beside the stance foot whatever the plan says.
    assert _landing(plan, 9)[0] == pytest.approx(0.3, abs=1e-6)
    # A scalar is the same as a one-entry plan.
    np.testing.assert_allclose(_landing(0.15, 4), _landing((0.15,), 4), atol=0)


contains = jax.jit(polygon.contains)  # one program for every region and point


def _sole_x(plan):
    """Sole-centre x of every planned landing: right, left, right, ... from x = 0.01 m."""
    feet = [float(robot.SOLE_CENTER_M[0])] * 2  # left, right
    out = []
    for k, step in enumerate(plan):
        swing = 1 - k % 2  # right first
        feet[swing] = feet[1 - swing] + step
        out.append((swing, feet[swing]))
    return out


@pytest.mark.slow
def test_path_plan_puts_every_nominal_footstep_inside_a_region_with_margin():
    layout = push.path_layout()
    plan = push.path_step_plan(layout)
    rs = regions.region_set(layout, m_max=layout.k_stones, n_max=8, sole_half_m=robot.SOLE_HALF_M)
    back, front = push.PATH_BACK_MARGIN_M, push.PATH_FRONT_MARGIN_M
    # One step onto the platform front, then two per stone.
    assert len(plan) == 1 + 2 * push.PATH_STONES
    for k, (swing, x) in enumerate(_sole_x(plan)):
        y = robot.SIDE_SIGN[swing] * 0.5 * gait.GaitParams().foot_spacing_m
        hits = []
        for i in range(rs.count.shape[0]):
            if rs.count[i] == 0:
                continue
            region = polygon.Polygon(rs.vertices_m[i], rs.count[i])
            if bool(contains(region, jnp.asarray([x, y]))):
                xs = np.asarray(rs.vertices_m[i, : int(rs.count[i])])[:, 0]
                hits.append((x - xs.min(), xs.max() - x))
        assert len(hits) == 1, (k, x)
        behind, ahead = hits[0]
        # The left foot (odd steps) lands behind on a stone, the right foot in front.
        want = (back, None) if k % 2 else (None, front)
        if want[0] is not None:
            assert behind == pytest.approx(back, abs=1e-6)
        if want[1] is not None:
            assert ahead == pytest.approx(front, abs=1e-6)
    # The gap crossing: gap + sole length + 2 x shrink + both margins.
    cross = push.PATH_GAP_M + 2 * robot.SOLE_HALF_M[0] + 2 * regions.SHRINK_MARGIN_M + back + front
    np.testing.assert_allclose(plan[1::2], cross, atol=1e-6)
    on_stone = (
        push.PATH_STONE_LENGTH_M
        - 2 * robot.SOLE_HALF_M[0]
        - 2 * regions.SHRINK_MARGIN_M
        - back
        - front
    )
    np.testing.assert_allclose(plan[2::2], on_stone, atol=1e-6)


def test_path_plan_rejects_a_margin_the_stones_cannot_hold():
    with pytest.raises(ValueError, match="margin_m"):
        push.path_step_plan(push.path_layout(), back_margin_m=0.1, front_margin_m=0.1)


def test_stones_path_walks_the_plan_and_closes_on_the_last_stone():
    sc = push.get("stones-path")
    assert sc.cfg.step_length_m == push.path_step_plan(push.path_layout())
    assert sc.cfg.num_steps == len(sc.cfg.step_length_m) + 1
    last = _sole_x(sc.cfg.step_length_m)[-1][1]
    stone = terrain.footholds_m(sc.layout())[push.PATH_STONES]
    assert stone[:, 0].min() < last < stone[:, 0].max()
