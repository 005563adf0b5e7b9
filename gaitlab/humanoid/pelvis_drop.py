"""The reach-aware pelvis height: in double support the commanded pelvis (and with it the COM
height of Eq. 2) is lowered so that the rear leg keeps the ground within reach."""

from __future__ import annotations

import jax.numpy as jnp

from gaitlab.core import lipm
from gaitlab.humanoid import gait, robot
from gaitlab.humanoid.params import ControllerParams


def commanded_omega(drop_m, params: ControllerParams):
    """LIPM omega of Eq. 2, omega = sqrt(g / z), for the COM height commanded with a pelvis
    lowered by drop_m (pelvis_drop): z = com_height_m - drop_m. The pelvis carries the trunk,
    most of the mass, so the COM is taken to go down with it (as push.Scenario's crouch_m
    does)."""
    return lipm.omega(params.com_height_m - drop_m)


def pelvis_drop(
    pelvis_xy_m: jnp.ndarray,
    pelvis_z_m: jnp.ndarray,
    g: gait.GaitState,
    drop_prev_m: jnp.ndarray,
    params: ControllerParams,
    dt_s: float,
) -> jnp.ndarray:
    """How far to lower the commanded pelvis below pelvis_z_m [m] (0 when disabled).

    With the pelvis at a fixed height, a leg reaches a foot on the ground at most
    sqrt((thigh + shank)^2 - h^2) away horizontally from its hip (0.38 m at h = 0.75 m): after
    a long step the rear leg loses the ground as the COM moves over the front foot, its load
    goes to 0, the ZMP stays on the front heel and the CP stops short of where the lift-off
    hold (Eq. 7) waits for it. In double support the rear foot (the next to lift off, whose
    load lets the ZMP move the CP forward, Eq. 13) is kept within thigh + shank -
    params.pelvis_reach_margin_m of its hip (the hip of an upright pelvis, as the stance legs'
    IK takes it) by lowering the pelvis, at most params.pelvis_drop_max_m. The lowering moves
    towards what is needed at params.pelvis_drop_rate_mps, down and back up: applied at once
    it brought the rear leg back onto the ground within 40 ms (1.85 kN, the ZMP thrown onto the
    rear foot and the CP past the next landing), and the front (landing) leg, stretched at a
    long step's touch-down, is left as it is for the same reason.
    """
    dtype = pelvis_xy_m.dtype
    hip = jnp.asarray(robot.HIP_OFFSET_M, dtype)
    reach = robot.THIGH_LENGTH_M + robot.SHANK_LENGTH_M - params.pelvis_reach_margin_m
    rear = (g.phase == gait.PHASE_DOUBLE) & (jnp.arange(2) == gait.swing_side(g))
    dh = jnp.linalg.norm(pelvis_xy_m[None] + hip[:, :2] - g.foot_pos_m[:, :2], axis=1)
    z_max = g.foot_pos_m[:, 2] + jnp.sqrt(jnp.maximum(reach**2 - dh**2, 0.0)) - hip[:, 2]
    need = jnp.max(jnp.where(rear, jnp.maximum(pelvis_z_m - z_max, 0.0), 0.0))
    need = jnp.minimum(need, params.pelvis_drop_max_m)
    step = params.pelvis_drop_rate_mps * dt_s
    drop = drop_prev_m + jnp.clip(need - drop_prev_m, -step, step)
    return jnp.where(params.pelvis_reach_margin_m > 0, drop, 0.0).astype(dtype)
