"""Layouts: exact gap widths, reproducibility, pool padding and validation messages."""

import itertools
import math

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gaitlab import terrain

K = 24


def consecutive_x_gaps(layout, rows):
    """x gaps between consecutive groups of stone slots (lists of indices)."""
    corners = terrain.footholds_m(layout)
    lo, hi = corners[..., 0].min(axis=-1), corners[..., 0].max(axis=-1)
    return [min(lo[b]) - max(hi[a]) for a, b in zip(rows, rows[1:])], lo, hi


@pytest.mark.parametrize("gap", [0.0, 0.05, 0.35, 0.6])
def test_ditch_and_path_have_the_exact_gap(gap):
    lay = terrain.ditch(gap, k_stones=K)
    near, far = terrain.foothold_polygons(lay)
    assert near.distance(far) == pytest.approx(gap, abs=1e-12)
    assert near.bounds[2] == pytest.approx(terrain.EDGE_X_M)

    lay = terrain.stone_path(gap, k_stones=K, n_stones=5, lateral_stagger_m=0.2)
    polys = terrain.foothold_polygons(lay)
    assert len(polys) == 6
    for a, b in zip(polys, polys[1:]):
        assert a.distance(b) == pytest.approx(gap, abs=1e-12)
    ys = np.asarray(lay.top_center_m)[1:6, 1]
    np.testing.assert_allclose(ys, [0.1, -0.1, 0.1, -0.1, 0.1])


@settings(max_examples=25, deadline=None)
@given(gap=st.floats(0.0, 0.6), seed=st.integers(0, 2**31 - 1), per_row=st.integers(1, 3))
def test_field_narrowest_gap_is_exact_and_no_gap_is_narrower(gap, seed, per_row):
    lay = terrain.stone_field(gap, seed, k_stones=K, n_rows=4, stones_per_row=per_row)
    rows = [[0]] + [list(range(1 + r * per_row, 1 + (r + 1) * per_row)) for r in range(4)]
    gaps, _, _ = consecutive_x_gaps(lay, rows)
    np.testing.assert_allclose(gaps, gap, atol=1e-12)
    polys = terrain.foothold_polygons(lay)
    row_of = {i: r for r, row in enumerate(rows) for i in row}
    for i, j in itertools.combinations(range(len(polys)), 2):
        if row_of[i] != row_of[j]:
            assert polys[i].distance(polys[j]) >= gap - 1e-12


def test_field_is_reproducible_from_seed_and_random_within_bounds():
    a = terrain.stone_field(0.2, 7, k_stones=K)
    b = terrain.stone_field(0.2, 7, k_stones=K)
    c = terrain.stone_field(0.2, 8, k_stones=K)
    for f in ("top_center_m", "half_size_m", "rpy_rad", "active"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert not np.array_equal(a.top_center_m, c.top_center_m)
    rpy = a.rpy_rad[1:9]
    assert np.all(np.abs(rpy[:, :2]) <= math.radians(10.0)) and np.any(np.abs(rpy[:, :2]) > 0.01)
    assert np.all(np.abs(a.top_center_m[1:9, 2]) <= 0.05)


def test_pool_padding_and_batching():
    lay = terrain.stone_path(0.2, k_stones=K, n_stones=3)
    assert lay.active.tolist() == [True] * 4 + [False] * (K - 4)
    assert np.all(lay.half_size_m[4:] == 0)
    batch = terrain.stack_layouts([lay, terrain.ditch(0.3, k_stones=K)])
    assert batch.top_center_m.shape == (2, K, 3) and batch.k_stones == K
    with pytest.raises(ValueError, match="same k_stones"):
        terrain.stack_layouts([lay, terrain.ditch(0.3, k_stones=K + 1)])


def test_rotation_matches_mujoco_xyz_euler():
    rng = np.random.default_rng(0)
    for rpy in rng.uniform(-1.0, 1.0, (5, 3)):
        quat, mat = np.zeros(4), np.zeros(9)
        mujoco.mju_euler2Quat(quat, rpy, "XYZ")
        mujoco.mju_quat2Mat(mat, quat)
        np.testing.assert_allclose(terrain.rotation_matrix(rpy), mat.reshape(3, 3), atol=1e-12)


def test_footholds_of_a_tilted_stone_are_its_projected_top_face():
    lay = terrain.make_layout([[1.0, 2.0, 0.3]], [[0.2, 0.1, 0.05]], [[0.0, 0.3, 0.0]], k_stones=2)
    corners = terrain.footholds_m(lay)[0]
    half_x = 0.2 * math.cos(0.3)
    np.testing.assert_allclose(
        corners,
        [[1 - half_x, 1.9], [1 + half_x, 1.9], [1 + half_x, 2.1], [1 - half_x, 2.1]],
        atol=1e-12,
    )


def test_merged_blocks_are_separate_stones_close_together():
    lay = terrain.merged_stones(0.2, k_stones=K, n_blocks=4, joint_m=0.02)
    polys = terrain.foothold_polygons(lay)
    assert len(polys) == 5
    assert polys[0].distance(polys[1]) == pytest.approx(0.2)
    for a, b in zip(polys[1:], polys[2:]):
        assert a.distance(b) == pytest.approx(0.02)


def test_from_config_dispatches_and_names_bad_keys():
    lay = terrain.from_config({"kind": "path", "gap_width_m": 0.3, "n_stones": 2}, k_stones=K)
    assert int(lay.active.sum()) == 3
    field = terrain.from_config({"kind": "field"}, k_stones=K, seed=5)
    np.testing.assert_array_equal(
        field.top_center_m, terrain.stone_field(k_stones=K, seed=5).top_center_m
    )
    with pytest.raises(ValueError, match=r"kind: must be one of \['ditch', 'field'"):
        terrain.from_config({"kind": "maze"}, k_stones=K)
    with pytest.raises(ValueError, match=r"path: unknown keys \['gap'\]"):
        terrain.from_config({"kind": "path", "gap": 0.3}, k_stones=K)


ONE = dict(
    top_center_m=[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], half_size_m=[[0.2, 0.2, 0.1], [0.2, 0.2, 0.1]]
)


@pytest.mark.parametrize(
    "change, message",
    [
        (
            dict(top_center_m=[[0.0, 0.0, 0.0], [0.3, 0.1, 0.2]]),
            r"stones 0 and 1 overlap \(0\.03 m\^2",
        ),
        (
            dict(half_size_m=[[0.2, 0.2, 0.1], [0.2, -0.2, 0.1]]),
            r"half_size_m: stone 1 has half sizes \[0\.2, -0\.2, 0\.1\]; all must be > 0",
        ),
        (
            dict(top_center_m=[[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0]]),
            r"top_center_m: stone 1 is not finite",
        ),
        (dict(rpy_rad=[[0.0, 0.0, 0.0], [0.0, 0.0, np.inf]]), r"rpy_rad: stone 1 is not finite"),
        (dict(rpy_rad=[[0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]), r"rpy_rad: stone 0 has roll/pitch"),
        (dict(k_stones=1), r"k_stones: layout has 2 stones but the pool holds k_stones=1"),
        (dict(half_size_m=[[0.2, 0.2], [0.2, 0.2]]), r"half_size_m: expected shape \(2, 3\)"),
    ],
)
def test_bad_layouts_raise_naming_the_problem(change, message):
    args = {**ONE, "k_stones": 4, **change}
    with pytest.raises(ValueError, match=message):
        terrain.make_layout(**args)


def test_touching_stones_are_allowed():
    lay = terrain.make_layout([[0.0, 0.0, 0.0], [0.4, 0.0, 0.0]], ONE["half_size_m"], k_stones=2)
    assert lay.active.all()


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: terrain.ditch(-0.1, k_stones=K), "gap_width_m: must be a finite number >= 0"),
        (lambda: terrain.stone_path(np.nan, k_stones=K), "gap_width_m"),
        (lambda: terrain.stone_path(0.2, k_stones=K, stone_length_m=-0.3), "stone_length_m"),
        (
            lambda: terrain.stone_path(0.2, k_stones=4, n_stones=6),
            "layout has 7 stones but the pool holds k_stones=4",
        ),
        (
            lambda: terrain.stone_field(0.2, 0, k_stones=K, width_range_m=(0.3, 0.2)),
            "width_range_m",
        ),
        (lambda: terrain.stone_field(0.2, 0, k_stones=K, max_tilt_rad=1.0), "max_tilt_rad"),
        (lambda: terrain.merged_stones(k_stones=K, n_blocks=0), "n_blocks"),
    ],
)
def test_generators_validate_their_parameters(call, message):
    with pytest.raises(ValueError, match=message):
        call()
