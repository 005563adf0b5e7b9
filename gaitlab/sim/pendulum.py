"""The `lipm` simulation backend: an ideal linear inverted pendulum with a flywheel, stepping
with the paper's footstep decision (a pure, vmappable rollout; upper bound of the humanoid)."""

import dataclasses
import functools

import flax.struct
import jax
import jax.numpy as jnp
import numpy as np

from gaitlab.core import footstep, lipm, paper, polygon, zmp
from gaitlab.humanoid import robot
from gaitlab.sim import outcomes
from gaitlab.terrain import regions

SOLE_HALF_M = robot.SOLE_HALF_M
MAX_LANDINGS = 8  # landings recorded per rollout (positions); counts cover all of them


@dataclasses.dataclass(frozen=True)
class LipmConfig:
    """Static parameters of the pendulum rollouts (host side, validated).

    com_height_m: pendulum height (Eq. 2). mass_kg: M (JAXON 127 kg).
    dt_s: control and integration period (500 Hz as on the paper's robot). episode_s: length.
    step_time_s: nominal step time (paper 0.7 s cycle); min/max_step_time_s: its limits
    (authors' code 0.5 / 2.0 s); min_remaining_s: below this remaining time a step decision is
    frozen (0.2 s). foot_spacing_m: lateral distance of the feet when stepping in place.
    step_length_m: nominal forward step (0: in place). flywheel_*: the COG-torque actuator.
    tip_cp_distance_m: a CP this far from the support foot is a fall (TIPPED).
    capture_cp_distance_m: at the end the CP must be this close to the support foot.
    velocity_noise_mps: std of the initial COM velocity, drawn from the rollout's key.
    max_steps: after this many landings the robot stops stepping and stands on its last foot,
      the ZMP at the CP's projection onto the sole (0: never stops; 1: one-step capturability).
    """

    com_height_m: float = 1.0
    mass_kg: float = paper.JAXON_MASS_KG
    dt_s: float = 0.002
    episode_s: float = 3.0
    step_time_s: float = 0.7
    min_step_time_s: float = 0.5
    max_step_time_s: float = 2.0
    min_remaining_s: float = 0.2
    foot_spacing_m: float = robot.NOMINAL_FOOT_SPACING_M
    step_length_m: float = 0.0
    torque_max_nm: float = paper.TORQUE_MAX_NM
    flywheel_inertia_kgm2: float = 15.0
    flywheel_angle_max_rad: float = 0.6
    ccr_radius_m: float = 0.055
    tip_cp_distance_m: float = 1.0
    capture_cp_distance_m: float = 0.35
    velocity_noise_mps: float = 0.03
    max_steps: int = 0
    reach: regions.ReachableRect = regions.ReachableRect(x_max_m=0.7)
    m_max: int = 8
    n_max: int = 8

    def __post_init__(self):
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not np.isfinite(v):
                raise ValueError(f"{f.name}: must be finite, got {v}")
        positive = (
            "com_height_m",
            "mass_kg",
            "dt_s",
            "episode_s",
            "step_time_s",
            "min_step_time_s",
            "max_step_time_s",
            "torque_max_nm",
            "flywheel_inertia_kgm2",
            "flywheel_angle_max_rad",
            "ccr_radius_m",
            "tip_cp_distance_m",
            "capture_cp_distance_m",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)}")
        for name in ("min_remaining_s", "foot_spacing_m", "velocity_noise_mps"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name}: must be >= 0, got {getattr(self, name)}")
        if not self.min_step_time_s <= self.step_time_s <= self.max_step_time_s:
            raise ValueError(
                f"step_time_s: must lie in [min_step_time_s, max_step_time_s] = "
                f"[{self.min_step_time_s}, {self.max_step_time_s}], got "
                f"{self.step_time_s}"
            )
        if self.max_steps < 0:
            raise ValueError(f"max_steps: must be >= 0, got {self.max_steps}")
        if self.m_max < 1 or self.n_max < 3:
            raise ValueError(f"m_max, n_max: need >= 1 and >= 3, got {self.m_max}, {self.n_max}")

    @property
    def n_ticks(self) -> int:
        return int(round(self.episode_s / self.dt_s))


@flax.struct.dataclass
class LipmInputs:
    """Per-rollout inputs (world frame).

    regions: steppable regions, Polygon (M, N, 2). strategy: () int32 (footstep.Strategy).
    push_force_n (), push_duration_s (), push_direction_rad () (0 = forward, +x),
    push_onset_s (), key: a PRNG key for the initial perturbation.
    """

    regions: polygon.Polygon
    strategy: jax.Array
    push_force_n: jax.Array
    push_duration_s: jax.Array
    push_direction_rad: jax.Array
    push_onset_s: jax.Array
    key: jax.Array


@flax.struct.dataclass
class _State:
    com_m: jax.Array  # (2,)
    vel_mps: jax.Array  # (2,)
    support_m: jax.Array  # (2,) sole centre of the support foot
    swing_left: jax.Array  # () bool, the swing foot is the left one
    phase_s: jax.Array  # time since the last support exchange
    nominal_m: jax.Array  # (2,) nominal landing point of the current step
    landing_m: jax.Array  # (2,) decided landing point of the current step
    liftoff_s: jax.Array  # () decided phase time of the support exchange
    cog_torque_nm: jax.Array  # (2,) decided COG torque
    responded: jax.Array  # () bool, this step was decided after the push onset
    flywheel_rad: jax.Array  # (2,) flywheel angles about x and y
    flywheel_momentum: jax.Array  # (2,) its angular momentum [kg m^2/s]
    outcome: jax.Array
    failure_time_s: jax.Array
    # statistics
    landings: jax.Array  # () int32
    landings_before_push: jax.Array
    landings_in_region: jax.Array
    landing_xy_m: jax.Array  # (MAX_LANDINGS, 2) landings of steps decided after the push
    landing_time_s: jax.Array  # (MAX_LANDINGS,)
    modified_steps: jax.Array  # landings after the push away from the nominal point
    max_step_time_change_s: jax.Array
    max_torque_nm: jax.Array
    torque_integral_nms: jax.Array
    max_landing_cp_error_m: jax.Array
    case_counts: jax.Array  # (6,) Fig. 5 cases over decision ticks after the push


def _sole(center):
    hx, hy = SOLE_HALF_M
    corners = jnp.asarray([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]], center.dtype)
    return polygon.Polygon(
        vertices_m=corners + jnp.broadcast_to(center, (4, 2)), count=jnp.asarray(4, jnp.int32)
    )


def _nominal_landing(cfg: LipmConfig, support, swing_left):
    side = jnp.where(swing_left, 1.0, -1.0)
    return support + jnp.stack(
        [jnp.asarray(cfg.step_length_m, support.dtype), side * cfg.foot_spacing_m]
    )


def _initial_state(cfg: LipmConfig, key, dtype):
    support = jnp.asarray([0.0, -0.5 * cfg.foot_spacing_m], dtype)
    nominal = _nominal_landing(cfg, support, jnp.asarray(True))
    w = float(np.sqrt(lipm.GRAVITY_MPS2 / cfg.com_height_m))  # Eq. 2, host side
    # Steady stepping: the CP that reaches the next foot at lift-off (Eq. 14 backwards), with
    # the COM at rest laterally offset so that it has that CP.
    cp = support + (nominal - support) * np.exp(-w * cfg.step_time_s)
    vel = jax.random.normal(key, (2,), dtype) * cfg.velocity_noise_mps
    com = cp - vel / w
    z2 = jnp.zeros(2, dtype)
    zi = jnp.asarray(0, jnp.int32)
    return _State(
        com_m=com,
        vel_mps=vel,
        support_m=support,
        swing_left=jnp.asarray(True),
        phase_s=jnp.asarray(0.0, dtype),
        nominal_m=nominal,
        landing_m=nominal,
        liftoff_s=jnp.asarray(cfg.step_time_s, dtype),
        cog_torque_nm=z2,
        responded=jnp.asarray(False),
        flywheel_rad=z2,
        flywheel_momentum=z2,
        outcome=jnp.asarray(outcomes.RUNNING, jnp.int32),
        failure_time_s=jnp.asarray(jnp.nan, dtype),
        landings=zi,
        landings_before_push=zi,
        landings_in_region=zi,
        landing_xy_m=jnp.full((MAX_LANDINGS, 2), jnp.nan, dtype),
        landing_time_s=jnp.full((MAX_LANDINGS,), jnp.nan, dtype),
        modified_steps=zi,
        max_step_time_change_s=jnp.asarray(0.0, dtype),
        max_torque_nm=jnp.asarray(0.0, dtype),
        torque_integral_nms=jnp.asarray(0.0, dtype),
        max_landing_cp_error_m=jnp.asarray(0.0, dtype),
        case_counts=jnp.zeros(6, jnp.int32),
    )


def _flywheel(cfg: LipmConfig, angle, momentum, torque, dt):
    """Bounded-torque, bounded-angle flywheel about x and y; returns (angle, momentum, torque).

    The commanded torque is clamped to torque_max_nm. Once the flywheel could no longer stop
    before its angle bound with the largest torque (stopping angle L^2 / (2 I tau_max)), it is
    braked with the largest torque instead, so that angle and torque both stay bounded; the
    braking torque moves the CMP back, which is what the bound costs.
    """
    tau_max, inertia = cfg.torque_max_nm, cfg.flywheel_inertia_kgm2
    torque = jnp.clip(torque, -tau_max, tau_max)
    stopping = momentum**2 / (2.0 * inertia * tau_max)
    outward = angle * momentum > 0
    brake = outward & (jnp.abs(angle) + stopping >= cfg.flywheel_angle_max_rad)
    torque = jnp.where(
        brake, -jnp.sign(momentum) * jnp.minimum(tau_max, jnp.abs(momentum) / dt), torque
    )
    momentum = momentum + torque * dt
    angle = jnp.clip(
        angle + dt * momentum / inertia, -cfg.flywheel_angle_max_rad, cfg.flywheel_angle_max_rad
    )
    return angle, momentum, torque


def _tick(cfg: LipmConfig, env: LipmInputs, params: footstep.StepParams, s: _State, t):
    """One 500 Hz tick: decision, ZMP, flywheel, pendulum, support exchange, outcomes."""
    dtype = s.com_m.dtype
    dt = cfg.dt_s
    w = lipm.omega(cfg.com_height_m).astype(dtype)
    mg = cfg.mass_kg * lipm.GRAVITY_MPS2
    cp = lipm.capture_point(s.com_m, s.vel_mps, w)
    sole = _sole(s.support_m)

    # Footstep decision (Section V), each tick until the step is frozen (min_remaining_s).
    reachable = regions.reachable_regions(env.regions, s.support_m, 0.0, s.swing_left, cfg.reach)
    state = footstep.StepState(
        cp_m=cp,
        omega_per_s=w,
        foot_pos_m=s.support_m,
        foot_yaw_rad=jnp.asarray(0.0, dtype),
        nominal_landing_m=s.nominal_m,
        time_to_liftoff_s=jnp.maximum(cfg.step_time_s - s.phase_s, 0.0),
        t_min_s=jnp.maximum(cfg.min_step_time_s - s.phase_s, cfg.min_remaining_s),
        t_max_s=jnp.maximum(cfg.max_step_time_s - s.phase_s, cfg.min_remaining_s),
    )
    d = footstep.decide_footstep(env.strategy, state, sole, reachable, params)
    active = s.liftoff_s - s.phase_s > cfg.min_remaining_s
    landing = jnp.where(active, d.landing_m, s.landing_m)
    liftoff = jnp.where(active, s.phase_s + d.time_to_liftoff_s, s.liftoff_s)
    cog_torque = jnp.where(active, d.cog_torque_nm, s.cog_torque_nm)
    time_left = liftoff - s.phase_s

    # ZMP of Eq. 10 (no double support: T_s = T_d), projected onto the sole (Section III-B).
    zmp_raw = zmp.analytic_zmp(cp, s.support_m, landing, landing, time_left, time_left, w)
    standing = (cfg.max_steps > 0) & (s.landings >= cfg.max_steps)
    zmp_raw = jnp.where(standing, cp, zmp_raw)
    cog_torque = jnp.where(standing, 0.0, cog_torque)
    zmp_des = polygon.project(sole, zmp_raw).point_m

    # COG torque by the flywheel; CMP = ZMP + (dL_y, -dL_x) / (M g) (footstep module docstring).
    angle, momentum, torque = _flywheel(cfg, s.flywheel_rad, s.flywheel_momentum, cog_torque, dt)
    cmp = zmp_des + jnp.stack([torque[1], -torque[0]]) / mg

    # Push: a horizontal force on the body is an extra CMP shift of -F / (M w^2).
    pushing = (t >= env.push_onset_s) & (t < env.push_onset_s + env.push_duration_s)
    direction = jnp.stack([jnp.cos(env.push_direction_rad), jnp.sin(env.push_direction_rad)])
    force = jnp.where(pushing, env.push_force_n, 0.0) * direction
    pivot = cmp - force / (cfg.mass_kg * w * w)
    com, vel = lipm.propagate_com_constant_zmp(s.com_m, s.vel_mps, pivot, w, dt)

    # Support exchange at the decided time.
    exchange = (time_left <= 0.5 * dt) & ~standing
    on_region = jnp.any(jax.vmap(polygon.contains, in_axes=(0, None))(env.regions, landing))
    after_push = t >= env.push_onset_s
    new_cp = lipm.capture_point(com, vel, w)
    # Landings recorded: those of steps decided after the push onset (the answers to it).
    responded = s.responded | (active & after_push)
    n_after = s.landings - s.landings_before_push
    k = jnp.minimum(n_after, MAX_LANDINGS - 1)
    record = exchange & responded & (n_after < MAX_LANDINGS)
    modified = jnp.sqrt(jnp.sum((landing - s.nominal_m) ** 2)) > 0.02
    step_time_change = jnp.abs(s.phase_s + dt - cfg.step_time_s)
    new_support = jnp.where(exchange, landing, s.support_m)
    new_swing_left = jnp.where(exchange, ~s.swing_left, s.swing_left)
    nominal = jnp.where(exchange, _nominal_landing(cfg, landing, new_swing_left), s.nominal_m)

    alive = s.outcome == outcomes.RUNNING
    out, fail_t = outcomes.latch(
        s.outcome, s.failure_time_s, outcomes.FELL_INTO_GAP, exchange & ~on_region, t + dt
    )
    far = jnp.sqrt(jnp.sum((new_cp - new_support) ** 2)) > cfg.tip_cp_distance_m
    out, fail_t = outcomes.latch(out, fail_t, outcomes.TIPPED, far, t + dt)
    finite = jnp.all(jnp.isfinite(com)) & jnp.all(jnp.isfinite(vel))
    out, fail_t = outcomes.latch(out, fail_t, outcomes.NAN, ~finite, t + dt)

    count = alive & after_push
    decided = alive & active & ~standing
    new = _State(
        com_m=jnp.where(finite, com, s.com_m),
        vel_mps=jnp.where(finite, vel, s.vel_mps),
        support_m=new_support,
        swing_left=new_swing_left,
        phase_s=jnp.where(exchange, 0.0, s.phase_s + dt),
        nominal_m=nominal,
        landing_m=jnp.where(exchange, nominal, landing),
        liftoff_s=jnp.where(exchange, cfg.step_time_s, liftoff),
        cog_torque_nm=cog_torque,
        responded=responded & ~exchange,
        flywheel_rad=angle,
        flywheel_momentum=momentum,
        outcome=out,
        failure_time_s=fail_t,
        landings=s.landings + (exchange & alive),
        landings_before_push=s.landings_before_push + (exchange & alive & ~responded),
        landings_in_region=s.landings_in_region + (exchange & alive & on_region),
        landing_xy_m=s.landing_xy_m.at[k].set(
            jnp.where(record & alive, landing, s.landing_xy_m[k])
        ),
        landing_time_s=s.landing_time_s.at[k].set(
            jnp.where(record & alive, t + dt, s.landing_time_s[k])
        ),
        modified_steps=s.modified_steps + (exchange & count & modified),
        max_step_time_change_s=jnp.where(
            exchange & count,
            jnp.maximum(s.max_step_time_change_s, step_time_change),
            s.max_step_time_change_s,
        ),
        max_torque_nm=jnp.where(
            count, jnp.maximum(s.max_torque_nm, jnp.sqrt(jnp.sum(torque**2))), s.max_torque_nm
        ),
        torque_integral_nms=s.torque_integral_nms
        + jnp.where(count, dt * jnp.sqrt(jnp.sum(torque**2)), 0.0),
        max_landing_cp_error_m=jnp.where(
            exchange & count,
            jnp.maximum(s.max_landing_cp_error_m, jnp.sqrt(jnp.sum((new_cp - landing) ** 2))),
            s.max_landing_cp_error_m,
        ),
        case_counts=s.case_counts
        + jnp.where(count & decided, jax.nn.one_hot(d.case, 6, dtype=jnp.int32), 0),
    )
    # A failed rollout is frozen where it failed.
    return jax.tree_util.tree_map(
        lambda a, b: jnp.where(alive, a, b), new, s.replace(outcome=out, failure_time_s=fail_t)
    )


def rollout(cfg: LipmConfig, env: LipmInputs, dtype=jnp.float32):
    """One episode of cfg.n_ticks ticks; returns the dict of per-rollout results (scalars)."""
    params = footstep.step_params(
        ccr_radius_m=cfg.ccr_radius_m,
        mass_kg=cfg.mass_kg,
        torque_max_nm=cfg.torque_max_nm,
        dtype=dtype,
    )
    s0 = _initial_state(cfg, env.key, dtype)
    times = jnp.arange(cfg.n_ticks, dtype=dtype) * cfg.dt_s

    def body(s, t):
        return _tick(cfg, env, params, s, t), None

    s, _ = jax.lax.scan(body, s0, times)
    end_cp = lipm.capture_point(s.com_m, s.vel_mps, lipm.omega(cfg.com_height_m))
    captured = jnp.sqrt(jnp.sum((end_cp - s.support_m) ** 2)) <= cfg.capture_cp_distance_m
    out, fail_t = outcomes.latch(
        s.outcome, s.failure_time_s, outcomes.TIPPED, ~captured, jnp.asarray(cfg.episode_s, dtype)
    )
    first = s.landing_xy_m[0]
    result = dict(
        outcome=outcomes.finish(out),
        failure_time_s=fail_t,
        landings_total=s.landings,
        landings_in_region=s.landings_in_region,
        steps_to_recover=s.modified_steps,
        max_step_time_change_s=s.max_step_time_change_s,
        max_cog_torque_nm=s.max_torque_nm,
        cog_torque_integral_nms=s.torque_integral_nms,
        max_landing_cp_error_m=s.max_landing_cp_error_m,
        first_landing_x_m=first[0],
        first_landing_y_m=first[1],
        first_landing_time_s=s.landing_time_s[0],
        impulse_ns=env.push_force_n * env.push_duration_s,
        env_steps=jnp.asarray(cfg.n_ticks, jnp.int32),
    )
    for i, label in enumerate(footstep.CASE_LABELS):
        result[f"case_counts_{label}"] = s.case_counts[i]
    return result


@functools.lru_cache(maxsize=8)
def batched_rollout(cfg: LipmConfig):
    """jit(vmap(rollout)) for one config, compiled once per batch shape."""
    return jax.jit(jax.vmap(functools.partial(rollout, cfg)))
