"""The humanoid on a stepping-stone pool in MJX, pushed: one pure control tick (`step`) and the
episode (`rollout`, `batched_rollout`).

One rollout = the controller of `gaitlab.humanoid.controller` (one tick per 2 ms MJX step) on
a scene of the robot, a pit floor and K box stones whose poses are set per env through batched
model fields, with a push: a force pulse on the torso through `xfrc_applied`, each step
applying the force times the fraction of the step inside [onset, onset + duration), so the
delivered impulse is exactly force x duration whatever its alignment with the 2 ms steps.
Outcomes are latched inside jit (`checks`), a failed rollout is frozen where it failed, and
capture statistics are accumulated per landing (`statistics`). `step` takes a residual action
on the joint targets, so `gaitlab.sim.mjx.brax_env` wraps it as a brax env."""

import functools

import flax.struct
import jax
import jax.numpy as jnp
import mujoco
from mujoco import mjx

from gaitlab.core import footstep, lipm
from gaitlab.humanoid import controller, estimate, gait, robot
from gaitlab.humanoid.balance import balance_command
from gaitlab.humanoid.params import ControllerParams
from gaitlab.sim import outcomes
from gaitlab.sim.mjx import checks as mjx_checks
from gaitlab.sim.mjx import scene as mjx_scene
from gaitlab.sim.mjx import statistics as mjx_stats
from gaitlab.sim.mjx import stones
from gaitlab.sim.mjx.inputs import MjxInputs
from gaitlab.sim.mjx.scene import MjxConfig
from gaitlab.terrain import Layout

# The mjx.Data fields a step reads or the controller reads next tick (sensordata); the rest are
# recomputed from these by every mjx.step.
_STATE_FIELDS = (
    "time",
    "qpos",
    "qvel",
    "act",
    "qacc_warmstart",
    "ctrl",
    "xfrc_applied",
    "sensordata",
)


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
    stats: mjx_stats.CaptureStats


def torso_push(d: mjx.Data, k_stones: int, force_n: jax.Array) -> jax.Array:
    """xfrc_applied (nbody, 6): the force force_n (3,) [N] on the torso, nothing else."""
    return jnp.zeros_like(d.xfrc_applied).at[mjx_scene.ids(k_stones).torso, :3].set(force_n)


def freeze_failed(running: jax.Array, d_new: mjx.Data, d: mjx.Data) -> mjx.Data:
    """d_new, or where not `running` (a bool scalar) the state mjx.step reads kept at d.

    Only _STATE_FIELDS are frozen: the rest of d_new is derived from them anew each step, and
    a failed rollout's derived fields are never read (a where over every field of mjx.Data
    would move the whole Data through memory each step).
    """
    return d_new.replace(
        **{f: jnp.where(running, getattr(d_new, f), getattr(d, f)) for f in _STATE_FIELDS}
    )


def init(
    cfg: MjxConfig, m: mjx.Model, d_template: mjx.Data, env: MjxInputs, params: ControllerParams
) -> Carry:
    """The rollout's state before its first tick (env's initial state, forward kinematics)."""
    dtype = d_template.qpos.dtype
    params = params.replace(strategy=env.strategy)
    d0 = mjx.forward(
        m,
        d_template.replace(
            qpos=env.qpos0, qvel=env.qvel0, ctrl=env.qpos0[jnp.asarray(robot.ACT_QPOS_ADR)]
        ),
    )
    return Carry(
        d=d0,
        st=controller.init_state(d0.sensordata, params, env.footholds),
        cmd=cfg.command(env.step_plan_m),
        outcome=jnp.asarray(outcomes.RUNNING, jnp.int32),
        failure_time_s=jnp.asarray(jnp.nan, dtype),
        stats=mjx_stats.CaptureStats.zeros(dtype),
    )


# The parts of `step`, each under a jax.named_scope of this name, in order.
STEP_SCOPES = ("controller", "push", "physics", "failure", "statistics", "freeze")


def step(
    cfg: MjxConfig,
    m: mjx.Model,
    env: MjxInputs,
    params: ControllerParams,
    carry: Carry,
    action: jax.Array,
):
    """One control tick and MJX step: returns (carry, controller telemetry, qpos).

    action (robot.NU,): a residual added to the controller's joint targets [rad] (zeros: the
    controller alone). After a failure the carry stays frozen where it failed.
    """
    ids = mjx_scene.ids(cfg.k_stones)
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
        direction = jnp.stack(
            [jnp.cos(env.push_direction_rad), jnp.sin(env.push_direction_rad), jnp.zeros((), dtype)]
        )
        force = push_fraction(t, dt, env.push_onset_s, env.push_duration_s) * (
            env.push_force_n * direction
        )
        d_in = d.replace(ctrl=ctrl + action, xfrc_applied=torso_push(d, cfg.k_stones, force))
    with jax.named_scope("physics"):
        d_new = mjx.step(m, d_in)

    alive = out == outcomes.RUNNING
    with jax.named_scope("failure"):
        new_out, new_fail = out, fail_t
        for code, event in mjx_checks.failure_events(env, d_new, ids):
            new_out, new_fail = outcomes.latch(new_out, new_fail, code, event, d_new.time)
    with jax.named_scope("statistics"):
        stats = mjx_stats.update(m, env, ids, st, tel, stats, d, d_new, alive, t, dt)
    with jax.named_scope("freeze"):
        keep = new_out == outcomes.RUNNING
        d_kept = freeze_failed(keep, d_new, d)
        st_kept = jax.tree_util.tree_map(lambda x, y: jnp.where(keep, x, y), st_new, st)
    carry = Carry(
        d=d_kept, st=st_kept, cmd=cmd, outcome=new_out, failure_time_s=new_fail, stats=stats
    )
    return carry, tel, d_kept.qpos


# The angular impulse ratios need a commanded impulse of at least this much [N m s]: over the
# few ticks of a smaller command the body's own momentum changes (0.1-1 N m s after a push)
# outweigh it, and the ratio says nothing about the drive.
RATIO_MIN_IMPULSE_NMS = 1.0


def _ratio(realized, commanded):
    """realized / commanded, NaN where less than RATIO_MIN_IMPULSE_NMS was commanded (a
    statistic that does not apply; the per-cell means skip it)."""
    enough = commanded >= RATIO_MIN_IMPULSE_NMS
    return jnp.where(enough, realized / jnp.where(enough, commanded, 1.0), jnp.nan)


def final_sole_x_m(carry: Carry, k_stones: int) -> jax.Array:
    """() x of the rearmost sole centre at the end of a rollout [m]."""
    ankles = carry.d.site_xpos[jnp.asarray(mjx_scene.ids(k_stones).ankle_sites)]
    return jnp.min(ankles[:, 0]) + float(robot.SOLE_CENTER_M[0])


def results(cfg: MjxConfig, env: MjxInputs, carry: Carry) -> dict:
    """The result columns (dict of scalars) of a rollout that ended in `carry`.

    The angular impulse columns (statistics.CaptureStats): commanded_angular_impulse_nms, the
    integral of the COG torque's size over the ticks it is commanded [N m s];
    realized_angular_impulse_nms, the change of the robot's angular momentum about its COM
    over those ticks, less the push's moment, projected on the commanded direction (sign
    kept); angular_impulse_ratio, their ratio (NaN below RATIO_MIN_IMPULSE_NMS commanded);
    drive_angular_impulse_nms and drive_impulse_ratio, the same for the part of the momentum
    that the arm and waist joints' velocities carry; commanded_angular_impulse_{x,y}_nms and
    drive_angular_impulse_{x,y}_nms, the commanded and the drive's impulse per world axis
    (signed).

    With a goal (env.goal_x_m), a rollout upright at the end whose rearmost sole centre is short
    of the goal is INCOMPLETE, failed at the end of the episode."""
    s = carry.stats
    first = s.landing_xy_m[0]
    outcome, failure_time_s = carry.outcome, carry.failure_time_s
    rear_x = final_sole_x_m(carry, cfg.k_stones)
    if env.goal_x_m is not None:
        outcome, failure_time_s = outcomes.latch(
            outcome, failure_time_s, outcomes.INCOMPLETE, rear_x < env.goal_x_m, carry.d.time
        )
    result = dict(
        outcome=outcomes.finish(outcome),
        failure_time_s=failure_time_s,
        steps_done=carry.st.gait.steps_done,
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
        commanded_angular_impulse_nms=s.commanded_impulse_nms,
        realized_angular_impulse_nms=s.realized_impulse_nms,
        angular_impulse_ratio=_ratio(s.realized_impulse_nms, s.commanded_impulse_nms),
        drive_angular_impulse_nms=s.drive_impulse_nms,
        drive_impulse_ratio=_ratio(s.drive_impulse_nms, s.commanded_impulse_nms),
        commanded_angular_impulse_x_nms=s.commanded_impulse_xy_nms[0],
        commanded_angular_impulse_y_nms=s.commanded_impulse_xy_nms[1],
        drive_angular_impulse_x_nms=s.drive_impulse_xy_nms[0],
        drive_angular_impulse_y_nms=s.drive_impulse_xy_nms[1],
        contact_ticks=s.contact_ticks,
        contacts_dropped_at_cap=s.contacts_dropped,
        landings_on_stone=s.landings_on_stone,
        landings_all_corners_on_stone=s.landings_all_corners_on_stone,
        max_landing_tilt_error_rad=s.max_landing_tilt_error_rad,
        final_sole_x_m=rear_x,
        env_steps=jnp.asarray(cfg.n_ticks, jnp.int32),
    )
    for i, label in enumerate(footstep.CASE_LABELS):
        result[f"case_counts_{label}"] = s.case_counts[i]
    return result


def rollout(
    cfg: MjxConfig,
    m: mjx.Model,
    d_template: mjx.Data,
    env: MjxInputs,
    params: ControllerParams,
    record_every: int = 0,
):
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
        carry, _ = jax.lax.scan(
            lambda c, x: (tick(c, x)[0], None), carry0, None, length=cfg.n_ticks
        )
        trace = None
    return results(cfg, env, carry), trace


def batched_rollout(
    cfg: MjxConfig, layouts: Layout, params: ControllerParams, record_every: int = 0
):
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
