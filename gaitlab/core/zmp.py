"""ZMP pattern with double support and the analytic ZMP of Kojio et al. Section III-A.

Time convention: the current time is t = 0. `time_to_land_s` is T_s, the time until the swing
foot lands (negative once it has landed, i.e. during double support), and `time_to_liftoff_s`
is T_d, the time until the current support foot lifts off (T_d >= T_s). Horizontal quantities
are arrays of shape (2,) or scalars and broadcast; units are metres and seconds.
"""

import jax.numpy as jnp

MIN_TIME_TO_LIFTOFF_S = 1e-6  # Eq. 10 is singular at T_d = 0; T_d is clamped to this


def reference_zmp(t_s, time_to_land_s, time_to_liftoff_s, zmp_cur_m, zmp_next_m):
    """Reference ZMP x_Z^ref(t), Eq. 9 with the double-support line of Eq. 3-4 [m].

    Constant at zmp_cur until T_s, then linear to zmp_next at T_d. A double support of zero
    length (T_d == T_s) steps from zmp_cur to zmp_next at T_s.
    """
    ds_s = time_to_liftoff_s - time_to_land_s
    frac = jnp.clip((t_s - time_to_land_s) / jnp.maximum(ds_s, 1e-9), 0.0, 1.0)
    frac = jnp.where(t_s > time_to_land_s, frac, 0.0)
    return zmp_cur_m + frac * (zmp_next_m - zmp_cur_m)


def _one_minus_exp_over(h):
    """(1 - e^{-h}) / h, finite and exact to float precision at h -> 0."""
    small = jnp.abs(h) < 1e-4
    h_safe = jnp.where(small, 1.0, h)
    return jnp.where(small, 1.0 - 0.5 * h, -jnp.expm1(-h_safe) / h_safe)


def analytic_zmp(
    cp_m, zmp_cur_m, zmp_next_m, landing_m, time_to_land_s, time_to_liftoff_s, omega_per_s
):
    """ZMP at t = 0 that sends the CP to the landing point at lift-off, Eq. 10-12 [m].

    Solves problem (5)-(7): the ZMP closest (in L2 over [0, T_d]) to the reference of Eq. 9 such
    that x_CP(T_d) = x_f. Both branches of Eq. 10 are one expression here: the single-support
    branch (T_s >= 0) has e^{-w T_s}, the double-support branch has e^{-w 0} = 1.
    The term a (e^{-w T_d} - e^{-w T_s}) of Eq. 10 is evaluated in a form that stays finite
    when the double support shrinks to zero (a -> infinity).

    Args:
      cp_m: (2,) measured capture point.
      zmp_cur_m, zmp_next_m: (2,) constant ZMP references of the current and next step (Eq. 4).
      landing_m: (2,) landing position x_f.
      time_to_land_s: T_s; time_to_liftoff_s: T_d (clamped to MIN_TIME_TO_LIFTOFF_S).
      omega_per_s: LIPM omega (Eq. 2).
    """
    w = omega_per_s
    t_d = jnp.maximum(time_to_liftoff_s, MIN_TIME_TO_LIFTOFF_S)
    t_s = jnp.minimum(time_to_land_s, t_d)
    t_s_pos = jnp.maximum(t_s, 0.0)
    ds_s = t_d - t_s
    step = zmp_next_m - zmp_cur_m
    # x_Z^ref(0): zmp_cur before landing, on the line of Eq. 3 after it.
    zmp_ref_now = zmp_cur_m + step * jnp.where(t_s < 0.0, -t_s / jnp.maximum(ds_s, 1e-9), 0.0)
    cp_rel = cp_m - zmp_ref_now  # Eq. 11
    landing_rel = landing_m - zmp_next_m  # Eq. 12
    e_d = jnp.exp(-w * t_d)
    denom = -jnp.expm1(-2.0 * w * t_d)  # 1 - e^{-2 w T_d} > 0
    # (2a/w)(e^{-w T_d} - e^{-w T_s+}) with a = step / ds, rewritten through (1-e^{-h})/h.
    h = w * (t_d - t_s_pos)
    span_ratio = jnp.where(ds_s > 1e-9, (t_d - t_s_pos) / jnp.maximum(ds_s, 1e-9), 1.0)
    slope_term = -2.0 * step * jnp.exp(-w * t_s_pos) * _one_minus_exp_over(h) * span_ratio
    return zmp_ref_now + (2.0 * (cp_rel - landing_rel * e_d) + slope_term) / denom
