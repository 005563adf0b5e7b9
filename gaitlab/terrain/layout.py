"""Stepping-stone layouts as data, Kojio et al. Sections IV, VI-VII (Figs. 7, 9, 11, 12).

A `Layout` is a fixed pool of K box-shaped stones; slots beyond the stones in use are inactive.
Every layout is stones only: the paper's ditch (Fig. 7) is two large stones with the ditch
between them. Below all stones lies a pit floor at PIT_FLOOR_Z_M (`stones.py`), so a gap is a
place where a foot falls.

Stone i is a box with half sizes `half_size_m[i]` = (hx, hy, hz) in its own frame. Its top face
is centred at `top_center_m[i]` and its orientation is R = Rz(yaw) Ry(pitch) Rx(roll) with
`rpy_rad[i]` = (roll, pitch, yaw) (MuJoCo's extrinsic "XYZ" Euler sequence). Its *foothold* is
the top face projected on the horizontal plane (Section IV: "the 2D polygon obtained by
projecting the 3D steppable object upon a horizontal plane").

Gap width, the main sweep axis, is the horizontal distance along x (the walking direction)
between the footholds of consecutive stones; the generators place stones so that it is exactly
the requested `gap_width_m`. A tilted stone's side face leans out below its top edge by up to
2 hz sin(tilt); the gap is measured between footholds, not between those sides.

Everything here runs on the host in float64 numpy; `Layout` is a pytree, so layouts stack
into a batch (leading axis) for the MJX stone pool and the heightmap.
"""

import inspect
import math
from collections.abc import Mapping

import flax.struct
import numpy as np
import shapely

MAX_TILT_RAD = math.radians(45.0)  # |roll|, |pitch| above this make a stone a wall, not a foothold
PIT_FLOOR_Z_M = -1.0  # the floor under every gap, well below all stone tops
OVERLAP_TOL_M2 = 1e-9  # footholds may touch; overlapping more than this is an error

# The robot starts with both feet around the origin facing +x; EDGE_X_M is where the first
# gap begins. With the authors' 0.03 m shrink the last landing point before the gap is then
# 0.22 m ahead, the step the robot took for the first push in Fig. 7.
EDGE_X_M = 0.25


@flax.struct.dataclass
class Layout:
    """A pool of K stones (one layout; batch axes may precede K).

    top_center_m (..., K, 3): world position of each top face's centre [m].
    half_size_m (..., K, 3): box half sizes along the stone's own x, y, z [m]; 0 when inactive.
    rpy_rad (..., K, 3): roll, pitch, yaw [rad]; R = Rz(yaw) Ry(pitch) Rx(roll).
    active (..., K): bool; inactive slots are parked out of reach by the stone pool.
    """

    top_center_m: np.ndarray
    half_size_m: np.ndarray
    rpy_rad: np.ndarray
    active: np.ndarray

    @property
    def k_stones(self) -> int:
        return self.active.shape[-1]


def rotation_matrix(rpy_rad, xp=np):
    """R = Rz(yaw) Ry(pitch) Rx(roll) for rpy_rad (..., 3) -> (..., 3, 3); xp is np or jnp."""
    rpy = xp.asarray(rpy_rad)
    cr, sr = xp.cos(rpy[..., 0]), xp.sin(rpy[..., 0])
    cp, sp = xp.cos(rpy[..., 1]), xp.sin(rpy[..., 1])
    cy, sy = xp.cos(rpy[..., 2]), xp.sin(rpy[..., 2])
    rows = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    return xp.stack([xp.stack(r, axis=-1) for r in rows], axis=-2)


def footholds_m(layout: Layout) -> np.ndarray:
    """Top-face corners projected on the ground, (..., K, 4, 2) [m], counter-clockwise."""
    signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64)
    local = np.concatenate(
        [
            signs * np.asarray(layout.half_size_m)[..., None, :2],
            np.zeros(np.shape(layout.half_size_m)[:-1] + (4, 1)),
        ],
        axis=-1,
    )
    rot = rotation_matrix(np.asarray(layout.rpy_rad, dtype=np.float64))
    world = (
        np.einsum("...ij,...cj->...ci", rot, local) + np.asarray(layout.top_center_m)[..., None, :]
    )
    return world[..., :2]


def foothold_polygons(layout: Layout) -> list[shapely.Polygon]:
    """Shapely footholds of the active stones of one layout, in slot order."""
    corners = footholds_m(layout)
    return [shapely.Polygon(corners[i]) for i in np.flatnonzero(layout.active)]


def validate(layout: Layout) -> None:
    """Raise ValueError naming the field and stone when a single layout is malformed.

    Checks shapes, finite values, positive half sizes of active stones, tilts within
    MAX_TILT_RAD, and that no two footholds overlap (touching is allowed).
    """
    k = np.shape(layout.active)
    if len(k) != 1:
        raise ValueError(f"active: expected shape (K,) for one layout, got {k}")
    for name in ("top_center_m", "half_size_m", "rpy_rad"):
        value = np.asarray(getattr(layout, name))
        if value.shape != (k[0], 3):
            raise ValueError(f"{name}: expected shape ({k[0]}, 3), got {value.shape}")
        bad = np.flatnonzero(~np.all(np.isfinite(value), axis=-1))
        if bad.size:
            raise ValueError(f"{name}: stone {bad[0]} is not finite: {value[bad[0]].tolist()}")
    active = np.asarray(layout.active, dtype=bool)
    half = np.asarray(layout.half_size_m)
    bad = np.flatnonzero(active & np.any(half <= 0.0, axis=-1))
    if bad.size:
        raise ValueError(
            f"half_size_m: stone {bad[0]} has half sizes {half[bad[0]].tolist()}; all must be > 0"
        )
    tilt = np.abs(np.asarray(layout.rpy_rad)[:, :2])
    bad = np.flatnonzero(active & np.any(tilt > MAX_TILT_RAD, axis=-1))
    if bad.size:
        raise ValueError(
            f"rpy_rad: stone {bad[0]} has roll/pitch {tilt[bad[0]].tolist()} rad; "
            f"allowed |roll|, |pitch| <= {MAX_TILT_RAD:.4f} rad"
        )
    index = np.flatnonzero(active)
    corners = footholds_m(layout)[index]  # (n, 4, 2)
    lo, hi = corners.min(axis=1), corners.max(axis=1)
    # Only footholds whose bounding boxes overlap (not just touch) can share area.
    boxes_overlap = np.all((lo[:, None] < hi[None]) & (lo[None] < hi[:, None]), axis=-1)
    for i, j in zip(*np.nonzero(np.triu(boxes_overlap, 1))):
        a, b = index[i], index[j]
        overlap = shapely.Polygon(corners[i]).intersection(shapely.Polygon(corners[j])).area
        if overlap > OVERLAP_TOL_M2:
            raise ValueError(
                f"top_center_m/half_size_m: stones {a} and {b} overlap ({overlap:.3g} m^2 of "
                "their footholds)"
            )


def make_layout(top_center_m, half_size_m, rpy_rad=None, *, k_stones: int) -> Layout:
    """Validated layout of n <= k_stones stones padded to the pool size (host side).

    top_center_m, half_size_m, rpy_rad: (n, 3) [m], [m], [rad]; rpy_rad defaults to level.
    Raises ValueError if n > k_stones or the stones are malformed (see `validate`).
    """
    top = np.asarray(top_center_m, dtype=np.float64)
    half = np.asarray(half_size_m, dtype=np.float64)
    rpy = np.zeros_like(top) if rpy_rad is None else np.asarray(rpy_rad, dtype=np.float64)
    if k_stones < 1:
        raise ValueError(f"k_stones: must be >= 1, got {k_stones}")
    n = top.shape[0] if top.ndim else 0
    if n > k_stones:
        raise ValueError(f"k_stones: layout has {n} stones but the pool holds k_stones={k_stones}")

    def pad(x, name):
        if x.ndim != 2 or x.shape != (n, 3):
            raise ValueError(f"{name}: expected shape ({n}, 3), got {x.shape}")
        return np.concatenate([x, np.zeros((k_stones - n, 3))])

    layout = Layout(
        top_center_m=pad(top, "top_center_m"),
        half_size_m=pad(half, "half_size_m"),
        rpy_rad=pad(rpy, "rpy_rad"),
        active=np.arange(k_stones) < n,
    )
    validate(layout)
    return layout


def stack_layouts(layouts) -> Layout:
    """Stack layouts of one pool size along a new leading axis (for a batch of envs)."""
    layouts = list(layouts)
    sizes = {lay.k_stones for lay in layouts}
    if len(sizes) != 1:
        raise ValueError(f"layouts: all must have the same k_stones, got {sorted(sizes)}")
    return Layout(
        *(
            np.stack([getattr(lay, f) for lay in layouts])
            for f in ("top_center_m", "half_size_m", "rpy_rad", "active")
        )
    )


def _check_positive(**values):
    for name, value in values.items():
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name}: must be a finite number > 0, got {value}")


def _check_gap(gap_width_m):
    if not (np.isfinite(gap_width_m) and gap_width_m >= 0):
        raise ValueError(f"gap_width_m: must be a finite number >= 0, got {gap_width_m}")


def _start_platform(length_m, width_m, top_height_m, thickness_m):
    """Level stone under the robot's start pose, front edge at EDGE_X_M: (top, half)."""
    top = [EDGE_X_M - length_m / 2, 0.0, top_height_m]
    return top, [length_m / 2, width_m / 2, thickness_m / 2]


def ditch(
    gap_width_m=0.35,
    *,
    k_stones: int,
    near_length_m=1.5,
    far_length_m=1.5,
    width_m=1.5,
    top_height_m=0.0,
    thickness_m=0.4,
) -> Layout:
    """The paper's ditch (Fig. 7, 0.35 m wide): flat ground cut by a ditch of gap_width_m.

    Two level stones: the near ground ends at x = EDGE_X_M, the far ground starts at
    EDGE_X_M + gap_width_m [m].
    """
    _check_gap(gap_width_m)
    _check_positive(
        near_length_m=near_length_m,
        far_length_m=far_length_m,
        width_m=width_m,
        thickness_m=thickness_m,
    )
    near_top, near_half = _start_platform(near_length_m, width_m, top_height_m, thickness_m)
    far_top = [EDGE_X_M + gap_width_m + far_length_m / 2, 0.0, top_height_m]
    far_half = [far_length_m / 2, width_m / 2, thickness_m / 2]
    return make_layout([near_top, far_top], [near_half, far_half], k_stones=k_stones)


def stone_path(
    gap_width_m=0.2,
    *,
    k_stones: int,
    n_stones=6,
    stone_length_m=0.3,
    stone_width_m=0.3,
    lateral_stagger_m=0.2,
    start_length_m=0.8,
    start_width_m=0.8,
    top_height_m=0.0,
    thickness_m=0.4,
) -> Layout:
    """A regular stepping-stone path: a start platform, then n_stones equal level stones.

    Each stone starts gap_width_m [m] after the previous one ends (along x); stone centres
    alternate laterally at y = +-lateral_stagger_m / 2, left first.
    """
    _check_gap(gap_width_m)
    _check_positive(
        stone_length_m=stone_length_m,
        stone_width_m=stone_width_m,
        start_length_m=start_length_m,
        start_width_m=start_width_m,
        thickness_m=thickness_m,
    )
    if not (isinstance(n_stones, int) and n_stones >= 1):
        raise ValueError(f"n_stones: must be an integer >= 1, got {n_stones}")
    if not (np.isfinite(lateral_stagger_m) and lateral_stagger_m >= 0):
        raise ValueError(
            f"lateral_stagger_m: must be a finite number >= 0, got {lateral_stagger_m}"
        )
    top, half = _start_platform(start_length_m, start_width_m, top_height_m, thickness_m)
    tops, halves = [top], [half]
    for i in range(n_stones):
        x0 = EDGE_X_M + gap_width_m + i * (stone_length_m + gap_width_m)
        side = 1.0 if i % 2 == 0 else -1.0
        tops.append([x0 + stone_length_m / 2, side * lateral_stagger_m / 2, top_height_m])
        halves.append([stone_length_m / 2, stone_width_m / 2, thickness_m / 2])
    return make_layout(tops, halves, k_stones=k_stones)


def stone_field(
    gap_width_m=0.15,
    seed=0,
    *,
    k_stones: int,
    n_rows=4,
    stones_per_row=2,
    length_range_m=(0.25, 0.4),
    width_range_m=(0.25, 0.4),
    lateral_gap_range_m=(0.05, 0.2),
    lateral_jitter_m=0.1,
    height_range_m=(-0.05, 0.05),
    max_tilt_rad=math.radians(10.0),
    max_yaw_rad=math.radians(15.0),
    start_length_m=0.8,
    start_width_m=0.8,
    thickness_m=0.2,
) -> Layout:
    """A random stepping-stone field (Figs. 9, 11), reproducible from seed.

    Rows of stones_per_row stones follow a level start platform along x. Sizes, yaw, roll and
    pitch (|.| <= max_tilt_rad, as the +-10 deg blocks of Fig. 9), top heights, the lateral gaps
    within a row and the row's lateral offset (+-lateral_jitter_m) are drawn uniformly. Every
    stone of a row starts (its foothold's smallest x) gap_width_m after the row before ends
    (the largest x of its footholds), so the narrowest gap between consecutive rows is exactly
    gap_width_m and no gap along x is narrower.
    """
    _check_gap(gap_width_m)
    _check_positive(
        start_length_m=start_length_m, start_width_m=start_width_m, thickness_m=thickness_m
    )
    for name, value in (("n_rows", n_rows), ("stones_per_row", stones_per_row)):
        if not (isinstance(value, int) and value >= 1):
            raise ValueError(f"{name}: must be an integer >= 1, got {value}")
    for name, (lo, hi) in (
        ("length_range_m", length_range_m),
        ("width_range_m", width_range_m),
        ("lateral_gap_range_m", lateral_gap_range_m),
    ):
        if not (np.isfinite(lo) and np.isfinite(hi) and 0 <= lo <= hi and (hi > 0)):
            raise ValueError(f"{name}: need 0 <= low <= high, high > 0, got ({lo}, {hi})")
    if not (0 <= max_tilt_rad <= MAX_TILT_RAD):
        raise ValueError(f"max_tilt_rad: must be in [0, {MAX_TILT_RAD:.4f}], got {max_tilt_rad}")
    if not height_range_m[0] <= height_range_m[1]:
        raise ValueError(f"height_range_m: need low <= high, got {tuple(height_range_m)}")
    rng = np.random.default_rng(seed)
    top, half = _start_platform(start_length_m, start_width_m, 0.0, thickness_m)
    tops, halves, rpys = [top], [half], [[0.0, 0.0, 0.0]]
    row_start_x = EDGE_X_M + gap_width_m
    for _ in range(n_rows):
        n = stones_per_row
        half_xy = np.stack([rng.uniform(*length_range_m, n), rng.uniform(*width_range_m, n)], 1) / 2
        rpy = np.stack(
            [
                rng.uniform(-max_tilt_rad, max_tilt_rad, n),
                rng.uniform(-max_tilt_rad, max_tilt_rad, n),
                rng.uniform(-max_yaw_rad, max_yaw_rad, n),
            ],
            axis=1,
        )
        z = rng.uniform(*height_range_m, n)
        lateral_gaps = rng.uniform(*lateral_gap_range_m, n - 1)
        row_offset = rng.uniform(-lateral_jitter_m, lateral_jitter_m)
        row_half = np.concatenate([half_xy, np.full((n, 1), thickness_m / 2)], axis=1)
        # Footholds of the stones centred at the origin give each stone's extent in x and y.
        rel = footholds_m(Layout(np.zeros((n, 3)), row_half, rpy, np.ones(n, bool)))
        lo, hi = rel.min(axis=1), rel.max(axis=1)
        y_left = np.cumsum(np.concatenate([[0.0], (hi[:-1, 1] - lo[:-1, 1]) + lateral_gaps]))
        center_y = y_left - lo[:, 1]
        center_y += row_offset - (center_y[0] + lo[0, 1] + center_y[-1] + hi[-1, 1]) / 2
        center_x = row_start_x - lo[:, 0]
        tops += np.stack([center_x, center_y, z], axis=1).tolist()
        halves += row_half.tolist()
        rpys += rpy.tolist()
        row_start_x = float(np.max(center_x + hi[:, 0])) + gap_width_m
    return make_layout(tops, halves, rpys, k_stones=k_stones)


def merged_stones(
    gap_width_m=0.2,
    *,
    k_stones: int,
    n_blocks=4,
    block_length_m=0.39,
    block_width_m=0.19,
    joint_m=0.02,
    step_m=0.15,
    start_length_m=0.8,
    start_width_m=0.8,
    thickness_m=0.3,
) -> Layout:
    """Closely placed blocks (Fig. 12) whose footholds merge into one non-convex foothold.

    After the start platform and a gap of gap_width_m [m], n_blocks blocks (default: the
    0.39 x 0.19 m concrete blocks of the experiments) lie side by side across the path with
    joint_m between neighbours, each shifted step_m further along x than the one to its right:
    a staircase that morphological closing (regions.py) joins into one foothold.
    """
    _check_gap(gap_width_m)
    _check_positive(
        block_length_m=block_length_m,
        block_width_m=block_width_m,
        start_length_m=start_length_m,
        start_width_m=start_width_m,
        thickness_m=thickness_m,
    )
    if not (isinstance(n_blocks, int) and n_blocks >= 1):
        raise ValueError(f"n_blocks: must be an integer >= 1, got {n_blocks}")
    if not (np.isfinite(joint_m) and joint_m >= 0):
        raise ValueError(f"joint_m: must be a finite number >= 0, got {joint_m}")
    if not (np.isfinite(step_m) and step_m >= 0):
        raise ValueError(f"step_m: must be a finite number >= 0, got {step_m}")
    top, half = _start_platform(start_length_m, start_width_m, 0.0, thickness_m)
    tops, halves = [top], [half]
    pitch_y = block_width_m + joint_m
    for j in range(n_blocks):
        y = (j - (n_blocks - 1) / 2) * pitch_y
        x0 = EDGE_X_M + gap_width_m + j * step_m
        tops.append([x0 + block_length_m / 2, y, 0.0])
        halves.append([block_length_m / 2, block_width_m / 2, thickness_m / 2])
    return make_layout(tops, halves, k_stones=k_stones)


GENERATORS = {"ditch": ditch, "path": stone_path, "field": stone_field, "merged": merged_stones}


def from_config(config: Mapping, *, k_stones: int, seed: int = 0) -> Layout:
    """Layout from a table such as a sweep spec's: {"kind": "path", "gap_width_m": 0.2, ...}.

    "kind" is one of GENERATORS; the other keys are that generator's keyword arguments.
    Only the "field" kind uses seed. Raises ValueError listing the allowed kinds or keys.
    """
    config = dict(config)
    kind = config.pop("kind", None)
    if kind not in GENERATORS:
        raise ValueError(f"kind: must be one of {sorted(GENERATORS)}, got {kind!r}")
    gen = GENERATORS[kind]
    allowed = [p for p in inspect.signature(gen).parameters if p not in ("k_stones", "seed")]
    unknown = sorted(set(config) - set(allowed))
    if unknown:
        raise ValueError(f"{kind}: unknown keys {unknown}; allowed: {allowed}")
    if kind == "field":
        config["seed"] = seed
    return gen(**config, k_stones=k_stones)
