"""Single-robot scenarios on the CPU: MJX through the sweeps' rollout, or MuJoCo C.

The MJX path is `gaitlab.mjx_sim.rollout`, the same jitted rollout as the sweeps and the push
scenarios: a flat-floor scenario runs on one level stone (FLAT_HALF_M) above the pit floor,
seeds batched with vmap. `rollout_c` steps MuJoCo C from Python and calls the same jitted
controller tick; it is the fast path for long single runs on a CPU.
Outcomes are latched; once a rollout fails its simulator state is frozen, so a NaN never spreads
into later ticks or statistics.
"""

from __future__ import annotations

import functools
import time

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from gaitlab import controller, footstep, gait, mjx_sim, render, robot, scenarios, terrain

FLAT_HALF_M = 20.0   # half size of the level stone a flat-floor scenario runs on in MJX [m]


def flat_layout() -> terrain.Layout:
    """The flat floor as one level stone around the origin (top at z = 0)."""
    return terrain.make_layout([[0.0, 0.0, 0.0]], [[FLAT_HALF_M, FLAT_HALF_M, 0.2]], k_stones=1)


def flat_config(sc: scenarios.Scenario) -> mjx_sim.MjxConfig:
    """MJX configuration of a flat-floor scenario (standing: a walk of no steps)."""
    steps = sc.num_steps if sc.mode == gait.MODE_STEP else 0
    return mjx_sim.MjxConfig(k_stones=1, m_max=1, n_max=8, episode_s=sc.duration_s,
                             step_length_m=sc.step_length_m, num_steps=steps)


def _pelvis_up_z(quat):
    # z component of the pelvis z axis in the world: 1 - 2 (x^2 + y^2).
    return 1.0 - 2.0 * (quat[1] ** 2 + quat[2] ** 2)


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
    st = controller.init_state(jnp.asarray(d.sensordata, dtype), params, footholds)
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


def flat_model() -> mujoco.MjModel:
    """MuJoCo C model of the flat-floor scenarios: the MJX scene with its stone in place."""
    return render.scene_model(flat_layout())


def run_scenario(name: str, seeds: int, strategy: str = "full", sim: str = "mjx", record_every: int = 5,
                 log=print) -> list[dict]:
    """Run a named flat-floor scenario for seeds 0..seeds-1; print and return each seed's result
    dict (Telemetry fields, time_s, qpos every record_every ticks; outcome, fail_time_s,
    steps_done)."""
    sc = scenarios.get(name)
    cfg = flat_config(sc)
    layout = flat_layout()
    t0 = time.perf_counter()
    results = []
    if sim == "c":
        model = flat_model()
        params = scenarios.default_params(strategy)
        footholds = mjx_sim.footholds_for(layout, cfg)
        for s in range(seeds):
            q, v = scenarios.initial_state(s)
            r = rollout_c(model, scenarios.settle_height(model, q), v, sc.command(), footholds,
                          params, cfg.n_ticks, record_every)
            r["outcome"] = scenarios.final_outcome(r["outcome"], r["steps_done"], sc)
            results.append(r)
            _log_seed(log, s, r)
    elif sim == "mjx":
        code = int(footstep.strategy_from_name(strategy))
        envs = [mjx_sim.env_inputs(layout, cfg, code, 0.0, 0.0, 0.0, 0.0, s) for s in range(seeds)]
        fn = mjx_sim.batched_rollout(cfg, terrain.stack_layouts([layout] * seeds),
                                     scenarios.default_params(strategy), record_every)
        res, (tel, qpos) = jax.device_get(fn(mjx_sim.stack_inputs(envs)))
        times = record_every * robot.TIMESTEP_S * np.arange(1, qpos.shape[1] + 1)
        for s in range(seeds):
            r = {f: np.asarray(getattr(tel, f)[s]) for f in controller.Telemetry.__dataclass_fields__}
            r.update(outcome=scenarios.final_outcome(int(res["outcome"][s]), int(res["steps_done"][s]), sc),
                     fail_time_s=float(res["failure_time_s"][s]), steps_done=int(res["steps_done"][s]),
                     time_s=times, qpos=np.asarray(qpos[s]))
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
