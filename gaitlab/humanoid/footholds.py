"""Where the robot may step (Footholds: the steppable regions with their surface planes) and
the pose a step into a region lands in (paper Sec. VI)."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from flax import struct

from gaitlab.core import polygon
from gaitlab.humanoid import gait, robot


@struct.dataclass
class Footholds:
    """Where the robot may step (world frame).

    regions: Polygon set, vertices (M, N, 2) [m], count (M,) (0 = unused slot).
    top_z_m: (M,) height of each region's surface under its centroid [m].
    normal: (M, 3) upward unit normal of each region's surface; with top_z_m it gives the
      plane a step into the region lands on (height and tilt, Sec. VI).
    """

    regions: polygon.Polygon
    top_z_m: jnp.ndarray
    normal: jnp.ndarray

    @classmethod
    def flat(
        cls, half_extent_m: float = 50.0, m_max: int = 1, n_max: int = 8, dtype=np.float32
    ) -> Footholds:
        """One square region around the origin at height 0 (a flat floor), in a set of m_max
        regions (the rest unused, level at 0: a scene's region set size)."""
        sq = polygon.rectangle(
            -half_extent_m, half_extent_m, -half_extent_m, half_extent_m, n_max=n_max, dtype=dtype
        )
        regions = polygon.stack([sq], m_max=m_max, n_max=n_max, dtype=dtype)
        return cls(
            regions=regions,
            top_z_m=jnp.zeros((m_max,), dtype),
            normal=jnp.tile(jnp.asarray([[0.0, 0.0, 1.0]], dtype), (m_max, 1)),
        )


def landing_pose(footholds: Footholds, region, sole_xy_m: jnp.ndarray):
    """Ankle landing point (3,) [m] and foot tilt (2,) [rad] of a sole centred above sole_xy_m
    (2,) [m] on a region's plane (Sec. VI): the sole centre on the plane, the sole normal along
    the plane's, zero yaw, the ankle robot.ANKLE_HEIGHT_M along that normal above the sole.

    Level regions (normal (0, 0, 1)) give exactly the ankle above the point at top_z_m + height.
    """
    dtype = sole_xy_m.dtype
    n = footholds.normal[region]
    vertices = footholds.regions.vertices_m[region]
    count = footholds.regions.count[region]
    valid = (jnp.arange(vertices.shape[0]) < count)[:, None]
    centroid = jnp.sum(jnp.where(valid, vertices, 0.0), axis=0) / jnp.maximum(count, 1)
    d = sole_xy_m - centroid
    sole_z = footholds.top_z_m[region] - (n[0] * d[0] + n[1] * d[1]) / n[2]
    tilt = gait.tilt_from_normal(n)
    sole_in_foot = jnp.asarray(
        [robot.SOLE_CENTER_M[0], robot.SOLE_CENTER_M[1], -robot.ANKLE_HEIGHT_M], dtype
    )
    ankle = jnp.concatenate([sole_xy_m, sole_z[None]]) - gait.foot_rotation(tilt) @ sole_in_foot
    return ankle, tilt
