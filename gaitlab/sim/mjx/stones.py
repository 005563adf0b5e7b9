"""The MJX stone pool: a robot, a pit floor and K box stones whose poses change per env.

A scene holds a fixed pool of K box geoms named stone_0 ... stone_{K-1} in the world body and
a pit floor plane at PIT_FLOOR_Z_M, well below every stone top, so a foot that misses the
stones falls and is detectable. `randomize` turns a batch of layouts into a batched
`mjx.Model` (fields geom_pos, geom_quat, geom_size and the derived geom_rbound, geom_aabb set
per env), in the style of MuJoCo Playground's randomize.py; the compiled model, and hence the
jit of a rollout, is the same for every layout with the same K. Unused stones are parked below
the pit floor.

Collisions: only the robot's foot geoms collide, and only with the stones and the floor
(contype/conaffinity bits, the convention of the humanoid's MJCF), so MJX's static pair list
holds n_foot_geoms x (K + 1) pairs and nothing else.
"""

import os
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from gaitlab.terrain import PIT_FLOOR_Z_M, Layout, rotation_matrix

FOOT_CONTYPE, FOOT_CONAFFINITY = 1, 0
TERRAIN_CONTYPE, TERRAIN_CONAFFINITY = 0, 1
STONE_PREFIX = "stone_"
FLOOR_NAME = "pit_floor"
PARK_Z_M = PIT_FLOOR_Z_M - 10.0  # parked stones sit this low, far below the pit floor
PARK_HALF_SIZE_M = 0.05  # and are this small
STONE_FRICTION = (1.0, 0.005, 0.0001)
STONE_RGBA = (0.55, 0.55, 0.52, 1.0)
FLOOR_RGBA = (0.25, 0.2, 0.18, 1.0)


def quat_from_rpy(rpy_rad) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of R = Rz(yaw) Ry(pitch) Rx(roll); (..., 3) -> (..., 4)."""
    half = 0.5 * np.asarray(rpy_rad, dtype=np.float64)
    cr, sr = np.cos(half[..., 0]), np.sin(half[..., 0])
    cp, sp = np.cos(half[..., 1]), np.sin(half[..., 1])
    cy, sy = np.cos(half[..., 2]), np.sin(half[..., 2])
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=-1,
    )


def stone_geom_fields(layout: Layout) -> dict[str, np.ndarray]:
    """MuJoCo geom fields of the K stones of a layout (batch axes allowed in front).

    Returns geom_pos (..., K, 3) box centres [m], geom_quat (..., K, 4), geom_size
    (..., K, 3) half sizes [m], geom_rbound (..., K) bounding-sphere radii [m] and geom_aabb
    (..., K, 6) local bounding boxes (centre, half size), as MuJoCo's compiler sets them for a
    box. Inactive stones are parked at PARK_Z_M with half size PARK_HALF_SIZE_M.
    """
    active = np.asarray(layout.active, dtype=bool)[..., None]
    half = np.asarray(layout.half_size_m, dtype=np.float64)
    rot = rotation_matrix(np.asarray(layout.rpy_rad, dtype=np.float64))
    pos = np.asarray(layout.top_center_m, dtype=np.float64) - rot[..., :, 2] * half[..., 2:3]
    size = np.where(active, half, PARK_HALF_SIZE_M)
    pos = np.where(active, pos, np.array([0.0, 0.0, PARK_Z_M]))
    quat = np.where(active, quat_from_rpy(layout.rpy_rad), np.array([1.0, 0.0, 0.0, 0.0]))
    return {
        "geom_pos": pos,
        "geom_quat": quat,
        "geom_size": size,
        "geom_rbound": np.linalg.norm(size, axis=-1),
        "geom_aabb": np.concatenate([np.zeros_like(size), size], axis=-1),
    }


def _set_bits(geom, contype, conaffinity):
    geom.contype, geom.conaffinity = contype, conaffinity


def scene_spec(
    robot: str | os.PathLike | mujoco.MjSpec,
    *,
    k_stones: int,
    foot_geoms: Sequence[str],
    layout: Layout | None = None,
    friction=STONE_FRICTION,
    max_contact_points: int = -1,
    max_geom_pairs: int = -1,
) -> mujoco.MjSpec:
    """The robot (an MJCF path or an MjSpec, which is copied) with the pit floor and K stones.

    foot_geoms get contype FOOT_CONTYPE / conaffinity FOOT_CONAFFINITY; every other robot
    geom gets 0 / 0 and collides with nothing. With a layout (K stones) the stones are
    compiled in place; without one they are parked, ready for `randomize`.
    max_contact_points, max_geom_pairs (-1: no cap): MJX's contact caps (custom numerics of
    the same names): per condim group, MJX keeps the max_contact_points deepest contacts and
    runs each collision function on the max_geom_pairs pairs nearest by bounding sphere, so
    the constraint solver sees max_contact_points contacts instead of one per pair. Raises
    ValueError for an unknown foot geom, a layout of another K, or a robot that already has
    stone names.
    """
    spec = (
        robot.copy()
        if isinstance(robot, mujoco.MjSpec)
        else mujoco.MjSpec.from_file(os.fspath(robot))
    )
    if k_stones < 1:
        raise ValueError(f"k_stones: must be >= 1, got {k_stones}")
    if layout is not None and layout.k_stones != k_stones:
        raise ValueError(
            f"layout: has {layout.k_stones} stone slots, the pool has k_stones={k_stones}"
        )
    names = {g.name for g in spec.geoms}
    missing = sorted(set(foot_geoms) - names)
    if missing:
        raise ValueError(f"foot_geoms: {missing} not among the robot's geoms")
    clash = sorted(n for n in names if n == FLOOR_NAME or n.startswith(STONE_PREFIX))
    if clash:
        raise ValueError(f"robot: geom names {clash} clash with the stone pool's names")
    for name, cap in (
        ("max_contact_points", max_contact_points),
        ("max_geom_pairs", max_geom_pairs),
    ):
        if not (isinstance(cap, int) and (cap == -1 or cap >= 1)):
            raise ValueError(f"{name}: must be -1 (no cap) or an integer >= 1, got {cap!r}")
        if cap > 0:
            spec.add_numeric(name=name, data=[float(cap)])
    for geom in spec.geoms:
        if geom.name in foot_geoms:
            _set_bits(geom, FOOT_CONTYPE, FOOT_CONAFFINITY)
        else:
            _set_bits(geom, 0, 0)
    floor = spec.worldbody.add_geom(
        name=FLOOR_NAME,
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        pos=[0.0, 0.0, PIT_FLOOR_Z_M],
        size=[0.0, 0.0, 0.05],
        friction=friction,
        rgba=FLOOR_RGBA,
    )
    _set_bits(floor, TERRAIN_CONTYPE, TERRAIN_CONAFFINITY)
    parked = Layout(
        np.zeros((k_stones, 3)),
        np.zeros((k_stones, 3)),
        np.zeros((k_stones, 3)),
        np.zeros(k_stones, bool),
    )
    fields = stone_geom_fields(layout if layout is not None else parked)
    for i in range(k_stones):
        stone = spec.worldbody.add_geom(
            name=f"{STONE_PREFIX}{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=fields["geom_pos"][i],
            quat=fields["geom_quat"][i],
            size=fields["geom_size"][i],
            friction=friction,
            rgba=STONE_RGBA,
        )
        _set_bits(stone, TERRAIN_CONTYPE, TERRAIN_CONAFFINITY)
    return spec


def _geom_names(model: mujoco.MjModel | mjx.Model) -> list[str]:
    names = model.names
    return [names[a : names.index(b"\0", a)].decode() for a in np.asarray(model.name_geomadr)]


def stone_ids(model: mujoco.MjModel | mjx.Model) -> np.ndarray:
    """Geom ids of the pool's stones stone_0 ... stone_{K-1}, (K,) int32."""
    table = {n: i for i, n in enumerate(_geom_names(model)) if n.startswith(STONE_PREFIX)}
    try:
        return np.array([table[f"{STONE_PREFIX}{i}"] for i in range(len(table))], np.int32)
    except KeyError as err:
        raise ValueError(f"model: stone geoms are not numbered 0..{len(table) - 1}") from err


def randomize(model: mjx.Model, layouts: Layout) -> tuple[mjx.Model, mjx.Model]:
    """A batched model with one layout per env: (model, layouts) -> (batched_model, in_axes).

    layouts: a Layout with a leading batch axis B (terrain.stack_layouts) and K equal to the
    scene's pool. geom_pos, geom_quat, geom_size, geom_rbound and geom_aabb get the batch axis
    (in_axes 0); every other field is shared (None). Use with
    jax.vmap(f, in_axes=(in_axes, ...)).
    """
    if np.ndim(layouts.active) != 2:
        raise ValueError(
            f"layouts: expected a batch (B, K), got active of shape {np.shape(layouts.active)}"
        )
    batch, k = np.shape(layouts.active)
    ids = stone_ids(model)
    if len(ids) != k:
        raise ValueError(f"layouts: have {k} stone slots, the model's pool has {len(ids)}")
    fields = stone_geom_fields(layouts)
    updates = {}
    for name, value in fields.items():
        base = getattr(model, name)
        full = jnp.broadcast_to(base, (batch,) + base.shape)
        updates[name] = full.at[:, ids].set(jnp.asarray(value, base.dtype))
    in_axes = jax.tree_util.tree_map(lambda _: None, model)
    in_axes = in_axes.tree_replace({name: 0 for name in updates})
    return model.tree_replace(updates), in_axes
