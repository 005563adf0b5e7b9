"""Heightmap of a layout and the landing height and inclination, Kojio et al. Section VI.

The paper accumulates the terrain in a heightmap and, for the landing position chosen each
control cycle (Section V), takes "the average height and inclination around the horizontal
position" to set the landing foot's reference height and tilt. Here the heightmap is built
exactly from a layout's stones (`build_heightmap`), and `landing_surface` fits a plane by
weighted least squares to heightmap samples over the sole's footprint around the landing
point. Only samples whose four surrounding cells lie on a stone count, so a sole that overhangs
a stone's edge takes the stone's plane, not a slope into the pit.

All functions are JAX and act on one layout or one heightmap; vmap them over envs.
"""

import flax.struct
import jax
import jax.numpy as jnp

from gaitlab.core.paper import SOLE_X_M, SOLE_Y_M
from gaitlab.terrain import PIT_FLOOR_Z_M, Layout, rotation_matrix

LANDING_SAMPLES = (8, 6)  # sole samples along the foot's x and y
SLOPE_RIDGE = 1e-9  # relative ridge on the slopes: keeps the fit finite on a line of samples


@flax.struct.dataclass
class Heightmap:
    """Terrain heights on a regular grid.

    height_m (NX, NY): height of the top surface at the cell centres [m] (the pit floor where
      no stone is). on_stone (NX, NY): bool, the cell centre lies on a stone's top face.
    origin_m (2,): world x, y of cell [0, 0]'s centre [m]. cell_m (): cell size [m].
    """

    height_m: jax.Array
    on_stone: jax.Array
    origin_m: jax.Array
    cell_m: jax.Array


@flax.struct.dataclass
class LandingSurface:
    """The plane fitted under a sole at a landing point (Section VI).

    height_m (): plane height at the landing point [m]. roll_rad, pitch_rad (): sole tilt that
    lays the sole on the plane, in the frame yawed by the landing yaw, with
    R = Rz(yaw) Ry(pitch) Rx(roll). normal (3,): the plane's upward unit normal (world).
    support (): fraction of sole samples that lie on a stone (0: the sole is over a gap).
    """

    height_m: jax.Array
    roll_rad: jax.Array
    pitch_rad: jax.Array
    normal: jax.Array
    support: jax.Array


def surface_height(layout: Layout, xy_m):
    """Exact top-surface height under a point: (height_m (), on_stone ()); xy_m (2,) [m].

    The highest active stone whose top face contains the point, else the pit floor.
    """
    rot = rotation_matrix(jnp.asarray(layout.rpy_rad, jnp.float32), xp=jnp)  # (K, 3, 3)
    center = jnp.asarray(layout.top_center_m, jnp.float32)
    normal = rot[:, :, 2]
    d = xy_m - center[:, :2]
    z = center[:, 2] - (normal[:, 0] * d[:, 0] + normal[:, 1] * d[:, 1]) / normal[:, 2]
    point = jnp.concatenate([jnp.broadcast_to(xy_m, d.shape), z[:, None]], axis=1)
    local = jnp.einsum("kji,kj->ki", rot, point - center)
    half = jnp.asarray(layout.half_size_m, jnp.float32)
    inside = jnp.all(jnp.abs(local[:, :2]) <= half[:, :2], axis=1) & jnp.asarray(layout.active)
    height = jnp.max(jnp.where(inside, z, PIT_FLOOR_Z_M))
    return height, jnp.any(inside)


def build_heightmap(layout: Layout, origin_m, cell_m, shape: tuple[int, int]) -> Heightmap:
    """Heightmap of one layout on a grid of `shape` (static) cells of cell_m [m] whose first
    cell centre is at origin_m (2,) [m]."""
    origin = jnp.asarray(origin_m, jnp.float32)
    xs = origin[0] + cell_m * jnp.arange(shape[0])
    ys = origin[1] + cell_m * jnp.arange(shape[1])
    grid = jnp.stack(jnp.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
    height, on_stone = jax.vmap(surface_height, in_axes=(None, 0))(layout, grid)
    return Heightmap(
        height_m=height.reshape(shape),
        on_stone=on_stone.reshape(shape),
        origin_m=origin,
        cell_m=jnp.asarray(cell_m, jnp.float32),
    )


def sample(hm: Heightmap, xy_m):
    """Bilinear height at xy_m (2,) [m] and whether all four cells around it are on a stone.

    Points outside the grid take the nearest border cells.
    """
    nx, ny = hm.height_m.shape
    uv = (xy_m - hm.origin_m) / hm.cell_m
    i0 = jnp.clip(jnp.floor(uv).astype(jnp.int32), 0, jnp.array([nx - 2, ny - 2]))
    f = jnp.clip(uv - i0, 0.0, 1.0)
    h = jax.lax.dynamic_slice(hm.height_m, i0, (2, 2))
    s = jax.lax.dynamic_slice(hm.on_stone, i0, (2, 2))
    wx = jnp.stack([1 - f[0], f[0]])
    wy = jnp.stack([1 - f[1], f[1]])
    return wx @ h @ wy, jnp.all(s)


def landing_surface(
    hm: Heightmap,
    point_m,
    yaw_rad,
    samples: tuple[int, int] = LANDING_SAMPLES,
    sole_x_m=SOLE_X_M,
    sole_y_m=SOLE_Y_M,
) -> LandingSurface:
    """Plane fit z = a + b x + c y over the sole footprint at a landing point (Section VI).

    point_m (2,) [m]: the sole origin (ankle) landing point; yaw_rad () [rad]: landing yaw;
    sole_x_m, sole_y_m: the sole's extent in the foot frame [m]. x, y are foot-frame offsets
    from the landing point, so a is the height there and (b, c) the slopes along the foot.
    Samples on a stone have weight 1, others 0; with none on a stone all weigh 1.
    """
    sx = jnp.linspace(sole_x_m[0], sole_x_m[1], samples[0])
    sy = jnp.linspace(sole_y_m[0], sole_y_m[1], samples[1])
    local = jnp.stack(jnp.meshgrid(sx, sy, indexing="ij"), axis=-1).reshape(-1, 2)
    c, s = jnp.cos(yaw_rad), jnp.sin(yaw_rad)
    rot = jnp.stack([jnp.stack([c, -s]), jnp.stack([s, c])])
    world = local @ rot.T + point_m
    z, on = jax.vmap(sample, in_axes=(None, 0))(hm, world)
    w = jnp.where(jnp.any(on), on.astype(z.dtype), 1.0)
    a_mat = jnp.concatenate([jnp.ones_like(local[:, :1]), local], axis=1)  # (S, 3)
    normal_eq = a_mat.T @ (w[:, None] * a_mat)
    ridge = SLOPE_RIDGE * jnp.trace(normal_eq) * jnp.diag(jnp.array([0.0, 1.0, 1.0]))
    a, b, c_y = jnp.linalg.solve(normal_eq + ridge, a_mat.T @ (w * z))
    pitch = -jnp.arctan(b)
    roll = jnp.arctan2(c_y, jnp.sqrt(1.0 + b * b))
    n_local = jnp.stack([-b, -c_y, 1.0]) / jnp.sqrt(1.0 + b * b + c_y * c_y)
    normal = jnp.stack(
        [c * n_local[0] - s * n_local[1], s * n_local[0] + c * n_local[1], n_local[2]]
    )
    return LandingSurface(
        height_m=a,
        roll_rad=roll,
        pitch_rad=pitch,
        normal=normal,
        support=jnp.mean(on.astype(z.dtype)),
    )
