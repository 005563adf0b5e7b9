"""MJX stone pool: batched layouts agree with layouts compiled into an MjModel."""

import os
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

from gaitlab import terrain
from gaitlab.humanoid import robot
from gaitlab.sim.mjx import stones

K = 6
FEET = ["foot_fl", "foot_fr", "foot_bl", "foot_br"]
# A stand-in robot: a free box on four sphere feet; its torso must not collide.
STAND_IN = """
<mujoco><worldbody><body name="bot" pos="0 0 0.5"><freejoint/>
  <geom name="torso" type="box" size="0.15 0.1 0.05" mass="10"/>
  <geom name="foot_fl" type="sphere" size="0.02" pos="0.1 0.06 -0.07"/>
  <geom name="foot_fr" type="sphere" size="0.02" pos="0.1 -0.06 -0.07"/>
  <geom name="foot_bl" type="sphere" size="0.02" pos="-0.1 0.06 -0.07"/>
  <geom name="foot_br" type="sphere" size="0.02" pos="-0.1 -0.06 -0.07"/>
</body></worldbody></mujoco>
"""
FOOT_DROP_M = 0.09  # body height at which the feet touch a surface at z = 0
SINK_M = 0.01  # the batched test sinks the feet this deep into a top at z = 0


def stand_in():
    return mujoco.MjSpec.from_string(STAND_IN)


def layouts():
    return [
        terrain.stone_field(0.1, 3, k_stones=K, n_rows=2, stones_per_row=2),
        terrain.ditch(0.3, k_stones=K, top_height_m=0.05),
        terrain.stone_path(0.2, k_stones=K, n_stones=3, lateral_stagger_m=0.3),
    ]


@pytest.fixture(scope="module")
def batched():
    """Forward kinematics and collision of three layouts in one vmapped mjx.forward."""
    model = stones.scene_spec(stand_in(), k_stones=K, foot_geoms=FEET).compile()
    lays = layouts()
    mx, in_axes = stones.randomize(mjx.put_model(model), terrain.stack_layouts(lays))
    qpos = jnp.array([0, 0, FOOT_DROP_M - SINK_M, 1, 0, 0, 0.0])
    data = mjx.make_data(model).replace(qpos=qpos)
    out = jax.jit(jax.vmap(mjx.forward, in_axes=(in_axes, None)))(mx, data)
    return model, lays, mx, in_axes, out


def test_stone_fields_equal_what_the_compiler_derives():
    lay = layouts()[0]
    model = stones.scene_spec(stand_in(), k_stones=K, foot_geoms=FEET, layout=lay).compile()
    ids = stones.stone_ids(model)
    fields = stones.stone_geom_fields(lay)
    for name in ("geom_pos", "geom_quat", "geom_size", "geom_rbound", "geom_aabb"):
        np.testing.assert_allclose(
            getattr(model, name)[ids], fields[name], atol=1e-12, err_msg=name
        )


@pytest.mark.slow
def test_batched_layouts_give_the_compiled_world_poses(batched):
    model, lays, _, _, out = batched
    for e, lay in enumerate(lays):
        direct = stones.scene_spec(stand_in(), k_stones=K, foot_geoms=FEET, layout=lay).compile()
        d = mujoco.MjData(direct)
        d.qpos[:] = [0, 0, FOOT_DROP_M - SINK_M, 1, 0, 0, 0]
        mujoco.mj_forward(direct, d)
        np.testing.assert_allclose(out.geom_xpos[e], d.geom_xpos, atol=1e-6)
        np.testing.assert_allclose(out.geom_xmat[e].reshape(-1, 9), d.geom_xmat, atol=1e-6)


@pytest.mark.slow
def test_only_geometry_fields_are_batched(batched):
    _, _, mx, in_axes, _ = batched
    leaves = jax.tree_util.tree_leaves_with_path(in_axes)  # None marks a shared field
    assert {jax.tree_util.keystr(path): v for path, v in leaves} == {
        f".{name}": 0 for name in ("geom_pos", "geom_quat", "geom_size", "geom_rbound", "geom_aabb")
    }
    assert mx.geom_pos.shape == (3, mx.ngeom, 3)


@pytest.mark.slow
def test_collisions_are_feet_against_terrain_only_and_see_the_batched_stones(batched):
    model, _, _, _, out = batched
    feet = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in FEET}
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, stones.FLOOR_NAME)
    stone_ids = stones.stone_ids(model)
    terrain_ids = {floor, *stone_ids.tolist()}
    geom = np.asarray(out._impl.contact.geom)  # (B, ncon, 2)
    dist = np.asarray(out._impl.contact.dist)  # (B, ncon)
    assert geom.shape[1] == len(FEET) * (K + 1)
    for g1, g2 in geom[0]:
        assert {g1, g2} & feet and {g1, g2} & terrain_ids
    # The feet are SINK_M deep in the start stone, whose top is at 0 (0.05 m in env 1); MJX
    # reports separated sphere-box pairs with a positive placeholder distance.
    on_start = np.any(geom == stone_ids[0], axis=-1)
    for e, top_m in enumerate([0.0, 0.05, 0.0]):
        np.testing.assert_allclose(dist[e][on_start[e]], -SINK_M - top_m, atol=1e-5)
    others = ~on_start & ~np.any(geom == floor, axis=-1)
    assert np.all(dist[others] > 0)
    on_floor = np.any(geom == floor, axis=-1)
    np.testing.assert_allclose(dist[on_floor], -SINK_M - terrain.PIT_FLOOR_Z_M, atol=1e-5)


@pytest.mark.slow
def test_parked_stones_lie_below_the_pit_floor(batched):
    model, lays, _, _, out = batched
    ids = stones.stone_ids(model)
    for e, lay in enumerate(lays):
        parked = ids[~lay.active]
        assert parked.size
        top = np.asarray(out.geom_xpos[e, parked, 2]) + stones.PARK_HALF_SIZE_M
        assert np.all(top < terrain.PIT_FLOOR_Z_M - 5.0)


def test_a_foot_over_a_gap_falls_to_the_pit_floor():
    lay = terrain.ditch(0.4, k_stones=K)
    model = stones.scene_spec(stand_in(), k_stones=K, foot_geoms=FEET, layout=lay).compile()
    for x, floor_z in ((0.0, 0.0), (terrain.EDGE_X_M + 0.2, terrain.PIT_FLOOR_Z_M)):
        d = mujoco.MjData(model)
        d.qpos[:3] = [x, 0.0, FOOT_DROP_M + 0.05]
        for _ in range(1500):
            mujoco.mj_step(model, d)
        assert d.qpos[2] - FOOT_DROP_M == pytest.approx(floor_z, abs=0.01)


def test_scene_sets_collision_bits_and_rejects_bad_input():
    spec = stones.scene_spec(stand_in(), k_stones=K, foot_geoms=FEET)
    bits = {g.name: (g.contype, g.conaffinity) for g in spec.geoms}
    assert bits["torso"] == (0, 0)
    assert all(bits[f] == (stones.FOOT_CONTYPE, stones.FOOT_CONAFFINITY) for f in FEET)
    assert (
        bits["stone_0"]
        == bits[stones.FLOOR_NAME]
        == (stones.TERRAIN_CONTYPE, stones.TERRAIN_CONAFFINITY)
    )
    with pytest.raises(ValueError, match=r"foot_geoms: \['toe'\] not among"):
        stones.scene_spec(stand_in(), k_stones=K, foot_geoms=["toe"])
    with pytest.raises(ValueError, match="layout: has 4 stone slots, the pool has k_stones=6"):
        stones.scene_spec(stand_in(), k_stones=K, foot_geoms=FEET, layout=terrain.ditch(k_stones=4))
    with pytest.raises(ValueError, match="clash with the stone pool"):
        stones.scene_spec(spec, k_stones=K, foot_geoms=FEET)
    mx = mjx.put_model(spec.compile())
    with pytest.raises(ValueError, match="layouts: have 4 stone slots, the model's pool has 6"):
        stones.randomize(mx, terrain.stack_layouts([terrain.ditch(k_stones=4)]))


HUMANOID = Path(__file__).resolve().parents[1] / "envs" / "humanoid.xml"


def test_pool_composes_with_the_humanoid():
    feet = [g for side in robot.SOLE_CONTACT_GEOMS for g in side]
    model = stones.scene_spec(
        os.fspath(HUMANOID), k_stones=8, foot_geoms=feet, layout=terrain.stone_path(0.2, k_stones=8)
    ).compile()
    data = mjx.make_data(model)
    assert data._impl.contact.geom.shape[0] == len(feet) * (8 + 1)
