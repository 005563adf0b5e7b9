"""The lift-off hold: a double support is extended while the measured CP has not reached the
next support foot, so that the ZMP pattern's assumption of Eq. 7 holds at lift-off."""

from __future__ import annotations

import jax.numpy as jnp

from gaitlab.core import batch_cond, polygon
from gaitlab.humanoid import gait
from gaitlab.humanoid.params import ControllerParams
from gaitlab.humanoid.support import SAFE_SOLE_HALF_M, support_polygon


def hold_liftoff(
    g: gait.GaitState, cp_m: jnp.ndarray, params: ControllerParams, dt_s: float
) -> gait.GaitState:
    """Delay the support foot's lift-off while the CP has not yet reached the next support foot.

    The ZMP pattern (Eq. 3-12) and the step decision (Sec. V) both assume that at T_d, the
    lift-off of the current support foot, the CP is at x_f, the next support foot's ZMP point
    (Eq. 7). After a long step the real robot can lag: across a ditch the CP was still 0.1 m
    behind the new support foot's safe sole when the rear foot lifted, so no landing point on
    the far side could capture it (Sec. V's regions and torque at its clamp) and it tipped
    backwards. In double support with a lift-off due, if the measured CP lies inside the
    double-support polygon (so the ZMP can still move it forward, Eq. 13) but behind the back
    edge of the next support foot's safe sole, the double support is extended by one tick, at
    most to double_support_s + liftoff_hold_max_s (0 disables the hold, the default). The
    first lift-off (after the initial weight shift) is not held.
    """
    nxt = gait.sole_center(g.foot_pos_m[g.stance_side])
    behind = cp_m[0] < nxt[0] - SAFE_SOLE_HALF_M[0]
    due = (g.phase == gait.PHASE_DOUBLE) & (g.phase_time_s + dt_s >= g.phase_duration_s)
    room = g.phase_duration_s < params.gait.double_support_s + params.liftoff_hold_max_s
    candidate = due & behind & room & (g.steps_done > 0)
    # The support polygon (a convex hull) only when it can matter (under vmap: for some env).
    inside = batch_cond.when(
        candidate,
        lambda g, cp: polygon.contains(support_polygon(g), cp),
        jnp.asarray(False),
        g,
        cp_m,
    )
    hold = candidate & inside
    # advance() lifts off once phase_time + dt >= duration; two ticks ahead keeps the phase.
    return g.replace(
        phase_duration_s=jnp.where(hold, g.phase_time_s + 2 * dt_s, g.phase_duration_s)
    )
