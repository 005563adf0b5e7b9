"""A landing's sole against its stone (sim.mjx.statistics.sole_on_stone): tilt error and corners
on the stone, against a float64 reference built with scipy's rotations."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gaitlab import terrain
from gaitlab.humanoid import robot
from gaitlab.sim.mjx import statistics

SOLE = np.array([[x, y, 0.0] for x in robot.SOLE_X_M for y in robot.SOLE_Y_M])  # foot frame


def stones(layout):
    """The stone arrays sole_on_stone takes (box centres, rotations, half sizes, active), from
    scipy's extrinsic x-y-z rotations of the layout's roll, pitch and yaw."""
    rot = Rotation.from_euler("xyz", layout.rpy_rad).as_matrix()
    half = np.asarray(layout.half_size_m)
    center = np.asarray(layout.top_center_m) - rot[:, :, 2] * half[:, 2:3]
    return center, rot, half, np.asarray(layout.active)


def sole(position_m, rpy_rad):
    """(corners (4, 3), normal (3,)) of a sole whose centre is at position_m, tilted rpy_rad."""
    rot = Rotation.from_euler("xyz", rpy_rad).as_matrix()
    centre = SOLE.mean(axis=0)
    return (SOLE - centre) @ rot.T + position_m, rot[:, 2]


def reference(corners, normal, center, rot, half, active):
    """Float64 loop: the highest stone whose top contains the sole centre along its normal."""
    best, found = None, False
    for k in np.flatnonzero(active):
        top = center[k] + rot[k][:, 2] * half[k, 2]
        local = rot[k].T @ (corners.mean(axis=0) - top)
        if np.all(np.abs(local[:2]) <= half[k, :2]) and (best is None or top[2] > best[1][2]):
            best, found = (k, top), True
    if not found:
        return 0.0, False, False
    k, top = best
    tilt = np.arccos(np.clip(normal @ rot[k][:, 2], -1.0, 1.0))
    local = (corners - top) @ rot[k]
    return tilt, bool(np.all(np.abs(local[:, :2]) <= half[k, :2])), True


def call(corners, normal, arrays):
    out = statistics.sole_on_stone(
        np.float64(corners), np.float64(normal), *(np.asarray(a) for a in arrays)
    )
    return float(out[0]), bool(out[1]), bool(out[2])


@pytest.fixture
def tilted(x64):
    """One stone 0.4 x 0.3 m, rolled 8 deg, pitched -6 deg, yawed 12 deg, top 3 cm up."""
    rpy = np.radians([8.0, -6.0, 12.0])
    layout = terrain.make_layout([[0.5, 0.1, 0.03]], [[0.2, 0.15, 0.1]], [rpy], k_stones=3)
    return layout, stones(layout), rpy


@pytest.mark.slow
def test_a_sole_flat_on_a_tilted_stone_has_no_tilt_error_and_every_corner_on(tilted):
    layout, arrays, rpy = tilted
    corners, normal = sole(np.asarray(layout.top_center_m[0]), rpy)
    tilt, all_on, on = call(corners, normal, arrays)
    assert on and all_on and tilt == pytest.approx(0.0, abs=1e-7)


def test_the_tilt_error_is_the_angle_between_the_normals(tilted):
    layout, arrays, rpy = tilted
    rot = Rotation.from_euler("xyz", rpy) * Rotation.from_rotvec([0.0, 0.004, 0.0])
    corners, normal = sole(np.asarray(layout.top_center_m[0]), rot.as_euler("xyz"))
    tilt, _, on = call(corners, normal, arrays)
    assert on and tilt == pytest.approx(0.004, rel=1e-6)  # exact near 0 (atan2)
    level = sole(np.asarray(layout.top_center_m[0]), np.zeros(3))
    expected = np.arccos(Rotation.from_euler("xyz", rpy).as_matrix()[2, 2])
    assert call(*level, arrays)[0] == pytest.approx(expected, rel=1e-9)


def test_a_sole_over_the_edge_is_on_the_stone_but_not_with_every_corner(tilted):
    layout, arrays, rpy = tilted
    rot = Rotation.from_euler("xyz", rpy).as_matrix()
    # The sole centre 0.15 m along the stone's x from its top centre: 0.05 m inside the front
    # edge, the front corners 0.055 m beyond it.
    position = np.asarray(layout.top_center_m[0]) + 0.15 * rot[:, 0]
    tilt, all_on, on = call(*sole(position, rpy), arrays)
    assert on and not all_on and tilt == pytest.approx(0.0, abs=1e-7)


def test_a_sole_over_a_gap_is_on_no_stone(tilted):
    _, arrays, _ = tilted
    assert call(*sole(np.array([1.5, 0.0, 0.0]), np.zeros(3)), arrays) == (0.0, False, False)


def test_inactive_slots_never_hold_the_sole(tilted):
    layout, (center, rot, half, active), _ = tilted
    corners, normal = sole(np.array([0.0, 0.0, -0.2]), np.zeros(3))
    # Parked slots carry zero half sizes at the origin: the centre of a zero box, yet no stone.
    assert call(corners, normal, (center, rot, half, active))[2] is False


@pytest.mark.slow
def test_against_the_reference_on_random_fields(x64):
    rng = np.random.default_rng(0)
    seen = {"all_on": 0, "edge": 0, "gap": 0}
    for seed in range(40):
        layout = terrain.stone_field(0.1, seed, k_stones=12, n_rows=3)
        arrays = stones(layout)
        active = np.flatnonzero(layout.active)
        for _ in range(10):
            k = rng.choice(active)
            position = np.asarray(layout.top_center_m[k]) + np.r_[rng.normal(0, 0.15, 2), 0.0]
            rpy = rng.uniform(-0.2, 0.2, 3)
            corners, normal = sole(position, rpy)
            got = call(corners, normal, arrays)
            want = reference(corners, normal, *arrays)
            assert got[1:] == want[1:]
            assert got[0] == pytest.approx(want[0], abs=1e-6)
            seen["all_on"] += got[1]
            seen["edge"] += got[2] and not got[1]
            seen["gap"] += not got[2]
    assert min(seen.values()) >= 20  # every case drawn often enough to be checked
