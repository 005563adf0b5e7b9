"""The `mjx` simulation backend: the humanoid on a stepping-stone pool in MJX, pushed.

One rollout = the controller of `gaitlab.controller` (one tick per 2 ms MJX step) on a scene of
the robot, a pit floor and K box stones (`gaitlab.stones`) whose poses are set per env through
batched model fields, with a push (a force pulse on the torso through `xfrc_applied`). Outcomes
are latched inside jit (gaitlab.outcomes): NaN state, a foot in a gap (below the lowest stone
top by GAP_DEPTH_M), a body other than a foot touching a stone (its origin within
NON_FOOT_MARGIN_M of a stone box), tipped (pelvis too low above the lowest sole or too tilted).
The push is a force pulse on the torso; each step applies the force times the fraction of the
step that lies inside [onset, onset + duration), so the delivered impulse is exactly
force x duration whatever the alignment with the 2 ms steps.
A failed rollout is frozen where it failed. Capture statistics are accumulated per landing.
One control tick is the pure `step` (on a `Carry` from `init`, with a residual action on
the joint targets); `rollout` scans it with zero actions, `gaitlab.brax_env` wraps it as a
brax env.

A standing robot (`MjxConfig.stand`) steps only when its balance asks for it, as in the paper's
push recovery on stepping stones (Sec. VII-C): it starts stepping in place (the footstep
decision of Sec. V moving each step) when the measured CP leaves the support polygon shrunk by
TRIGGER_MARGIN_M, and takes a closing step once, in double support, the CP is back
RECOVERED_MARGIN_M inside it and the COM is slower than RECOVERED_SPEED_MPS.
"""

import dataclasses
import functools
from typing import NamedTuple

import flax.struct
import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from gaitlab import (controller, estimate, footstep, gait, lipm, outcomes, polygon, regions,
                     robot, scenarios, stones, terrain)
from gaitlab.terrain import Layout

GAP_DEPTH_M = 0.10          # a sole sphere this far below the lowest stone top is in a gap
NON_FOOT_MARGIN_M = 0.05    # a non-foot body origin this close to a stone box touches it
TIP_PELVIS_HEIGHT_M = 0.6   # pelvis above the lowest sole contact; below it the robot tipped
TIP_TILT_RAD = 0.5          # pelvis tilt beyond which the robot tipped
MAX_LANDINGS = 8
TRIGGER_MARGIN_M = 0.01     # a standing robot starts stepping when its CP is this near the edge
RECOVERED_MARGIN_M = 0.03   # ... and stops when the CP is this deep inside the support polygon
# A landing counts as inside a steppable region when its sole centre is this close to one. The
# landing is taken at the tick the gait switches feet, when the sole can still be a few mm short
# of (or past) its target; the regions are shrunk by regions.SHRINK_MARGIN_M = 3 cm, so a landing
# within 1 cm still has the whole sole at least 2 cm inside its stone.
LANDING_TOLERANCE_M = 0.01
RECOVERED_SPEED_MPS = 0.15  # ... and the horizontal COM speed is below this
_ENDLESS_STEPS = 1_000_000
# MJX contact caps (stones.scene_spec): 8 sole spheres, each touching at most two geoms.
CONTACT_CAP = 16
SOLVER_ITERATIONS, LS_ITERATIONS = 4, 8   # envs/humanoid.xml's Newton settings
# The mjx.Data fields a step reads or the controller reads next tick (sensordata); the rest are
# recomputed from these by every mjx.step.
_STATE_FIELDS = ("time", "qpos", "qvel", "act", "qacc_warmstart", "ctrl", "xfrc_applied",
                 "sensordata")


@dataclasses.dataclass(frozen=True)
class MjxConfig:
    """Static parameters of the MJX rollouts (host side).

    k_stones: stone pool size (one compiled model per K). m_max, n_max: region set size.
    episode_s: rollout length. step_length_m, num_steps: the walking command (0 m: in place).
    stand: stand still; the robot steps only while its CP asks for it (module docstring).
    max_contact_points, max_geom_pairs: MJX's contact caps (-1: none; stones.scene_spec).
    solver_iterations, ls_iterations: the Newton solver's caps (MuJoCo's defaults: 100, 50).
    """

    k_stones: int = 16
    m_max: int = 8
    n_max: int = 8
    episode_s: float = 4.0
    stand: bool = False
    step_length_m: float = 0.0
    num_steps: int = 1_000_000
    max_contact_points: int = CONTACT_CAP
    max_geom_pairs: int = CONTACT_CAP
    solver_iterations: int = SOLVER_ITERATIONS
    ls_iterations: int = LS_ITERATIONS

    def __post_init__(self):
        if self.k_stones < 1 or self.m_max < 1 or self.n_max < 3:
            raise ValueError(f"k_stones, m_max, n_max: need >= 1, >= 1, >= 3; got "
                             f"{self.k_stones}, {self.m_max}, {self.n_max}")
        if not self.episode_s > 0:
            raise ValueError(f"episode_s: must be > 0, got {self.episode_s}")
        if self.solver_iterations < 1 or self.ls_iterations < 1:
            raise ValueError(f"solver_iterations, ls_iterations: need >= 1; got "
                             f"{self.solver_iterations}, {self.ls_iterations}")

    def model(self) -> mujoco.MjModel:
        """The scene of this configuration (stone pool, contact caps, solver), MuJoCo C."""
        return scene_model(self.k_stones, self.max_contact_points, self.max_geom_pairs,
                           self.solver_iterations, self.ls_iterations)

    @property
    def n_ticks(self) -> int:
        return int(round(self.episode_s / robot.TIMESTEP_S))

    def command(self) -> gait.Command:
        """The walking command at the start (a standing robot: stepping, but no steps left)."""
        if self.stand:
            return gait.Command.make(gait.MODE_STEP, 0.0, 0)
        return gait.Command.make(gait.MODE_STEP, self.step_length_m, self.num_steps)


def balance_command(command: gait.Command, st: controller.ControllerState, cp_m, com_vel_mps):
    """A standing robot's command this tick: open-ended stepping in place once the CP nears the
    support polygon's edge, a closing step once balance has returned (module docstring)."""
    g = st.gait
    support = controller.support_polygon(g)
    idle = g.phase == gait.PHASE_STAND
    start = idle & ~polygon.contains(polygon.shrink(support, TRIGGER_MARGIN_M), cp_m)
    calm = (polygon.contains(polygon.shrink(support, RECOVERED_MARGIN_M), cp_m)
            & (jnp.sum(com_vel_mps[:2] ** 2) < RECOVERED_SPEED_MPS ** 2))
    stop = (g.phase == gait.PHASE_DOUBLE) & calm & (command.num_steps > g.steps_done + 1)
    num = jnp.where(start, g.steps_done + _ENDLESS_STEPS,
                    jnp.where(stop, g.steps_done + 1, command.num_steps))
    return command.replace(num_steps=num.astype(jnp.int32))


@functools.lru_cache(maxsize=4)
def scene_model(k_stones: int, max_contact_points: int = CONTACT_CAP,
                max_geom_pairs: int = CONTACT_CAP, solver_iterations: int = SOLVER_ITERATIONS,
                ls_iterations: int = LS_ITERATIONS) -> mujoco.MjModel:
    """The humanoid with a pit floor and a parked pool of k_stones stones (MuJoCo C model),
    with MJX's contact caps and the Newton solver's iteration caps."""
    feet = [g for side in robot.SOLE_CONTACT_GEOMS for g in side]
    spec = stones.scene_spec(robot.MJCF_PATH, k_stones=k_stones, foot_geoms=feet,
                             max_contact_points=max_contact_points, max_geom_pairs=max_geom_pairs)
    spec.option.iterations, spec.option.ls_iterations = solver_iterations, ls_iterations
    return spec.compile()


@dataclasses.dataclass(frozen=True)
class _Ids:
    torso: int
    feet: tuple
    non_foot_bodies: tuple
    ankle_sites: tuple
    sole_geoms: tuple


@functools.lru_cache(maxsize=4)
def _ids(k_stones: int) -> _Ids:
    m, _ = _kinematics(k_stones)
    body = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n)  # noqa: E731
    feet = tuple(body(n) for n in robot.FOOT_BODIES)
    non_foot = tuple(i for i in range(1, m.nbody) if i not in feet)
    return _Ids(
        torso=body(robot.TORSO_BODY), feet=feet, non_foot_bodies=non_foot,
        ankle_sites=tuple(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, n)
                          for n in robot.ANKLE_SITES),
        sole_geoms=tuple(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g)
                         for side in robot.SOLE_CONTACT_GEOMS for g in side))


@flax.struct.dataclass
class EnvInputs:
    """Per-rollout inputs (world frame).

    footholds: controller.Footholds (regions (M, N, 2), their heights (M,) and normals (M, 3)).
    stone_center_m (K, 3), stone_rot (K, 3, 3), stone_half_m (K, 3), stone_active (K,): the
      stone boxes, for the non-foot contact test. top_min_z_m: the lowest stone top.
    strategy: () int32. push_force_n, push_duration_s, push_direction_rad (0 = +x), push_onset_s.
    qpos0 (NQ,), qvel0 (NV,): initial state.
    """

    footholds: controller.Footholds
    stone_center_m: jax.Array
    stone_rot: jax.Array
    stone_half_m: jax.Array
    stone_active: jax.Array
    top_min_z_m: jax.Array
    strategy: jax.Array
    push_force_n: jax.Array
    push_duration_s: jax.Array
    push_direction_rad: jax.Array
    push_onset_s: jax.Array
    qpos0: jax.Array
    qvel0: jax.Array


def footholds_for(layout: Layout, cfg: MjxConfig) -> controller.Footholds:
    """Region set of a layout and each region's surface, host side: the height and upward unit
    normal of the highest stone top under the region's centroid (level at 0 where none is)."""
    rs = regions.region_set(layout, m_max=cfg.m_max, n_max=cfg.n_max,
                            sole_half_m=robot.SOLE_HALF_M)
    tops = np.zeros(cfg.m_max, np.float32)
    normals = np.tile(np.float32([0.0, 0.0, 1.0]), (cfg.m_max, 1))
    rot = terrain.rotation_matrix(np.asarray(layout.rpy_rad))
    for i in range(cfg.m_max):
        c = int(rs.count[i])
        if c == 0:
            continue
        centroid = np.asarray(rs.vertices_m[i, :c]).mean(axis=0)
        best = -np.inf
        for k in np.nonzero(np.asarray(layout.active))[0]:
            n = rot[k][:, 2]
            d = centroid - layout.top_center_m[k][:2]
            z = layout.top_center_m[k][2] - (n[0] * d[0] + n[1] * d[1]) / n[2]
            inside = np.all(np.abs((rot[k].T @ (np.r_[centroid, z] - layout.top_center_m[k]))[:2])
                            <= layout.half_size_m[k][:2] + 1e-9)
            if inside and z > best:
                best, normals[i] = z, n
        tops[i] = best if np.isfinite(best) else 0.0
    return controller.Footholds(regions=rs, top_z_m=tops, normal=normals)


def env_inputs(layout: Layout, cfg: MjxConfig, strategy: int, push_force_n: float,
               push_duration_s: float, push_direction_rad: float, push_onset_s: float,
               seed: int) -> EnvInputs:
    """Inputs of one rollout (host side): regions, stone boxes, push, perturbed initial state."""
    return rollout_inputs(layout_inputs(layout, cfg), cfg, strategy, push_force_n,
                          push_duration_s, push_direction_rad, push_onset_s, seed)


class LayoutInputs(NamedTuple):
    """A layout's share of its rollouts' EnvInputs (host side; built once per layout):
    `fields`, the EnvInputs fields that depend on the layout alone, and `start_top_m`, the
    height of the stone top under the robot's start."""

    fields: dict
    start_top_m: float


def layout_inputs(layout: Layout, cfg: MjxConfig) -> LayoutInputs:
    """The layout's share of EnvInputs: its footholds, stone boxes and lowest stone top, and
    the start's stone height (validated: a layout without a stone at the start is refused)."""
    terrain.validate(layout)
    if layout.k_stones != cfg.k_stones:
        raise ValueError(f"layout: has {layout.k_stones} stone slots, cfg.k_stones={cfg.k_stones}")
    start_top = _under_origin(layout)
    if start_top is None:
        raise ValueError("layout: no stone under the robot's start at the origin")
    active = np.asarray(layout.active, bool)
    rot = terrain.rotation_matrix(np.asarray(layout.rpy_rad))
    half = np.asarray(layout.half_size_m)
    center = np.asarray(layout.top_center_m) - rot[..., :, 2] * half[..., 2:3]
    tops = np.asarray(layout.top_center_m)[active, 2]
    fields = dict(footholds=footholds_for(layout, cfg), stone_center_m=_f32(center),
                  stone_rot=_f32(rot), stone_half_m=_f32(half), stone_active=active,
                  top_min_z_m=_f32(tops.min()))
    return LayoutInputs(fields=fields, start_top_m=start_top)


def rollout_inputs(shared: LayoutInputs, cfg: MjxConfig, strategy: int, push_force_n: float,
                   push_duration_s: float, push_direction_rad: float, push_onset_s: float,
                   seed: int) -> EnvInputs:
    """EnvInputs of one rollout from its layout's `layout_inputs`: the strategy, the push and
    the initial state of `seed` (scenarios.initial_state), settled onto the start's stone."""
    qpos, qvel = scenarios.initial_state(seed)
    model, scratch = _kinematics(cfg.k_stones)
    qpos = scenarios.settle_height(model, qpos, scratch)
    qpos[2] += shared.start_top_m
    return EnvInputs(
        **shared.fields, strategy=np.int32(strategy),
        push_force_n=_f32(push_force_n), push_duration_s=_f32(push_duration_s),
        push_direction_rad=_f32(push_direction_rad), push_onset_s=_f32(push_onset_s),
        qpos0=_f32(qpos), qvel0=_f32(qvel))


def _f32(x) -> np.ndarray:
    return np.asarray(x, np.float32)


@functools.lru_cache(maxsize=4)
def _kinematics(k_stones: int) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The scene's MuJoCo C model (host-side name lookups and kinematics; never modified) and
    a scratch MjData for settle_height (one thread: the sweep's host set-up)."""
    m = scene_model(k_stones)
    return m, mujoco.MjData(m)


def _under_origin(layout: Layout):
    """Top height of the stone under the world origin (the robot's start), or None."""
    for k in np.nonzero(np.asarray(layout.active))[0]:
        poly = terrain.footholds_m(layout)[k]
        x, y = poly[:, 0], poly[:, 1]
        if x.min() <= 0.0 <= x.max() and y.min() <= 0.0 <= y.max():
            return float(layout.top_center_m[k][2])
    return None


def stack_inputs(items) -> EnvInputs:
    """Stack EnvInputs of several rollouts along a new leading axis (host side)."""
    return jax.tree_util.tree_map(lambda *x: np.stack(x), *items)


@flax.struct.dataclass
class _Stats:
    """Per-rollout capture statistics; landing_* hold the landings after the push onset;
    landings_in_region counts those with the sole centre within LANDING_TOLERANCE_M of a region.
    contact_ticks / contacts_dropped: penetrating contacts and those the default caps would
    drop (`contacts_dropped`), summed over the ticks while running."""

    landings: jax.Array
    landings_before_push: jax.Array
    landings_in_region: jax.Array
    landing_xy_m: jax.Array
    landing_time_s: jax.Array
    modified_steps: jax.Array
    max_step_time_change_s: jax.Array
    max_torque_nm: jax.Array
    torque_integral_nms: jax.Array
    max_landing_cp_error_m: jax.Array
    case_counts: jax.Array
    contact_ticks: jax.Array
    contacts_dropped: jax.Array

    @classmethod
    def zeros(cls, dtype):
        zi, zf = jnp.asarray(0, jnp.int32), jnp.asarray(0.0, dtype)
        return cls(landings=zi, landings_before_push=zi, landings_in_region=zi,
                   landing_xy_m=jnp.full((MAX_LANDINGS, 2), jnp.nan, dtype),
                   landing_time_s=jnp.full((MAX_LANDINGS,), jnp.nan, dtype), modified_steps=zi,
                   max_step_time_change_s=zf, max_torque_nm=zf, torque_integral_nms=zf,
                   max_landing_cp_error_m=zf, case_counts=jnp.zeros(6, jnp.int32),
                   contact_ticks=zi, contacts_dropped=zi)


def _inside_box(points, center, rot, half, margin):
    """(P, K) bool: point p within `margin` of box k (center (K,3), rot (K,3,3), half (K,3))."""
    local = jnp.einsum("kji,pkj->pki", rot, points[:, None, :] - center[None])
    return jnp.all(jnp.abs(local) <= half[None] + margin, axis=-1)


def _failure(env: EnvInputs, d: mjx.Data, ids: _Ids):
    """(code, event) for this step's failure events, in latching priority order."""
    finite = jnp.all(jnp.isfinite(d.qpos)) & jnp.all(jnp.isfinite(d.qvel))
    sole_z = d.geom_xpos[jnp.asarray(ids.sole_geoms), 2]
    in_gap = jnp.min(sole_z) < env.top_min_z_m - GAP_DEPTH_M
    bodies = d.xpos[jnp.asarray(ids.non_foot_bodies)]
    touch = _inside_box(bodies, env.stone_center_m, env.stone_rot, env.stone_half_m,
                        NON_FOOT_MARGIN_M) & env.stone_active[None]
    up_z = 1.0 - 2.0 * (d.qpos[4] ** 2 + d.qpos[5] ** 2)
    # Pelvis height above the lowest sole contact (not above the highest stone top, which a
    # layout with a tall stone beside the path would make a failure at once).
    low = d.qpos[2] - jnp.min(sole_z) < TIP_PELVIS_HEIGHT_M
    tipped = low | (up_z < jnp.cos(TIP_TILT_RAD))
    return [(outcomes.NAN, ~finite), (outcomes.FELL_INTO_GAP, in_gap),
            (outcomes.NON_FOOT_CONTACT, jnp.any(touch)), (outcomes.TIPPED, tipped)]


def contacts_dropped(m: mjx.Model, d: mjx.Data, max_contact_points: int = CONTACT_CAP,
                     max_geom_pairs: int = CONTACT_CAP):
    """(penetrating, dropped): () int32 counts of d's penetrating contacts (dist < 0) and of
    those that MJX's caps (stones.scene_spec) would drop, applied to d's contacts as MJX does:
    the sphere-box pairs nearest by bounding sphere, then the deepest contacts overall. In an
    uncapped run this measures what the caps lose; in a capped run it is 0 by construction.
    """
    c = d._impl.contact
    n = c.dist.shape[0]
    if n == 0:
        return jnp.zeros((), jnp.int32), jnp.zeros((), jnp.int32)
    penetrating = c.dist < 0.0
    box = jnp.asarray(m.geom_type)[c.geom[:, 1]] == int(mujoco.mjtGeom.mjGEOM_BOX)
    bound = (jnp.linalg.norm(d.geom_xpos[c.geom[:, 0]] - d.geom_xpos[c.geom[:, 1]], axis=-1)
             - m.geom_rbound[c.geom[:, 0]] - m.geom_rbound[c.geom[:, 1]])
    kept = jnp.ones(n, bool)
    if 0 < max_geom_pairs < n:
        _, idx = jax.lax.top_k(-jnp.where(box, bound, jnp.inf), max_geom_pairs)
        kept = ~box | jnp.zeros(n, bool).at[idx].set(True)
    if 0 < max_contact_points < n:
        _, idx = jax.lax.top_k(-jnp.where(kept, c.dist, jnp.inf), max_contact_points)
        kept = jnp.zeros(n, bool).at[idx].set(True)
    return (jnp.sum(penetrating).astype(jnp.int32),
            jnp.sum(penetrating & ~kept).astype(jnp.int32))


def push_fraction(t_s, dt_s, onset_s, duration_s):
    """Fraction of the step [t_s, t_s + dt_s) inside the push [onset_s, onset_s + duration_s)."""
    overlap = jnp.minimum(t_s + dt_s, onset_s + duration_s) - jnp.maximum(t_s, onset_s)
    return jnp.clip(overlap / dt_s, 0.0, 1.0)


@flax.struct.dataclass
class Carry:
    """State of one rollout between control ticks: MJX data, controller state, command, the
    latched outcome and its time, and the capture statistics."""

    d: mjx.Data
    st: controller.ControllerState
    cmd: gait.Command
    outcome: jax.Array
    failure_time_s: jax.Array
    stats: _Stats


def torso_push(d: mjx.Data, k_stones: int, force_n: jax.Array) -> jax.Array:
    """xfrc_applied (nbody, 6): the force force_n (3,) [N] on the torso, nothing else."""
    return jnp.zeros_like(d.xfrc_applied).at[_ids(k_stones).torso, :3].set(force_n)


def freeze_failed(running: jax.Array, d_new: mjx.Data, d: mjx.Data) -> mjx.Data:
    """d_new, or where not `running` (a bool scalar) the state mjx.step reads kept at d.

    Only _STATE_FIELDS are frozen: the rest of d_new is derived from them anew each step, and
    a failed rollout's derived fields are never read (a where over every field of mjx.Data
    would move the whole Data through memory each step).
    """
    return d_new.replace(**{f: jnp.where(running, getattr(d_new, f), getattr(d, f))
                            for f in _STATE_FIELDS})


def init(cfg: MjxConfig, m: mjx.Model, d_template: mjx.Data, env: EnvInputs,
         params: controller.ControllerParams) -> Carry:
    """The rollout's state before its first tick (env's initial state, forward kinematics)."""
    dtype = d_template.qpos.dtype
    params = params.replace(strategy=env.strategy)
    d0 = mjx.forward(m, d_template.replace(qpos=env.qpos0, qvel=env.qvel0,
                                           ctrl=env.qpos0[jnp.asarray(robot.ACT_QPOS_ADR)]))
    return Carry(d=d0, st=controller.init_state(d0.sensordata, params, env.footholds),
                 cmd=cfg.command(),
                 outcome=jnp.asarray(outcomes.RUNNING, jnp.int32),
                 failure_time_s=jnp.asarray(jnp.nan, dtype), stats=_Stats.zeros(dtype))


# The parts of `step`, each under a jax.named_scope of this name, in order.
STEP_SCOPES = ("controller", "push", "physics", "failure", "statistics", "freeze")


def step(cfg: MjxConfig, m: mjx.Model, env: EnvInputs, params: controller.ControllerParams,
         carry: Carry, action: jax.Array):
    """One control tick and MJX step: returns (carry, controller telemetry, qpos).

    action (robot.NU,): a residual added to the controller's joint targets [rad] (zeros: the
    controller alone). After a failure the carry stays frozen where it failed.
    """
    ids = _ids(cfg.k_stones)
    d, st, cmd, stats = carry.d, carry.st, carry.cmd, carry.stats
    out, fail_t = carry.outcome, carry.failure_time_s
    dtype = d.qpos.dtype
    params = params.replace(strategy=env.strategy)
    dt = robot.TIMESTEP_S
    t = d.time
    # Each part under its named scope (STEP_SCOPES: gaitlab bench profile sums kernels by them).
    with jax.named_scope("controller"):
        if cfg.stand:
            e = estimate.estimate(d.sensordata, lipm.omega(params.com_height_m))
            cmd = balance_command(cmd, st, e.cp_m, e.com_vel_mps)
        ctrl, st_new, tel = controller.tick(st, d.sensordata, cmd, env.footholds, params, dt)
    with jax.named_scope("push"):
        direction = jnp.stack([jnp.cos(env.push_direction_rad), jnp.sin(env.push_direction_rad),
                               jnp.zeros((), dtype)])
        force = push_fraction(t, dt, env.push_onset_s, env.push_duration_s) * (
            env.push_force_n * direction)
        d_in = d.replace(ctrl=ctrl + action, xfrc_applied=torso_push(d, cfg.k_stones, force))
    with jax.named_scope("physics"):
        d_new = mjx.step(m, d_in)

    alive = out == outcomes.RUNNING
    with jax.named_scope("failure"):
        new_out, new_fail = out, fail_t
        for code, event in _failure(env, d_new, ids):
            new_out, new_fail = outcomes.latch(new_out, new_fail, code, event, d_new.time)
    with jax.named_scope("statistics"):
        stats = _update_stats(m, env, ids, st, tel, stats, d_new, alive, t, dt)
    with jax.named_scope("freeze"):
        keep = new_out == outcomes.RUNNING
        d_kept = freeze_failed(keep, d_new, d)
        st_kept = jax.tree_util.tree_map(lambda x, y: jnp.where(keep, x, y), st_new, st)
    carry = Carry(d=d_kept, st=st_kept, cmd=cmd, outcome=new_out,
                  failure_time_s=new_fail, stats=stats)
    return carry, tel, d_kept.qpos


def _update_stats(m, env, ids, st, tel, stats, d_new, alive, t, dt) -> _Stats:
    """The capture statistics after a step of mjx_sim.step: landings (steps_done goes up), the
    step changes, COG torque, the controller's cases and the contacts the caps would drop."""
    dtype = d_new.qpos.dtype
    landed = tel.steps_done > st.gait.steps_done
    side = 1 - st.gait.stance_side                       # the foot that was swinging
    ankle = d_new.site_xpos[jnp.asarray(ids.ankle_sites)][side]
    sole = ankle[:2] + jnp.asarray(robot.SOLE_CENTER_M, dtype)
    in_region = jnp.min(jax.vmap(polygon.distance, in_axes=(0, None))(
        env.footholds.regions, sole)) <= LANDING_TOLERANCE_M
    after = t >= env.push_onset_s
    count = alive & after
    n_after = stats.landings - stats.landings_before_push
    k = jnp.minimum(n_after, MAX_LANDINGS - 1)
    record = landed & count & (n_after < MAX_LANDINGS)
    moved = jnp.sqrt(jnp.sum((ankle[:2] - st.nominal_landing_m[:2]) ** 2)) > 0.02
    time_change = jnp.abs(st.gait.phase_time_s + dt - st.nominal_duration_s)
    torque = jnp.sqrt(jnp.sum(tel.cog_torque_nm ** 2))
    touching, dropped = contacts_dropped(m, d_new)
    return _Stats(
        landings=stats.landings + (landed & alive),
        landings_before_push=stats.landings_before_push + (landed & alive & ~after),
        landings_in_region=stats.landings_in_region + (landed & alive & in_region),
        landing_xy_m=stats.landing_xy_m.at[k].set(
            jnp.where(record, sole, stats.landing_xy_m[k])),
        landing_time_s=stats.landing_time_s.at[k].set(
            jnp.where(record, d_new.time, stats.landing_time_s[k])),
        modified_steps=stats.modified_steps + (landed & count & moved),
        max_step_time_change_s=jnp.where(landed & count, jnp.maximum(
            stats.max_step_time_change_s, time_change), stats.max_step_time_change_s),
        max_torque_nm=jnp.where(count, jnp.maximum(stats.max_torque_nm, torque),
                                stats.max_torque_nm),
        torque_integral_nms=stats.torque_integral_nms + jnp.where(count, dt * torque, 0.0),
        max_landing_cp_error_m=jnp.where(landed & count, jnp.maximum(
            stats.max_landing_cp_error_m, jnp.sqrt(jnp.sum((tel.cp_m - sole) ** 2))),
            stats.max_landing_cp_error_m),
        case_counts=stats.case_counts + jnp.where(
            count & (tel.case >= 0), jax.nn.one_hot(tel.case, 6, dtype=jnp.int32), 0),
        contact_ticks=stats.contact_ticks + jnp.where(alive, touching, 0),
        contacts_dropped=stats.contacts_dropped + jnp.where(alive, dropped, 0))


def results(cfg: MjxConfig, env: EnvInputs, carry: Carry) -> dict:
    """The result columns (dict of scalars) of a rollout that ended in `carry`."""
    s = carry.stats
    first = s.landing_xy_m[0]
    result = dict(
        outcome=outcomes.finish(carry.outcome), failure_time_s=carry.failure_time_s,
        steps_done=carry.st.gait.steps_done,
        landings_total=s.landings, landings_in_region=s.landings_in_region,
        steps_to_recover=s.modified_steps, max_step_time_change_s=s.max_step_time_change_s,
        max_cog_torque_nm=s.max_torque_nm, cog_torque_integral_nms=s.torque_integral_nms,
        max_landing_cp_error_m=s.max_landing_cp_error_m, first_landing_x_m=first[0],
        first_landing_y_m=first[1], first_landing_time_s=s.landing_time_s[0],
        impulse_ns=env.push_force_n * env.push_duration_s,
        contact_ticks=s.contact_ticks, contacts_dropped_at_cap=s.contacts_dropped,
        env_steps=jnp.asarray(cfg.n_ticks, jnp.int32))
    for i, label in enumerate(footstep.CASE_LABELS):
        result[f"case_counts_{label}"] = s.case_counts[i]
    return result


def rollout(cfg: MjxConfig, m: mjx.Model, d_template: mjx.Data, env: EnvInputs,
            params: controller.ControllerParams, record_every: int = 0):
    """One episode on MJX (a scan of `step` with zero actions from `init`).

    Returns (results dict of scalars, trace or None). With record_every > 0 the trace holds
    the controller telemetry and qpos every `record_every` ticks (for figures and videos).
    """
    zero = jnp.zeros(robot.NU, d_template.ctrl.dtype)

    def tick(carry, _):
        carry, tel, qpos = step(cfg, m, env, params, carry, zero)
        return carry, (tel, qpos)

    carry0 = init(cfg, m, d_template, env, params)
    if record_every > 0:
        def outer(carry, _):
            carry, (tels, qs) = jax.lax.scan(tick, carry, None, length=record_every)
            return carry, jax.tree_util.tree_map(lambda x: x[-1], (tels, qs))
        carry, trace = jax.lax.scan(outer, carry0, None, length=cfg.n_ticks // record_every)
    else:
        carry, _ = jax.lax.scan(lambda c, x: (tick(c, x)[0], None), carry0, None,
                                length=cfg.n_ticks)
        trace = None
    return results(cfg, env, carry), trace


def batched_rollout(cfg: MjxConfig, layouts: Layout, params: controller.ControllerParams,
                    record_every: int = 0):
    """jit(vmap(rollout)) over envs with per-env stones: returns f(env_inputs) -> results.

    layouts: one Layout per env (leading axis B), used to batch the model's stone fields.
    """
    mc = cfg.model()
    m = mjx.put_model(mc)
    batched_m, in_axes = stones.randomize(m, layouts)
    d_template = mjx.put_data(mc, mujoco.MjData(mc))

    def one(m_env, env):
        return rollout(cfg, m_env, d_template, env, params, record_every)

    fn = jax.jit(jax.vmap(one, in_axes=(in_axes, 0)))
    return functools.partial(fn, batched_m)
