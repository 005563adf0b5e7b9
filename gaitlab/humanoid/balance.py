"""A standing robot's step trigger (the paper's push recovery on stepping stones, Sec. VII-C):
it starts stepping in place when the measured CP leaves the support polygon shrunk by
TRIGGER_MARGIN_M, and takes a closing step once, in double support, the CP is back
RECOVERED_MARGIN_M inside it and the COM is slower than RECOVERED_SPEED_MPS."""

import jax.numpy as jnp

from gaitlab.core import polygon
from gaitlab.humanoid import controller, gait
from gaitlab.humanoid.support import support_polygon

TRIGGER_MARGIN_M = 0.01  # a standing robot starts stepping when its CP is this near the edge
RECOVERED_MARGIN_M = 0.03  # ... and stops when the CP is this deep inside the support polygon


RECOVERED_SPEED_MPS = 0.15  # ... and the horizontal COM speed is below this
_ENDLESS_STEPS = 1_000_000


def balance_command(command: gait.Command, st: controller.ControllerState, cp_m, com_vel_mps):
    """A standing robot's command this tick: open-ended stepping in place once the CP nears the
    support polygon's edge, a closing step once balance has returned (module docstring)."""
    g = st.gait
    support = support_polygon(g)
    idle = g.phase == gait.PHASE_STAND
    start = idle & ~polygon.contains(polygon.shrink(support, TRIGGER_MARGIN_M), cp_m)
    calm = polygon.contains(polygon.shrink(support, RECOVERED_MARGIN_M), cp_m) & (
        jnp.sum(com_vel_mps[:2] ** 2) < RECOVERED_SPEED_MPS**2
    )
    stop = (g.phase == gait.PHASE_DOUBLE) & calm & (command.num_steps > g.steps_done + 1)
    num = jnp.where(
        start, g.steps_done + _ENDLESS_STEPS, jnp.where(stop, g.steps_done + 1, command.num_steps)
    )
    return command.replace(num_steps=num.astype(jnp.int32))
