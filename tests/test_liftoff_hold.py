"""controller.hold_liftoff: the support foot's lift-off waits while the CP is inside the
double-support polygon but behind the next support foot's safe sole (Eq. 7), up to a bound."""

import functools

import jax
import jax.numpy as jnp
import pytest

from gaitlab.humanoid import gait, robot
from gaitlab.humanoid.liftoff_hold import hold_liftoff
from gaitlab.humanoid.params import ControllerParams
from gaitlab.humanoid.support import SAFE_SOLE_HALF_M

DT = robot.TIMESTEP_S
DS = 0.1
FRONT_X = 0.6  # ankle x of the front foot, the next support foot


def _double_support_due(phase_time_s=DS - DT / 2, steps_done=1):
    """Right foot behind at x = 0, left foot across at FRONT_X (landed: the next support),
    in double support with the lift-off due this tick."""
    feet = jnp.asarray(
        [[FRONT_X, 0.09, robot.ANKLE_HEIGHT_M], [0.0, -0.09, robot.ANKLE_HEIGHT_M]], jnp.float32
    )
    g = gait.GaitState.standing(feet)
    return g.replace(
        phase=jnp.int32(gait.PHASE_DOUBLE),
        stance_side=jnp.int32(0),
        phase_time_s=jnp.float32(phase_time_s),
        phase_duration_s=jnp.float32(DS),
        steps_done=jnp.int32(steps_done),
    )


@functools.cache
def _step(hold_max_s):
    """The jitted hold + gait advance, compiled once per bound."""
    params = ControllerParams.make(
        "full", gait=gait.GaitParams(double_support_s=DS), liftoff_hold_max_s=hold_max_s
    )
    cmd = gait.Command.make(gait.MODE_STEP, 0.0, 1_000_000)
    return jax.jit(
        lambda g, cp: gait.advance(hold_liftoff(g, cp, params, DT), cmd, params.gait, DT)
    )


def _phase_after(g, cp_x, hold_max_s=1.0):
    return _step(hold_max_s)(g, jnp.asarray([cp_x, 0.0], jnp.float32))


BACK_EDGE_X = FRONT_X + float(robot.SOLE_CENTER_M[0]) - SAFE_SOLE_HALF_M[0]


@pytest.mark.slow
@pytest.mark.parametrize(
    "cp_x, phase",
    [
        (BACK_EDGE_X - 0.1, gait.PHASE_DOUBLE),  # behind the front sole, between the feet: wait
        (BACK_EDGE_X + 0.01, gait.PHASE_SINGLE),  # on the front sole: lift off
        (-0.3, gait.PHASE_SINGLE),  # behind both feet: waiting cannot help, step
    ],
)
def test_liftoff_waits_only_while_the_cp_is_between_the_feet(cp_x, phase):
    assert int(_phase_after(_double_support_due(), cp_x).phase) == phase


@pytest.mark.slow
def test_no_hold_when_disabled_for_the_first_step_or_at_the_bound():
    behind = BACK_EDGE_X - 0.1
    phase = _phase_after(_double_support_due(), behind, hold_max_s=0.0).phase
    assert int(phase) == gait.PHASE_SINGLE
    assert int(_phase_after(_double_support_due(steps_done=0), behind).phase) == gait.PHASE_SINGLE
    g = _double_support_due().replace(
        phase_duration_s=jnp.float32(DS + 1.0), phase_time_s=jnp.float32(DS + 1.0 - DT / 2)
    )
    assert int(_phase_after(g, behind).phase) == gait.PHASE_SINGLE


@pytest.mark.slow
def test_a_held_double_support_lifts_off_once_the_cp_arrives():
    g = _double_support_due()
    for _ in range(50):
        g = _phase_after(g, BACK_EDGE_X - 0.1)
        assert int(g.phase) == gait.PHASE_DOUBLE
    assert float(g.phase_time_s) > DS + 40 * DT
    assert int(_phase_after(g, BACK_EDGE_X + 0.01).phase) == gait.PHASE_SINGLE
