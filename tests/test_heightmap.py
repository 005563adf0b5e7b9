"""Heightmap and landing surface against analytic tilted planes (Section VI)."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gaitlab import terrain
from gaitlab.terrain import heightmap

pytestmark = pytest.mark.slow  # compiled heightmaps at several shapes

K = 3
ORIGIN_M, CELL_M, SHAPE = (-1.0, -1.0), 0.01, (201, 201)


@pytest.fixture(scope="module")
def fns():
    build = jax.jit(lambda lay: heightmap.build_heightmap(lay, ORIGIN_M, CELL_M, SHAPE))
    land = jax.jit(jax.vmap(heightmap.landing_surface, in_axes=(None, 0, 0)))
    return build, land


def one_stone(center, half, rpy):
    return terrain.make_layout([center], [half], [rpy], k_stones=K)


@settings(max_examples=15, deadline=None)
@given(
    roll=st.floats(-0.35, 0.35),
    pitch=st.floats(-0.35, 0.35),
    yaw=st.floats(-3.1, 3.1),
    height=st.floats(-0.2, 0.3),
)
def test_landing_on_a_tilted_stone_recovers_its_plane(fns, roll, pitch, yaw, height):
    build, land = fns
    lay = one_stone([0.05, -0.02, height], [0.5, 0.45, 0.1], [roll, pitch, yaw])
    hm = build(lay)
    rng = np.random.default_rng(0)
    points = rng.uniform(-0.08, 0.08, (4, 2)).astype(np.float32)
    yaws = np.array([yaw, yaw, yaw + 0.7, yaw - 1.3], np.float32)
    out = land(hm, points, yaws)
    rot = terrain.rotation_matrix(np.array([roll, pitch, yaw]))
    n = rot[:, 2]
    want_h = height - (n[0] * (points[:, 0] - 0.05) + n[1] * (points[:, 1] + 0.02)) / n[2]
    np.testing.assert_allclose(out.height_m, want_h, atol=2e-5)
    np.testing.assert_allclose(out.normal, np.broadcast_to(n, (4, 3)), atol=2e-5)
    np.testing.assert_allclose(out.roll_rad[:2], roll, atol=2e-5)
    np.testing.assert_allclose(out.pitch_rad[:2], pitch, atol=2e-5)
    np.testing.assert_allclose(out.support, 1.0)


def test_landing_tilt_lays_the_sole_on_the_plane(fns):
    """Rz(yaw) Ry(pitch) Rx(roll) built from the fitted angles has the plane's normal as z."""
    build, land = fns
    lay = one_stone([0.0, 0.0, 0.0], [0.5, 0.5, 0.1], [0.2, -0.25, 0.4])
    out = land(build(lay), jnp.zeros((1, 2)), jnp.array([1.1]))
    rot = terrain.rotation_matrix(np.array([out.roll_rad[0], out.pitch_rad[0], 1.1]))
    np.testing.assert_allclose(rot[:, 2], out.normal[0], atol=1e-6)


def test_sole_over_an_edge_takes_the_stone_plane_and_over_a_gap_the_floor(fns):
    build, land = fns
    lay = terrain.make_layout(
        [[0.0, 0.0, 0.1], [0.6, 0.0, 0.3]], [[0.2, 0.3, 0.1], [0.1, 0.3, 0.1]], k_stones=K
    )
    hm = build(lay)
    # Toe 0.115 m ahead of the ankle: at x = 0.15 the front of the sole hangs over the gap.
    points = jnp.array([[0.15, 0.0], [0.35, 0.0], [0.5, 0.0]])
    out = land(hm, points, jnp.zeros(3))
    np.testing.assert_allclose(out.height_m[0], 0.1, atol=1e-6)
    np.testing.assert_allclose(out.pitch_rad[0], 0.0, atol=1e-6)
    assert 0.3 < float(out.support[0]) < 1.0
    np.testing.assert_allclose(out.height_m[1], terrain.PIT_FLOOR_Z_M, atol=1e-6)
    assert float(out.support[1]) == 0.0
    # Straddling the higher stone's back edge: only the part on the stone counts.
    np.testing.assert_allclose(out.height_m[2], 0.3, atol=1e-6)


def test_heightmap_is_the_highest_surface_and_marks_stones(fns):
    build, _ = fns
    lay = terrain.make_layout(
        [[0.0, 0.0, 0.1], [0.5, 0.5, 0.25]],
        [[0.3, 0.3, 0.1], [0.2, 0.1, 0.1]],
        [[0, 0, 0], [0, 0, math.pi / 4]],
        k_stones=K,
    )
    hm = build(lay)
    xs = ORIGIN_M[0] + CELL_M * np.arange(SHAPE[0])
    ys = ORIGIN_M[1] + CELL_M * np.arange(SHAPE[1])
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    u = ((gx - 0.5) + (gy - 0.5)) / math.sqrt(2)
    v = (-(gx - 0.5) + (gy - 0.5)) / math.sqrt(2)

    def inside(eps):
        in0 = (np.abs(gx) < 0.3 + eps) & (np.abs(gy) < 0.3 + eps)
        in1 = (np.abs(u) < 0.2 + eps) & (np.abs(v) < 0.1 + eps)
        return in0, in1

    (in0, in1), (out0, out1) = inside(-1e-4), inside(1e-4)
    clear = (in0 == out0) & (in1 == out1)  # not within 1e-4 m of an edge
    want = np.where(in1, 0.25, np.where(in0, 0.1, terrain.PIT_FLOOR_Z_M))
    np.testing.assert_allclose(np.asarray(hm.height_m)[clear], want[clear], atol=1e-6)
    np.testing.assert_array_equal(np.asarray(hm.on_stone)[clear], (in0 | in1)[clear])
    assert (~clear).sum() <= 4 * 61  # only the level stone's edges fall on grid lines
    h, on = heightmap.surface_height(lay, jnp.array([0.5, 0.5]))
    assert float(h) == pytest.approx(0.25) and bool(on)
