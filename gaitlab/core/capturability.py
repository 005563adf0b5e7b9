"""One-step capturability of a push at standstill in front of a ditch, in closed form.

Setting (the `lipm` backend with max_steps = 1): a linear inverted pendulum stands on one foot
whose sole spans [-h, h] around the foot point (sagittal axis); an impulse J at t = 0 moves the
capture point from the foot point to xi_0 = J / (M omega) (Eq. 8, dv = J / M). The robot may take
one step, no sooner than T_min after the push, to a landing point x_f no farther than L, the
farthest point of the steppable regions within reach; there is no flywheel.

While the foot is down the ZMP x_Z lies in [-h, h], and Eq. 14 gives the CP at the step,
xi(T) = e^{w T} (xi_0 - x_Z) + x_Z, which for xi_0 > h grows with T and is least for x_Z = h.
After the step the robot is captured iff the CP lies in the new sole, xi(T) <= x_f + h. So the
push is one-step capturable iff  e^{w T_min} (xi_0 - h) + h <= L + h, i.e.

    J <= J* = M w (h + L e^{-w T_min}).

With a fixed step time T (no step-time change) T_min becomes T. The ditch enters through L: the
far side counts only if it lies within reach, else L is the last point before the ditch.
"""

import numpy as np


def farthest_landing_m(gap_width_m, edge_x_m, shrink_m, reach_x_m):
    """L: the farthest steppable landing point within reach, in front of a ditch [m].

    The near ground's region ends at edge_x_m - shrink_m; the far ground's starts at
    edge_x_m + gap_width_m + shrink_m; both are cut by the reach reach_x_m, so L <= reach_x_m.
    """
    gap = np.asarray(gap_width_m, dtype=np.float64)
    far_start = edge_x_m + gap + shrink_m
    return np.where(far_start <= reach_x_m, reach_x_m, np.minimum(edge_x_m - shrink_m, reach_x_m))


def max_impulse_ns(mass_kg, omega_per_s, sole_half_m, landing_max_m, step_time_s):
    """J*: the largest push impulse one step can recover (module docstring) [N s]."""
    return (
        mass_kg * omega_per_s * (sole_half_m + landing_max_m * np.exp(-omega_per_s * step_time_s))
    )
