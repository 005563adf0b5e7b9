"""Benchmark of the MJX pipeline against raw MJX on the same device (`gaitlab bench step`).

For each configuration (batch size, stone count K, Newton iterations, contact cap), in one
process: (a) raw `mjx.step` of the same scene (robot, pit floor, K stones per env, same contact
caps and solver) along the pipeline's trajectory (its controls and push replayed, failed
rollouts frozen as it freezes them), returning the state and the model's sensor data; (a0) the
same returning the state only, so that XLA drops the sensors, which nothing reads then; (b)
the controller tick alone on the sensor data of that trajectory; (c) the full rollout step of
`gaitlab.sim.mjx.rollout` (controller, physics, push, outcome tracking, statistics).
Throughput in env-steps/s, compile time, device memory of each compiled function.

The configurations: every batch size at the base (K, iterations, cap), then each other K,
iteration count and cap at the base batch; every env runs one footstep strategy (full by
default: `--strategy none` times the pipeline without the step modification's math). The
base configuration compiles alone, so its compile times are clean; the others compile
concurrently, each in a process of its own (their tracing is Python: threads would take turns
at it), which saves device time but inflates their compile times (`compile_concurrent` in the
row). Nothing is timed while a compile runs: the host that compiles is the one that drives the
device's loops (on a CPU, the one that computes), so the processes time their rows one by one
once all have compiled.
"""

import dataclasses
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from gaitlab import terrain
from gaitlab.core import footstep
from gaitlab.humanoid import controller, robot
from gaitlab.sim import outcomes
from gaitlab.sim.mjx import inputs as mjx_inputs
from gaitlab.sim.mjx import rollout as mjx_rollout
from gaitlab.sim.mjx import scene as mjx_scene
from gaitlab.sim.mjx import stones
from gaitlab.sim.mjx.inputs import MjxInputs
from gaitlab.sim.mjx.scene import MjxConfig
from gaitlab.sweep import backend_mjx, spec

BASE_BATCH, BASE_STONES = 16384, 16
# Each function is timed from the state a rollout reached WARMUP_S into the episode, just
# before its first lift-off (0.5 s), over one gait cycle by default (N_STEPS: the lift-off, the
# push at PUSH_ONSET_S, the footstep decisions of single support, the landing, double support),
# the envs pushed as a sweep's are: the controller's rare branches (the reachable regions at a
# lift-off, the double support's hull; batch_cond) run on the ticks where some env takes them.
WARMUP_S, N_STEPS, PUSH_ONSET_S, PUSH_MAX_N = 0.45, 400, 0.6, 900.0
# (a) and (b) replay (c)'s trajectory: their final qpos and controls should agree with its. An
# env's replay ended apart above this [m, rad]; the bench warns when most did (each row holds
# the largest and median differences and the count apart, replay_qpos_* and replay_ctrl_*).
REPLAY_TOLERANCE = 1e-3


@dataclasses.dataclass(frozen=True)
class Config:
    batch: int
    stones: int = BASE_STONES
    solver_iterations: int = mjx_scene.SOLVER_ITERATIONS
    contact_cap: int = mjx_scene.CONTACT_CAP  # max_contact_points = max_geom_pairs; -1: none
    strategy: str = "full"  # footstep.STRATEGY_NAMES, the same in every env
    ls_iterations: int = mjx_scene.LS_ITERATIONS
    # A sweep spec's [controller] table, (field, value) pairs replacing ControllerParams'
    # defaults (e.g. the force-gap map's lift-off hold and reach limit); (): the defaults.
    controller: tuple[tuple[str, float], ...] = ()


def base_from_spec(path) -> dict:
    """The Config fields a sweep spec sets ([mjx]: stones, caps, Newton and line-search
    iterations; [controller]), to time the pipeline as that sweep runs it. ValueError, naming
    the field, for a spec bench step cannot time."""

    s = spec.load(path)
    if s.sim != "mjx":
        raise ValueError(
            f'{path}: sim = {s.sim!r}; bench step times the MJX pipeline (sim = "mjx")'
        )
    backend_mjx.check_spec(s)
    cfg = backend_mjx.config_for(s)
    if cfg.max_contact_points != cfg.max_geom_pairs:
        raise ValueError(
            f"{path}: mjx.max_contact_points ({cfg.max_contact_points}) and "
            f"mjx.max_geom_pairs ({cfg.max_geom_pairs}) differ; bench step's "
            "contact cap sets both"
        )
    return dict(
        stones=cfg.k_stones,
        solver_iterations=cfg.solver_iterations,
        ls_iterations=cfg.ls_iterations,
        contact_cap=cfg.max_contact_points,
        controller=s.controller,
    )


def configs(
    batches,
    stone_counts=(),
    iterations=(),
    caps=(),
    base_batch=BASE_BATCH,
    strategy="full",
    **base_fields,
):
    """The benchmark's configurations: the batch sweep at the base, then one axis at a time.
    base_fields: other Config fields of the base (e.g. base_from_spec's)."""
    # ValueError naming the field: an unknown strategy, controller values that do not fit.
    backend_mjx.controller_params(base_fields.get("controller", ()), strategy)
    base = Config(base_batch, strategy=strategy, **base_fields)
    out = [dataclasses.replace(base, batch=b) for b in batches]
    out += [dataclasses.replace(base, stones=k) for k in stone_counts]
    out += [dataclasses.replace(base, solver_iterations=i) for i in iterations]
    out += [dataclasses.replace(base, contact_cap=c) for c in caps]
    return list(dict.fromkeys(out))  # unique, in order


def _layouts(k_stones: int, batch: int):
    n_stones = max(1, min(k_stones - 1, 6))
    lay = terrain.stone_path(0.2, k_stones=k_stones, n_stones=n_stones)
    return lay, terrain.stack_layouts([lay] * batch)


def _env_inputs(lay, cfg: MjxConfig, batch: int, strategy: str) -> MjxInputs:
    """One rollout per env, as in a sweep's batch: one strategy, a forward push at
    PUSH_ONSET_S of a force spread over [0, PUSH_MAX_N) across the batch, seed = env index."""
    shared = mjx_inputs.layout_inputs(lay, cfg)
    code = int(footstep.strategy_from_name(strategy))
    forces = np.linspace(0.0, PUSH_MAX_N, batch, endpoint=False)
    return mjx_inputs.stack_inputs(
        [
            mjx_inputs.rollout_inputs(shared, cfg, code, float(f), 0.1, 0.0, PUSH_ONSET_S, seed=i)
            for i, f in enumerate(forces)
        ]
    )


def functions(c: Config, n_steps: int):
    """{name: (jitted fn, args)} of (a) raw, (a0) raw_state, (b) tick and (c) pipe for one
    configuration, each timed over n_steps from the state the pipeline reached after WARMUP_S."""
    warmup_ticks = round(WARMUP_S / robot.TIMESTEP_S)
    episode_s = (warmup_ticks + n_steps) * robot.TIMESTEP_S
    cfg = MjxConfig(
        k_stones=c.stones,
        episode_s=episode_s,
        max_contact_points=c.contact_cap,
        max_geom_pairs=c.contact_cap,
        solver_iterations=c.solver_iterations,
        ls_iterations=c.ls_iterations,
    )
    params = backend_mjx.controller_params(c.controller, c.strategy)
    mc = cfg.model()
    m = mjx.put_model(mc)
    lay, layouts = _layouts(c.stones, c.batch)
    bm, in_axes = stones.randomize(m, layouts)
    env = _env_inputs(lay, cfg, c.batch, c.strategy)
    d_template = mjx.put_data(mc, mujoco.MjData(mc))
    zero = jnp.zeros(robot.NU, d_template.ctrl.dtype)

    torso = mjx_scene.ids(c.stones).torso

    def steps(m_env, e, carry, n):
        return jax.lax.scan(
            lambda cr, _: (mjx_rollout.step(cfg, m_env, e, params, cr, zero)[0], None),
            carry,
            None,
            length=n,
        )[0]

    def warm_one(m_env, e):
        """The state after WARMUP_S, what the window's n_steps then feed mjx.step (the
        controls, the torso's push force, whether the rollout still runs, else frozen) and the
        sensor data the controller reads at each of them."""
        carry = steps(m_env, e, mjx_rollout.init(cfg, m_env, d_template, e, params), warmup_ticks)

        def record(cr, _):
            sensors = cr.d.sensordata
            cr = mjx_rollout.step(cfg, m_env, e, params, cr, zero)[0]
            return cr, (
                (cr.d.ctrl, cr.d.xfrc_applied[torso, :3], cr.outcome == outcomes.RUNNING),
                sensors,
            )

        return carry, jax.lax.scan(record, carry, None, length=n_steps)[1]

    warm, (replay, sensors) = jax.jit(jax.vmap(warm_one, in_axes=(in_axes, 0)))(bm, env)
    command = cfg.command()

    def raw_end(m_env, d, replay):
        """mjx.step along the pipeline's own trajectory: its controls and push replayed, a
        failed rollout frozen as the pipeline freezes it; the final Data."""

        def body(d, x):
            ctrl, force, running = x
            new = mjx.step(
                m_env, d.replace(ctrl=ctrl, xfrc_applied=mjx_rollout.torso_push(d, c.stones, force))
            )
            return mjx_rollout.freeze_failed(running, new, d), None

        return jax.lax.scan(body, d, replay)[0]

    def raw_one(m_env, d, replay):
        """(a): the final qpos and sensor data. The sensors (the model's subtree COM, velocity
        and momentum, ankle forces and torques, frames, gyro: what a controller reads) are
        part of mjx.step's work; nothing in the step's own state depends on them, so with qpos
        alone returned XLA drops their computation from every step."""
        end = raw_end(m_env, d, replay)
        return end.qpos, end.sensordata

    def raw_state_one(m_env, d, replay):
        """(a0): the final qpos alone: mjx.step without the sensors (see raw_one)."""
        return raw_end(m_env, d, replay).qpos

    def tick_one(st, e, sensors):
        """The controller along the pipeline's sensor data (held sensors would let XLA hoist
        what depends on them alone out of the loop); the last tick's controls are returned, so
        that none of the tick's work is dropped as unused."""
        p = params.replace(strategy=e.strategy)

        def body(carry, s):
            ctrl, st, _ = controller.tick(carry[1], s, command, e.footholds, p)
            return (ctrl, st), None

        (ctrl, _), _ = jax.lax.scan(body, (zero, st), sensors)
        return ctrl

    def pipe_one(m_env, e, carry):
        """The final qpos and controls and whether still running, to check the replays of (a)
        and (b) against, and the rollout's result columns, as a sweep's rollout returns them
        (without them XLA drops the capture statistics, which no other output reads)."""
        end = steps(m_env, e, carry, n_steps)
        return (
            end.d.qpos,
            end.d.ctrl,
            end.outcome == outcomes.RUNNING,
            mjx_rollout.results(cfg, e, end),
        )

    return {
        "raw": (jax.jit(jax.vmap(raw_one, in_axes=(in_axes, 0, 0))), (bm, warm.d, replay)),
        "raw_state": (
            jax.jit(jax.vmap(raw_state_one, in_axes=(in_axes, 0, 0))),
            (bm, warm.d, replay),
        ),
        "tick": (jax.jit(jax.vmap(tick_one)), (warm.st, env, sensors)),
        "pipe": (jax.jit(jax.vmap(pipe_one, in_axes=(in_axes, 0, 0))), (bm, env, warm)),
    }


def _compile(fns, log=None):
    """{name: (compiled, args, compile_s, device bytes)} of functions' output; log(line) after
    each compile, if given."""
    out = {}
    for name, (fn, args) in fns.items():
        t0 = time.perf_counter()
        compiled = fn.lower(*args).compile()
        seconds = time.perf_counter() - t0
        if log is not None:
            log(f"  {name} compiled in {seconds:.1f} s")
        mem = compiled.memory_analysis()
        size = (
            0
            if mem is None
            else int(mem.temp_size_in_bytes + mem.argument_size_in_bytes + mem.output_size_in_bytes)
        )
        out[name] = (compiled, args, seconds, size)
    return out


def time_compiled(compiled, args, repeats):
    """(median seconds of `repeats` calls after a first untimed one, the last output)."""
    out = jax.block_until_ready(compiled(*args))
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = jax.block_until_ready(compiled(*args))
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def time_interleaved(calls: dict, rounds: int) -> dict:
    """{name: seconds of each round} of compiled(*args) for each (compiled, args, ...) in
    `calls`, one call of each per round in turn, so that the host's drift over the rounds
    falls on all alike (A/Bs in one process, results/bench/*.py)."""
    times = {k: [] for k in calls}
    for _ in range(rounds):
        for k, (compiled, args, *_) in calls.items():
            t0 = time.perf_counter()
            jax.block_until_ready(compiled(*args))
            times[k].append(time.perf_counter() - t0)
    return times


def _row(c: Config, fns, n_steps, repeats, concurrent) -> dict:
    timed = {
        name: time_compiled(compiled, args, repeats) for name, (compiled, args, _, _) in fns.items()
    }
    seconds = {name: t for name, (t, _) in timed.items()}
    qpos, ctrl, running = (np.asarray(x) for x in timed["pipe"][1][:3])
    qpos_error = np.max(np.abs(np.asarray(timed["raw"][1][0]) - qpos), axis=-1)
    # The controller replays the pipeline's ticks only while a rollout runs (the pipeline then
    # freezes its state): compared on the rollouts still running at the window's end.
    ctrl_error = np.max(np.abs(np.asarray(timed["tick"][1]) - ctrl), axis=-1)[running]
    steps = c.batch * n_steps
    return dict(
        batch=c.batch,
        stones=c.stones,
        solver_iterations=c.solver_iterations,
        ls_iterations=c.ls_iterations,
        contact_cap=c.contact_cap,
        strategy=c.strategy,
        controller=dict(c.controller),
        n_steps=n_steps,
        raw_steps_per_s=steps / seconds["raw"],
        raw_state_only_steps_per_s=steps / seconds["raw_state"],
        controller_steps_per_s=steps / seconds["tick"],
        pipeline_steps_per_s=steps / seconds["pipe"],
        pipeline_over_raw=seconds["raw"] / seconds["pipe"],
        pipeline_over_raw_state_only=seconds["raw_state"] / seconds["pipe"],
        controller_share=seconds["tick"] / seconds["pipe"],
        compile_s=fns["pipe"][2],
        raw_compile_s=fns["raw"][2],
        controller_compile_s=fns["tick"][2],
        compile_concurrent=concurrent,
        peak_bytes=fns["pipe"][3],
        raw_bytes=fns["raw"][3],
        running_at_end=int(running.sum()),
        **_replay_columns("qpos", qpos_error),
        **_replay_columns("ctrl", ctrl_error),
    )


def _replay_columns(name: str, error) -> dict:
    """The largest and median per-env difference [m, rad] of a replay's end from the
    pipeline's, and how many envs ended apart (above REPLAY_TOLERANCE)."""
    return {
        f"replay_{name}_error": float(np.max(error, initial=0.0)),
        f"replay_{name}_error_median": float(np.median(error)) if error.size else 0.0,
        f"replay_{name}_apart": int(np.sum(error > REPLAY_TOLERANCE)),
    }


def _replay_warnings(row) -> list[str]:
    """Warnings for a row whose replays did not follow the pipeline. Separately compiled
    programs may round differently (on a GPU they do), and the pushed robot's recovery, with
    its discrete footstep decisions, amplifies that in some envs; a wrong replay moves most."""
    out = []
    for name, what, n in (
        ("qpos", "raw MJX's replay (a)", row["batch"]),
        ("ctrl", "the controller's replay (b)", row["running_at_end"]),
    ):
        apart = row[f"replay_{name}_apart"]
        if apart > n / 2:
            out.append(
                f"warning: {what} ended apart from the pipeline in {apart} of {n} envs "
                f"(median {row[f'replay_{name}_error_median']:.2e}): it did not replay "
                "the pipeline's trajectory"
            )
        elif apart:
            out.append(
                f"note: {what} ended apart from the pipeline in {apart} of {n} envs (up to "
                f"{row[f'replay_{name}_error']:.2e}; median "
                f"{row[f'replay_{name}_error_median']:.2e}): rounding, amplified"
            )
    return out


def run(cfgs, n_steps=N_STEPS, repeats=3, workers=8, log=print, on_rows=None):
    """One row per configuration; throughputs in env-steps/s. The first compiles and runs
    alone in this process; the others compile `workers` at a time in processes of their own
    (tracing is Python, which threads would share) and, once all of a group have, each times
    its row in turn (time_in_turn). on_rows(rows so far) is called after each row (e.g. to
    save them before a time limit)."""
    rows = []

    def add(row):
        rows.append(row)
        log(format_rows([row], header=len(rows) == 1))
        for line in _replay_warnings(row):
            log(line)
        if on_rows is not None:
            on_rows(rows)

    if not cfgs:
        return rows
    # The first row's progress, so that a call cut off by a time limit says how far it got.
    c = cfgs[0]
    t0 = time.perf_counter()
    fns = functions(c, n_steps)
    log(
        f"batch {c.batch}, {c.stones} stones, Newton {c.solver_iterations}, cap "
        f"{c.contact_cap}: the warm-up state and its recording in {time.perf_counter() - t0:.1f} s"
    )
    add(_row(c, _compile(fns, log), n_steps, repeats, False))
    rest = cfgs[1:]
    if rest:
        log(f"compiling {len(rest)} more configurations, {workers} processes at a time")
    for start in range(0, len(rest), workers):
        for row in _group(rest[start : start + workers], n_steps, repeats, log):
            add(row)
    return rows


def _group(cfgs, n_steps, repeats, log):
    """Rows of cfgs, each compiled and timed by a process of its own (`python -m
    gaitlab.bench.step`), all compiling at once, then timing one after another. A process
    that fails is logged and its row left out; the others go on."""
    with tempfile.TemporaryDirectory(prefix="gaitlab-bench-") as turns:
        # Several processes share one GPU: each allocates what it uses, not 75 % of it.
        env = {**os.environ, "XLA_PYTHON_CLIENT_PREALLOCATE": "false"}
        procs = []
        for k, c in enumerate(cfgs):
            # Each one's messages to a file: a pipe that fills would stop it mid-compile.
            with open(pathlib.Path(turns, f"log-{k}.txt"), "w") as messages:
                procs.append(
                    subprocess.Popen(
                        [
                            sys.executable,
                            "-m",
                            "gaitlab.bench.step",
                            json.dumps(dataclasses.asdict(c)),
                            str(n_steps),
                            str(repeats),
                            turns,
                            str(k),
                            str(len(cfgs)),
                        ],
                        env=env,
                        stdout=messages,
                        stderr=subprocess.STDOUT,
                    )
                )
        ended, next_k = {}, 0  # ended: k -> its row, or None where it failed
        while next_k < len(procs):
            for k, proc in enumerate(procs):
                if k in ended or proc.poll() is None:
                    continue
                path = pathlib.Path(turns, f"row-{k}.json")
                ended[k] = (
                    json.loads(path.read_text())
                    if (proc.returncode == 0 and path.exists())
                    else None
                )
                if ended[k] is None:
                    messages = pathlib.Path(turns, f"log-{k}.txt").read_text().splitlines()
                    log(
                        f"error: configuration {cfgs[k]} failed (exit {proc.returncode}):\n"
                        + "\n".join(messages[-8:])
                    )
                    for mark in ("compiled", "done"):  # the others wait for these: go on
                        pathlib.Path(turns, f"{mark}-{k}").touch()
            while next_k in ended:  # rows in order, each once those before it ended
                row = ended[next_k]
                next_k += 1
                if row is not None:
                    yield row
            time.sleep(0.5)


def time_in_turn(c: Config, n_steps, repeats, turns, order, n_procs):
    """One process's row of _group: compile, wait until all n_procs have compiled and the one
    before it has timed (markers in the folder `turns`), time, write row-ORDER.json."""
    fns = _compile(functions(c, n_steps))
    pathlib.Path(turns, f"compiled-{order}").touch()
    while not all(pathlib.Path(turns, f"compiled-{k}").exists() for k in range(n_procs)) or (
        order and not pathlib.Path(turns, f"done-{order - 1}").exists()
    ):
        time.sleep(0.2)
    try:
        row = _row(c, fns, n_steps, repeats, True)
        pathlib.Path(turns, f"row-{order}.json").write_text(json.dumps(row))
    finally:
        pathlib.Path(turns, f"done-{order}").touch()


def config_from_json(text: str) -> Config:
    """The Config that `json.dumps(dataclasses.asdict(c))` wrote (its pairs made lists)."""
    fields = json.loads(text)
    fields["controller"] = tuple(map(tuple, fields["controller"]))
    return Config(**fields)


def format_rows(rows, header=True) -> str:
    lines = (
        [
            f"{'batch':>6} {'K':>3} {'it':>3} {'cap':>4} {'raw st/s':>10} {'(a0) st/s':>10} "
            f"{'ctrl st/s':>10} {'pipe st/s':>10} {'(c)/(a)':>7} {'(c)/(a0)':>8} {'(b)/(c)':>7} "
            f"{'compile s':>9} {'pipe GB':>7} strategy"
        ]
        if header
        else []
    )
    for r in rows:
        lines.append(
            f"{r['batch']:>6} {r['stones']:>3} {r['solver_iterations']:>3} "
            f"{r['contact_cap']:>4} {r['raw_steps_per_s']:>10.3e} "
            f"{r['raw_state_only_steps_per_s']:>10.3e} "
            f"{r['controller_steps_per_s']:>10.3e} {r['pipeline_steps_per_s']:>10.3e} "
            f"{r['pipeline_over_raw']:>7.2f} {r['pipeline_over_raw_state_only']:>8.2f} "
            f"{r['controller_share']:>7.2f} "
            f"{r['compile_s']:>8.1f}{'*' if r['compile_concurrent'] else ' '} "
            f"{r['peak_bytes'] / 1e9:>7.2f} {r.get('strategy', 'full')}"
            f"{controller_label(r)}"
        )
    return "\n".join(lines)


# breakdown_ns's parts, by name (the figure's legend; format_breakdown's columns).
PART_RAW_A0 = "raw mjx.step, sensors dropped (a0)"
PART_RAW = "raw mjx.step"
PART_SENSORS = "the model's sensors (a) - (a0)"
PART_CONTROLLER = "controller alone (b)"
PART_REST = "rest of the step: push, failure checks, statistics, freeze"


def breakdown_ns(row: dict) -> list[tuple[str, float]]:
    """The row's nanoseconds per env-step, part by part: raw MJX (without its sensors where
    (a0) was timed), the model's sensors ((a) - (a0)), the controller alone (b), and the rest of
    the pipeline (c) - (a) - (b) (push, failure checks, statistics, freeze). A difference that
    timing noise makes negative is 0."""
    ns = {
        k: 1e9 / row[k]
        for k in (
            "raw_steps_per_s",
            "raw_state_only_steps_per_s",
            "controller_steps_per_s",
            "pipeline_steps_per_s",
        )
        if k in row
    }
    raw = ns["raw_steps_per_s"]
    parts = (
        [
            (PART_RAW_A0, ns["raw_state_only_steps_per_s"]),
            (PART_SENSORS, max(raw - ns["raw_state_only_steps_per_s"], 0.0)),
        ]
        if "raw_state_only_steps_per_s" in ns
        else [(PART_RAW, raw)]
    )
    ctrl = ns.get("controller_steps_per_s", 0.0)
    if ctrl:
        parts.append((PART_CONTROLLER, ctrl))
    parts.append((PART_REST, max(ns["pipeline_steps_per_s"] - raw - ctrl, 0.0)))
    return parts


def format_breakdown(rows) -> str:
    """Each row's nanoseconds per env-step by part (breakdown_ns), as a table ('-' for a part
    a row did not time)."""
    columns = (
        ("raw (a0)", (PART_RAW_A0, PART_RAW)),
        ("sensors", (PART_SENSORS,)),
        ("ctrl (b)", (PART_CONTROLLER,)),
        ("rest", (PART_REST,)),
    )
    lines = [
        f"ns per env-step: {'batch':>6} {'K':>3} {'it':>3} {'cap':>4} "
        + " ".join(f"{name:>9}" for name, _ in columns)
        + f" {'(c)':>9}"
    ]
    for r in rows:
        parts = dict(breakdown_ns(r))
        cells = [next((f"{parts[k]:.0f}" for k in keys if k in parts), "-") for _, keys in columns]
        lines.append(
            f"{'':16} {r['batch']:>6} {r['stones']:>3} {r['solver_iterations']:>3} "
            f"{r['contact_cap']:>4} "
            + " ".join(f"{c:>9}" for c in cells)
            + f" {1e9 / r['pipeline_steps_per_s']:>9.0f}"
        )
    return "\n".join(lines)


def controller_label(row) -> str:
    """' + field=value, ...' of a row's [controller] fields ('' for the defaults)."""
    fields = row.get("controller") or {}
    text = ", ".join(f"{k}={v}" if isinstance(v, str) else f"{k}={v:g}" for k, v in fields.items())
    return f" + {text}" if fields else ""


if __name__ == "__main__":  # one configuration of run(), in a process of its own (_group)
    cfg, n, reps, turn_dir, k, n_group = sys.argv[1:]
    time_in_turn(config_from_json(cfg), int(n), int(reps), turn_dir, int(k), int(n_group))
