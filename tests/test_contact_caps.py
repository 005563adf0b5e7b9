"""MJX contact caps of the scene (stones.scene_spec) and the audit of what they drop."""

import jax
import mujoco
import numpy as np
import pytest
from mujoco import mjx
from mujoco.mjx._src import collision_driver

from gaitlab import terrain
from gaitlab.humanoid import robot, start_state
from gaitlab.sim.mjx import checks as mjx_checks
from gaitlab.sim.mjx import scene as mjx_scene
from gaitlab.sim.mjx import stones

FEET = [g for side in robot.SOLE_CONTACT_GEOMS for g in side]
K = 3


def _scene(cap):
    layout = terrain.stone_path(0.2, k_stones=K, n_stones=K - 1)
    return stones.scene_spec(
        robot.MJCF_PATH,
        k_stones=K,
        foot_geoms=FEET,
        layout=layout,
        max_contact_points=cap,
        max_geom_pairs=cap,
    ).compile()


def _standing_data(mc):
    """MJX data (kinematics and contacts only) of the nominal posture with every sole sphere
    2 mm into the start platform."""
    qpos, _ = start_state.initial_state(0)
    qpos = start_state.settle_height(mc, qpos)
    qpos[2] -= 0.002
    m = mjx.put_model(mc)
    d = mjx.put_data(mc, mujoco.MjData(mc)).replace(qpos=qpos)
    return m, jax.jit(lambda m, d: mjx.collision(m, mjx.kinematics(m, d)))(m, d)


def test_caps_bound_the_contacts_mjx_carries():
    assert len(collision_driver.make_condim(_scene(-1))) == len(FEET) * (K + 1)
    assert len(collision_driver.make_condim(_scene(5))) == 5
    assert len(collision_driver.make_condim(mjx_scene.scene_model(16))) == mjx_scene.CONTACT_CAP
    with pytest.raises(ValueError, match="max_contact_points: must be -1"):
        _scene(0)


@pytest.mark.slow
def test_contacts_dropped_predicts_what_a_capped_scene_keeps():
    m, d = _standing_data(_scene(-1))
    touching, none = mjx_checks.contacts_dropped(m, d)
    assert int(touching) == len(FEET) and int(none) == 0
    touching, dropped = mjx_checks.contacts_dropped(m, d, max_contact_points=3, max_geom_pairs=3)
    assert int(dropped) == len(FEET) - 3
    m3, d3 = _standing_data(_scene(3))
    assert int(np.sum(np.asarray(d3._impl.contact.dist) < 0)) == int(touching) - int(dropped)
