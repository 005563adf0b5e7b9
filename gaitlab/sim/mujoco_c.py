"""The MuJoCo C reference loop: the jitted controller tick stepping MuJoCo C from Python, one
robot, for long single runs on a CPU and as the reference the MJX rollout is checked against."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from gaitlab.humanoid import controller, gait, robot
from gaitlab.humanoid.footholds import Footholds
from gaitlab.humanoid.params import ControllerParams
from gaitlab.sim import outcomes

FALL_PELVIS_HEIGHT_M = 0.6
FALL_TILT_RAD = 0.5


def outcome_now(qpos, pelvis_up_z, finite, xp=jnp):
    """Outcome code of the current state (before latching): NaN, fell, or success so far.

    Args: qpos (NQ,); pelvis_up_z: z component of the pelvis z axis (cos of its tilt);
    finite: whether the whole state is finite.
    """
    fell = (qpos[2] < FALL_PELVIS_HEIGHT_M) | (pelvis_up_z < np.cos(FALL_TILT_RAD))
    return xp.where(
        xp.logical_not(finite), outcomes.NAN, xp.where(fell, outcomes.TIPPED, outcomes.SUCCESS)
    )


def pelvis_up_z(quat):
    # z component of the pelvis z axis in the world: 1 - 2 (x^2 + y^2).
    return 1.0 - 2.0 * (quat[1] ** 2 + quat[2] ** 2)


@functools.cache
def jit_tick(dt_s: float):
    return jax.jit(functools.partial(controller.tick, dt_s=dt_s))


def rollout_c(
    model: mujoco.MjModel,
    qpos: np.ndarray,
    qvel: np.ndarray,
    command: gait.Command,
    footholds: Footholds,
    params: ControllerParams,
    n_ticks: int,
    record_every: int = 5,
) -> dict:
    """Run the jitted controller tick on MuJoCo C. Returns a dict of numpy arrays:
    outcome, fail_time_s, steps_done, time_s (T,), qpos (T, NQ) and each Telemetry field
    (T, ...)."""
    d = mujoco.MjData(model)
    d.qpos[:], d.qvel[:] = qpos, qvel
    d.ctrl[:] = qpos[robot.ACT_QPOS_ADR]
    mujoco.mj_forward(model, d)
    dt = float(model.opt.timestep)
    tick = jit_tick(dt)
    dtype = jnp.float32
    st = controller.init_state(jnp.asarray(d.sensordata, dtype), params, footholds)
    outcome, fail_t, rec, times, qposes = outcomes.SUCCESS, np.inf, [], [], []
    for k in range(n_ticks):
        ctrl, st, tel = tick(st, jnp.asarray(d.sensordata, dtype), command, footholds, params)
        d.ctrl[:] = np.asarray(ctrl)
        mujoco.mj_step(model, d)
        finite = bool(np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel)))
        now = int(outcome_now(d.qpos, pelvis_up_z(d.qpos[3:7]), finite, xp=np))
        if k % record_every == record_every - 1:
            rec.append(jax.device_get(tel))
            times.append(d.time)
            qposes.append(d.qpos.copy())
        if now != outcomes.SUCCESS:
            outcome, fail_t = now, d.time
            break
    out = {
        f: np.stack([getattr(r, f) for r in rec]) for f in controller.Telemetry.__dataclass_fields__
    }
    out.update(
        outcome=outcome,
        fail_time_s=fail_t,
        steps_done=int(st.gait.steps_done),
        time_s=np.array(times),
        qpos=np.array(qposes),
    )
    return out
