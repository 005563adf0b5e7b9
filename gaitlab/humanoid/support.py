"""The support polygons the controller projects the ZMP onto (paper Sec. III-B): the stance
foot's safe sole in single support, the hull of both safe soles in double support, and the
steppable regions within the support foot's reach (Fig. 4)."""

from __future__ import annotations

import jax.numpy as jnp

from gaitlab.core import batch_cond, paper, polygon
from gaitlab.humanoid import gait
from gaitlab.humanoid.footholds import Footholds
from gaitlab.humanoid.params import ControllerParams
from gaitlab.terrain import regions

SUPPORT_N_MAX = 8  # vertices of the support polygon (hull of two rectangles)
# JAXON's safe sole (Sec. "Numbers"): +-0.075 x +-0.055 m around the sole centre. The desired
# ZMP is projected onto it rather than onto the full sole, to keep a margin for tracking errors.
SAFE_SOLE_HALF_M = paper.SAFE_SOLE_HALF_M


def sole_polygon(ankle_pos_m: jnp.ndarray, half_m=SAFE_SOLE_HALF_M) -> jnp.ndarray:
    """(4, 2) CCW corners of a rectangle around the sole centre of a foot facing +x [m]."""
    c = gait.sole_center(ankle_pos_m)
    hx, hy = half_m
    return c + jnp.asarray([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]], ankle_pos_m.dtype)


def support_polygon(g: gait.GaitState) -> polygon.Polygon:
    """Support polygon for the ZMP projection: the stance safe sole in single support, the
    hull of both safe soles otherwise (skipped in single support, under vmap when no env of the
    batch is in double support: batch_cond)."""
    return batch_cond.when(g.phase != gait.PHASE_SINGLE, _double_support_hull, stance_polygon(g), g)


def _double_support_hull(g: gait.GaitState) -> polygon.Polygon:
    return polygon.hull_of_translates(
        sole_polygon(g.foot_pos_m[0]), sole_polygon(g.foot_pos_m[1]), SUPPORT_N_MAX
    )


def stance_polygon(g: gait.GaitState) -> polygon.Polygon:
    """The stance foot's safe sole as a Polygon padded to SUPPORT_N_MAX vertices."""
    sole = sole_polygon(g.foot_pos_m[g.stance_side])
    return polygon.Polygon(
        vertices_m=jnp.concatenate([sole, jnp.repeat(sole[-1:], SUPPORT_N_MAX - 4, axis=0)]),
        count=jnp.int32(4),
    )


def reachable_regions(g: gait.GaitState, footholds: Footholds, params: ControllerParams):
    """Steppable regions = regions within the reachable rectangle of g's support foot (Fig. 4)."""
    stance = g.foot_pos_m[g.stance_side]
    return regions.reachable_regions(
        footholds.regions, gait.sole_center(stance), 0.0, gait.swing_side(g) == 0, params.reach
    )
