"""The numbers of docs/paper.md's "The paper's long step over the 0.35 m ditch": where the far
side's region begins, the step that needs from where `paper-ditch` stands, the reachable
rectangle, and what the humanoid's legs reach at its nominal hip height (closed form, checked
with the leg IK)."""

import jax.numpy as jnp
import numpy as np
import pytest

from gaitlab import terrain
from gaitlab.core import paper
from gaitlab.humanoid import kinematics, robot
from gaitlab.terrain import regions

LEG_M = robot.THIGH_LENGTH_M + robot.SHANK_LENGTH_M  # 0.84
HIP_ABOVE_ANKLE_M = (
    robot.NOMINAL_PELVIS_HEIGHT_M + robot.HIP_OFFSET_M[0, 2] - robot.ANKLE_HEIGHT_M
)  # 0.75


def _far_side_begins_m():
    layout = terrain.ditch(paper.PAPER_DITCH_WIDTH_M, k_stones=2)
    rs = regions.region_set(layout, m_max=4, n_max=8, sole_half_m=robot.SOLE_HALF_M)
    starts = [
        float(np.min(np.asarray(rs.vertices_m[i, : int(rs.count[i]), 0])))
        for i in range(4)
        if int(rs.count[i])
    ]
    return max(starts)


def test_the_far_side_is_beyond_the_reachable_rectangle():
    begins = _far_side_begins_m()
    # far edge + the 3 cm shrink + the sole's back half-length (0.105 m), sole centres
    assert begins == pytest.approx(
        terrain.EDGE_X_M + 0.35 + regions.SHRINK_MARGIN_M + robot.SOLE_HALF_M[0], abs=1e-6
    )
    assert begins == pytest.approx(0.735, abs=1e-6)
    step = begins - robot.SOLE_CENTER_M[0]  # from paper-ditch's stance, ankle at x = 0
    assert step == pytest.approx(0.725, abs=1e-6)
    assert step > regions.ReachableRect().x_max_m == 0.6


def test_the_legs_reach_the_step_only_nearly_straight_at_the_nominal_hip_height():
    per_leg = np.sqrt(LEG_M**2 - HIP_ABOVE_ANKLE_M**2)
    assert 2 * per_leg == pytest.approx(0.757, abs=1e-3)  # both legs straight
    # 0.725 m with the pelvis midway: each ankle 0.3625 m from its hip, knee bent 0.26 rad
    pelvis = np.array([0.3625, 0.0, robot.NOMINAL_PELVIS_HEIGHT_M])  # soles at z = 0
    ankle = np.array([0.725, robot.HIP_OFFSET_M[0, 1], robot.ANKLE_HEIGHT_M])
    q = np.asarray(
        kinematics.leg_ik(jnp.asarray(pelvis), jnp.eye(3), jnp.asarray(ankle), jnp.eye(3), 0)
    )
    assert q[3] == pytest.approx(0.258, abs=2e-3)
    # from a stance at the near region's front (sole centre 0.115 m) the step is 0.62 m
    assert _far_side_begins_m() - 0.115 == pytest.approx(0.62, abs=1e-6)
