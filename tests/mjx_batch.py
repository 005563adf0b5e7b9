"""The batch of MJX rollouts that the MJX tests check, compiled once per test process
(functools.cache; conftest.SHARED_PROGRAMS runs the files that use it in one worker):

- push rollouts with the map's controller, each built for one check of tests/test_push.py
  (impulse, outcome codes, statistics, MJX against MuJoCo C), two of them stepped again
  through the brax env by tests/test_brax_env.py;
- paper-ditch's pushes with its own controller preset (tests/test_paper_ditch_long.py, the long
  step across a narrow ditch; tests/test_angular_impulse.py, the impulses replayed in MuJoCo C):
  `full` pushed with the paper's push (scaled by mass) at EARLY_S and LATE_S in front of a GAP_M
  ditch, and the scenario's own case (that push at 1.2 s in front of the paper's 0.35 m ditch).

All on paper-ditch's scene (CFG: 2 stones, 4 regions of 8 rows, 5 s), each rollout with its own
ControllerParams (vmapped, so both presets share the program), every tick recorded; and the
same program again on a batch of copies of rollout ALONE (batch independence). Each rollout's
controller tick at PROBE_TICK is kept (Probe) for tests/test_controller.py's check that the
batched tick equals the tick alone."""

import functools
import math

import flax.struct
import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from gaitlab import terrain
from gaitlab.core import footstep
from gaitlab.humanoid import controller, gait, robot, start_state
from gaitlab.humanoid.params import ControllerParams
from gaitlab.humanoid.support import reachable_regions
from gaitlab.scenarios import push, runner
from gaitlab.sim.mjx import inputs as mjx_inputs
from gaitlab.sim.mjx import rollout as mjx_rollout
from gaitlab.sim.mjx import scene as mjx_scene
from gaitlab.sim.mjx import stones

PAPER_DITCH = push.get("paper-ditch")
CFG = PAPER_DITCH.cfg
FULL = int(footstep.Strategy.FULL)
FALL_HEIGHT_M = 3.0  # the impulse rollout starts this high: free fall for 0.78 s
IMPULSE = dict(force_n=300.0, duration_s=0.1, direction_rad=math.radians(30.0), onset_s=0.1)
STATS_PUSH = dict(force_n=250.0, onset_s=0.6)  # during the first swing (0.5-1.1 s)
ALONE = 5  # the rollout that is also run among copies of itself
AGREE = 6  # the unpushed rollout that MuJoCo C runs too
PAPER = (7, 8, 9)  # paper-ditch's pushes: at EARLY_S, at LATE_S, the scenario's own case
GAP_M = 0.15
EARLY_S, LATE_S = 1.2, 1.45
PROBE_TICK = 650  # 1.3 s: the tick whose controller inputs and outputs are kept (Probe)


def layout_pillar():
    """A 2 cm pillar under the origin, between the feet: both feet stand over a gap."""
    return terrain.make_layout(
        [[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]], [[0.01, 0.01, 0.2], [0.5, 0.5, 0.2]], k_stones=2
    )


def layout_wall():
    """Start ground with a tall stone beside the robot, 3 cm from its outermost left body."""
    m = mjx_scene.scene_model(2)
    d = mujoco.MjData(m)
    q, _ = start_state.initial_state(0)
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    feet = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in robot.FOOT_BODIES}
    y_max = max(d.xpos[i][1] for i in range(1, m.nbody) if i not in feet)
    face = y_max + 0.03
    return terrain.make_layout(
        [[0.0, face - 0.36, 0.0], [0.0, face + 0.15, 1.4]],
        [[0.5, 0.35, 0.2], [0.3, 0.15, 0.8]],
        k_stones=2,
    )


def paper_ditch_cases():
    """paper-ditch's three `full` pushes (runner.Case): at EARLY_S and LATE_S in front of a GAP_M
    ditch, and the scenario's own case."""
    sc = PAPER_DITCH
    trials = [
        runner.PushTrial("full", push.PAPER_PUSH_FORCE_N, None, None, onset, GAP_M, 0)
        for onset in (EARLY_S, LATE_S)
    ] + [runner.PushTrial("full")]
    return [t.resolve(sc) for t in trials]


def rollout_items():
    """(layout, MjxInputs, ControllerParams) of each rollout of the batch."""
    ditch = terrain.ditch(0.35, k_stones=2)
    params = ControllerParams.make("full")
    env = lambda lay, strategy=FULL, f=0.0, dur=0.1, direction=0.0, onset=1.0: (  # noqa: E731
        lay,
        mjx_inputs.env_inputs(lay, CFG, strategy, f, dur, direction, onset, seed=0),
        params,
    )
    items = []
    lay, e, p = env(
        ditch,
        f=IMPULSE["force_n"],
        dur=IMPULSE["duration_s"],
        direction=IMPULSE["direction_rad"],
        onset=IMPULSE["onset_s"],
    )
    q = np.array(e.qpos0)
    q[2] += FALL_HEIGHT_M
    items.append((lay, e.replace(qpos0=q), p))  # 0 impulse
    items.append(env(layout_pillar()))  # 1 gap
    items.append(env(ditch, int(footstep.Strategy.NONE), 2000.0, 0.1, math.pi, 0.2))  # 2 tipped
    items.append(env(layout_wall()))  # 3 non-foot
    lay, e, p = env(ditch)
    v = np.array(e.qvel0)
    v[6] = np.nan
    items.append((lay, e.replace(qvel0=v), p))  # 4 NaN
    items.append(env(ditch, FULL, STATS_PUSH["force_n"], 0.1, 0.0, STATS_PUSH["onset_s"]))  # 5
    items.append(env(ditch, f=0.0))  # 6 C
    layouts, envs = runner.case_inputs(PAPER_DITCH, paper_ditch_cases())
    paper_params = PAPER_DITCH.params("full")
    items += [(lay, e, paper_params) for lay, e in zip(layouts, envs)]  # 7, 8, 9
    return items


@flax.struct.dataclass
class Probe:
    """One rollout's controller tick at PROBE_TICK inside the batch: its inputs (the controller
    state, the sensors and the command before it) and its outputs (the joint targets and the
    state after it), so that a test can run the tick alone on the same inputs."""

    st: controller.ControllerState
    sensordata: jax.Array
    cmd: gait.Command
    ctrl: jax.Array
    st_after: controller.ControllerState


@functools.cache
def _compiled():
    """jit(vmap(one)) over (model, inputs, params): results (B,), Telemetry (B, T, ...), the
    per-tick record (B, T, ...) and the Probe (B, ...) of every rollout."""
    mc = CFG.model()
    template = mjx.put_data(mc, mujoco.MjData(mc))
    torso = mjx_scene.ids(CFG.k_stones).torso
    zero = jnp.zeros(robot.NU, jnp.float32)
    _, in_axes = stones.randomize(
        mjx.put_model(mc), terrain.stack_layouts([terrain.ditch(0.3, k_stones=CFG.k_stones)])
    )

    def one(m_env, env, params):
        def tick(c_probe, i):
            c, probe = c_probe
            before = dict(time_s=c.d.time, qpos=c.d.qpos, qvel=c.d.qvel, outcome=c.outcome)
            new, tel, qpos = mjx_rollout.step(CFG, m_env, env, params, c, zero)
            probe = jax.tree_util.tree_map(
                lambda x, kept: jnp.where(i == PROBE_TICK, x, kept),
                Probe(c.st, c.d.sensordata, c.cmd, new.d.ctrl, new.st),
                probe,
            )
            force = new.d.xfrc_applied[torso, :3]
            # the regions kept since lift-off against those of the support foot now
            fresh = reachable_regions(new.st.gait, env.footholds, params)
            kept = jnp.all(fresh.vertices_m == new.st.reachable.vertices_m) & jnp.all(
                fresh.count == new.st.reachable.count
            )
            rec = dict(before, qpos_after=qpos, push_force_n=force, reachable_kept=kept)
            return (new, probe), (tel, rec)

        carry = mjx_rollout.init(CFG, m_env, template, env, params)
        probe = Probe(carry.st, carry.d.sensordata, carry.cmd, carry.d.ctrl, carry.st)
        (carry, probe), (tel, rec) = jax.lax.scan(tick, (carry, probe), jnp.arange(CFG.n_ticks))
        return mjx_rollout.results(CFG, env, carry), tel, rec, probe

    return jax.jit(jax.vmap(one, in_axes=(in_axes, 0, 0)))


def rollout_batch(items):
    """(results, Telemetry, record, Probe) of the items' rollouts, as numpy: results the
    rollouts table's columns (B,); Telemetry each field (B, T, ...); record time_s, qpos, qvel,
    outcome (the state before each tick), qpos_after (after it), push_force_n (the tick's
    force on the torso) and reachable_kept (the controller's reachable regions after the tick
    equal those recomputed from its gait state), each (B, T, ...); Probe each field (B, ...)."""
    model, _ = stones.randomize(
        mjx.put_model(CFG.model()), terrain.stack_layouts([lay for lay, _, _ in items])
    )
    stack = lambda xs: jax.tree_util.tree_map(lambda *x: jnp.stack(x), *xs)  # noqa: E731
    res, tel, rec, probe = jax.device_get(
        _compiled()(
            model,
            mjx_inputs.stack_inputs([e for _, e, _ in items]),
            stack([p for _, _, p in items]),
        )
    )
    return (
        {k: np.asarray(v) for k, v in res.items()},
        tel,
        {k: np.asarray(v) for k, v in rec.items()},
        probe,
    )


@functools.cache
def batch():
    """(items, mixed, copies): rollout_items(), and rollout_batch of them all and of as many
    copies of items[ALONE]."""
    items = rollout_items()
    return items, rollout_batch(items), rollout_batch([items[ALONE]] * len(items))


def paper_ditch():
    """(scenario, cases, results, records) of paper-ditch's three pushes (PAPER): results the
    rollouts table's columns, each (3,); records one dict per case of per-tick arrays (T, ...):
    the state before the tick (time_s, qpos, qvel, outcome), the tick's COG torque
    (cog_torque_nm, (T, 2)), push force on the torso (push_force_n, (T, 3)), gait phase and
    landings so far (steps_done)."""
    _, (res, tel, rec, _), _ = batch()
    rows = list(PAPER)
    results = {k: v[rows] for k, v in res.items()}
    records = [
        dict(
            {k: rec[k][i] for k in ("time_s", "qpos", "qvel", "outcome", "push_force_n")},
            cog_torque_nm=np.asarray(tel.cog_torque_nm[i]),
            phase=np.asarray(tel.phase[i]),
            steps_done=np.asarray(tel.steps_done[i]),
        )
        for i in rows
    ]
    return PAPER_DITCH, paper_ditch_cases(), results, records
