"""Single-robot rollouts on the CPU: MJX (lax.scan, vmappable) and MuJoCo C, same controller.

`rollout_mjx` is one pure function of (model, initial data, controller state) -> result; vmap
it over seeds at the edge. `rollout_c` steps MuJoCo C from Python and calls the same jitted
controller tick; it is the fast path for long single runs on a CPU.
Outcomes are latched with `where`; once a rollout fails its simulator state is frozen, so a NaN
never spreads into later ticks or statistics.
"""

from __future__ import annotations

import functools
import time

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct
from mujoco import mjx

from gaitlab import controller, estimate, gait, robot, scenarios


@struct.dataclass
class RolloutResult:
    """outcome (), fail_time_s () (inf if none), steps_done (), telemetry (Telemetry with a
    leading time axis, every `record_every` ticks), qpos (T, NQ) at the same ticks."""

    outcome: jnp.ndarray
    fail_time_s: jnp.ndarray
    steps_done: jnp.ndarray
    telemetry: controller.Telemetry
    qpos: jnp.ndarray


def _pelvis_up_z(quat):
    # z component of the pelvis z axis in the world: 1 - 2 (x^2 + y^2).
    return 1.0 - 2.0 * (quat[1] ** 2 + quat[2] ** 2)


def rollout_mjx(m: mjx.Model, d0: mjx.Data, command: gait.Command, footholds: controller.Footholds,
                params: controller.ControllerParams, n_ticks: int, record_every: int = 5) -> RolloutResult:
    """Run the controller on MJX for n_ticks (static) control ticks of one simulator step each."""
    dt = float(m.opt.timestep)
    state0 = controller.init_state(d0.sensordata, params)
    n_outer = n_ticks // record_every

    def one_tick(carry, _):
        d, st, outcome, fail_t = carry
        ctrl, st_new, tel = controller.tick(st, d.sensordata, command, footholds, params, dt)
        d_new = mjx.step(m, d.replace(ctrl=ctrl))
        finite = jnp.all(jnp.isfinite(d_new.qpos)) & jnp.all(jnp.isfinite(d_new.qvel))
        now = scenarios.outcome_now(d_new.qpos, _pelvis_up_z(d_new.qpos[3:7]), finite)
        alive = outcome == scenarios.OUTCOME_SUCCESS
        outcome = jnp.where(alive, now, outcome)
        fail_t = jnp.where(alive & (now != scenarios.OUTCOME_SUCCESS), d_new.time, fail_t)
        keep = outcome == scenarios.OUTCOME_SUCCESS
        d = jax.tree_util.tree_map(lambda a, b: jnp.where(keep, a, b), d_new, d)
        st = jax.tree_util.tree_map(lambda a, b: jnp.where(keep, a, b), st_new, st)
        return (d, st, outcome, fail_t), tel

    def outer(carry, _):
        carry, tels = jax.lax.scan(one_tick, carry, None, length=record_every)
        return carry, (jax.tree_util.tree_map(lambda x: x[-1], tels), carry[0].qpos)

    carry0 = (d0, state0, jnp.int32(scenarios.OUTCOME_SUCCESS), jnp.asarray(jnp.inf, d0.qpos.dtype))
    (d, st, outcome, fail_t), (tel, qpos) = jax.lax.scan(outer, carry0, None, length=n_outer)
    return RolloutResult(outcome=outcome, fail_time_s=fail_t, steps_done=st.gait.steps_done,
                         telemetry=tel, qpos=qpos)


def mjx_initial_data(m_c: mujoco.MjModel, m: mjx.Model, qpos: np.ndarray, qvel: np.ndarray) -> mjx.Data:
    """MJX data at (qpos, qvel) with sensors evaluated (mj_forward in MuJoCo C, then put)."""
    d = mujoco.MjData(m_c)
    d.qpos[:], d.qvel[:] = qpos, qvel
    d.ctrl[:] = qpos[robot.ACT_QPOS_ADR]
    mujoco.mj_forward(m_c, d)
    return mjx.put_data(m_c, d)


@functools.lru_cache(maxsize=None)
def _jit_tick(dt_s: float):
    return jax.jit(functools.partial(controller.tick, dt_s=dt_s))


def rollout_c(model: mujoco.MjModel, qpos: np.ndarray, qvel: np.ndarray, command: gait.Command,
              footholds: controller.Footholds, params: controller.ControllerParams, n_ticks: int,
              record_every: int = 5) -> dict:
    """Run the jitted controller tick on MuJoCo C. Returns a dict of numpy arrays:
    outcome, fail_time_s, steps_done, time_s (T,), qpos (T, NQ) and each Telemetry field (T, ...)."""
    d = mujoco.MjData(model)
    d.qpos[:], d.qvel[:] = qpos, qvel
    d.ctrl[:] = qpos[robot.ACT_QPOS_ADR]
    mujoco.mj_forward(model, d)
    dt = float(model.opt.timestep)
    tick = _jit_tick(dt)
    dtype = jnp.float32
    st = controller.init_state(jnp.asarray(d.sensordata, dtype), params)
    outcome, fail_t, rec, times, qposes = scenarios.OUTCOME_SUCCESS, np.inf, [], [], []
    for k in range(n_ticks):
        ctrl, st, tel = tick(st, jnp.asarray(d.sensordata, dtype), command, footholds, params)
        d.ctrl[:] = np.asarray(ctrl)
        mujoco.mj_step(model, d)
        finite = bool(np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel)))
        now = int(scenarios.outcome_now(d.qpos, _pelvis_up_z(d.qpos[3:7]), finite, xp=np))
        if k % record_every == record_every - 1:
            rec.append(jax.device_get(tel))
            times.append(d.time)
            qposes.append(d.qpos.copy())
        if now != scenarios.OUTCOME_SUCCESS:
            outcome, fail_t = now, d.time
            break
    out = {f: np.stack([getattr(r, f) for r in rec]) for f in controller.Telemetry.__dataclass_fields__}
    out.update(outcome=outcome, fail_time_s=fail_t, steps_done=int(st.gait.steps_done),
               time_s=np.array(times), qpos=np.array(qposes))
    return out


def run_scenario(name: str, seeds: int, strategy: str = "full", sim: str = "mjx", record_every: int = 5,
                 log=print) -> list[dict]:
    """Run a named scenario for seeds 0..seeds-1; print and return each seed's result dict."""
    sc = scenarios.get(name)
    model = scenarios.flat_model()
    params = scenarios.default_params(strategy)
    footholds = controller.Footholds.flat()
    command = sc.command()
    n_ticks = int(round(sc.duration_s / model.opt.timestep))
    inits = [scenarios.initial_state(s) for s in range(seeds)]
    inits = [(scenarios.settle_height(model, q), v) for q, v in inits]
    results = []
    t0 = time.perf_counter()
    if sim == "c":
        for s, (q, v) in enumerate(inits):
            r = rollout_c(model, q, v, command, footholds, params, n_ticks, record_every)
            r["outcome"] = scenarios.final_outcome(r["outcome"], r["steps_done"], sc)
            results.append(r)
            _log_seed(log, s, r)
    elif sim == "mjx":
        m = mjx.put_model(model)
        d0 = [mjx_initial_data(model, m, q, v) for q, v in inits]
        batch = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *d0)
        fn = jax.jit(jax.vmap(lambda d: rollout_mjx(m, d, command, footholds, params, n_ticks, record_every)))
        res = jax.device_get(fn(batch))
        dt_rec = record_every * float(model.opt.timestep)
        for s in range(seeds):
            r = {f: getattr(res.telemetry, f)[s] for f in controller.Telemetry.__dataclass_fields__}
            r.update(outcome=scenarios.final_outcome(int(res.outcome[s]), int(res.steps_done[s]), sc),
                     fail_time_s=float(res.fail_time_s[s]), steps_done=int(res.steps_done[s]),
                     time_s=dt_rec * np.arange(1, res.qpos.shape[1] + 1), qpos=res.qpos[s])
            results.append(r)
            _log_seed(log, s, r)
    else:
        raise ValueError(f"sim: unknown {sim!r}; expected one of c, mjx")
    ok = sum(r["outcome"] == scenarios.OUTCOME_SUCCESS for r in results)
    log(f"scenario {name}, strategy {strategy}, sim {sim}: {sc.duration_s:.1f} s each, "
        f"wall {time.perf_counter() - t0:.1f} s")
    log(f"outcomes: success {ok}/{seeds}")
    return results


def _log_seed(log, seed, r):
    fail = "" if not np.isfinite(r["fail_time_s"]) else f" at {r['fail_time_s']:.2f} s"
    log(f"seed {seed:3d}: {scenarios.OUTCOME_NAMES[r['outcome']]}{fail}, steps {r['steps_done']}")


def plot_result(r: dict, path: str, title: str = "") -> None:
    """Time-series figure of one rollout: COM, CP, desired and measured ZMP and footsteps in x and
    y; phase, step time left and the COG torque; vertical foot loads."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = r["time_s"]
    fig, ax = plt.subplots(4, 1, figsize=(11, 11), sharex=True)
    for i, axis in enumerate("xy"):
        a = ax[i]
        a.plot(t, r["com_m"][:, i], label="COM")
        a.plot(t, r["cp_m"][:, i], label="CP")
        a.plot(t, r["zmp_des_m"][:, i], label="ZMP desired (Eq. 10, projected)")
        a.plot(t, r["zmp_meas_m"][:, i], label="ZMP measured", alpha=0.6)
        ss = r["phase"] == gait.PHASE_SINGLE
        a.plot(t[ss], r["landing_m"][ss, i], ".", ms=2, label="swing landing target (ankle)")
        a.set_ylabel(f"{axis} [m]")
        a.grid(True)
        a.legend(loc="upper left", fontsize=7)
    ax[2].plot(t, r["time_to_land_s"], label="time to landing [s]")
    ax[2].plot(t, r["phase"] * 0.1, label="phase / 10 (0 stand, 1 double, 2 single)")
    ax[2].plot(t, r["cog_torque_nm"][:, 0] / 1000.0, label="COG torque x [kN m]")
    ax[2].plot(t, r["cog_torque_nm"][:, 1] / 1000.0, label="COG torque y [kN m]")
    ax[2].grid(True)
    ax[2].legend(loc="upper left", fontsize=7)
    ax[3].plot(t, r["foot_force_n"][:, 0], label="left foot load [N]")
    ax[3].plot(t, r["foot_force_n"][:, 1], label="right foot load [N]")
    ax[3].set_xlabel("time [s]")
    ax[3].grid(True)
    ax[3].legend(loc="upper left", fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
