"""Running scenarios: trials of a push scenario batched in one MJX rollout (`run_cases`), the
strategy comparison, and the flat-floor scenarios on MJX or MuJoCo C (`run_scenario`)."""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Callable

import jax
import mujoco
import numpy as np

from gaitlab import terrain
from gaitlab.core import footstep
from gaitlab.errors import GaitlabError
from gaitlab.humanoid import controller, gait, robot, start_state
from gaitlab.scenarios import flat, push
from gaitlab.sim import limits, mujoco_c, outcomes
from gaitlab.sim.mjx import inputs as mjx_inputs
from gaitlab.sim.mjx import rollout as mjx_rollout
from gaitlab.sim.mjx import scene as mjx_scene
from gaitlab.sim.mjx.inputs import MjxInputs
from gaitlab.sim.mjx.scene import MjxConfig


@dataclasses.dataclass(frozen=True)
class PushTrial:
    """One rollout of a scenario: strategy name, push, gap width [m] and seed (0: unperturbed)."""

    strategy: str = "full"
    push_force_n: float | None = None
    push_duration_s: float | None = None
    push_direction_rad: float | None = None
    push_onset_s: float | None = None
    gap_width_m: float | None = None
    seed: int = 0

    def resolve(self, sc: push.PushScenario) -> PushTrial:
        """This case with the scenario's defaults filled in; GaitlabError (a ValueError) naming
        the field for a value the rollout cannot take: a negative or non-finite one, a force or
        gap beyond the physical bounds of gaitlab.sim.limits (those of a sweep spec), a
        direction beyond one turn, a push that ends after the scenario's episode (it would
        never happen, and the rollout would report a success), a seed outside uint32."""
        footstep.strategy_from_name(self.strategy)
        pick = lambda v, d: d if v is None else float(v)  # noqa: E731
        c = PushTrial(
            self.strategy,
            pick(self.push_force_n, sc.push_force_n),
            pick(self.push_duration_s, sc.push_duration_s),
            pick(self.push_direction_rad, sc.push_direction_rad),
            pick(self.push_onset_s, sc.push_onset_s),
            pick(self.gap_width_m, sc.gap_width_m),
            int(self.seed),
        )
        for name in ("push_force_n", "push_duration_s", "push_onset_s", "gap_width_m"):
            v = getattr(c, name)
            if not (math.isfinite(v) and v >= 0):
                raise GaitlabError(f"{name}: must be a finite number >= 0, got {v}")
        for name, (high, unit) in (
            ("push_force_n", (limits.MAX_PUSH_FORCE_N, "N")),
            ("gap_width_m", (limits.MAX_GAP_WIDTH_M, "m")),
        ):
            if getattr(c, name) > high:
                raise GaitlabError(f"{name}: must be <= {high:g} {unit}, got {getattr(c, name):g}")
        if not (math.isfinite(c.push_direction_rad) and abs(c.push_direction_rad) <= 2 * math.pi):
            raise GaitlabError(
                f"push_direction_rad: must be in [-2 pi, 2 pi] (one turn either "
                f"way), got {c.push_direction_rad:g}"
            )
        end_s = c.push_onset_s + c.push_duration_s
        if end_s > sc.cfg.episode_s:
            raise GaitlabError(
                f"push_onset_s: the push ({c.push_onset_s:g} s + "
                f"{c.push_duration_s:g} s) ends at {end_s:g} s, after the "
                f"{sc.cfg.episode_s:g} s episode of {sc.name}; a push must end "
                "within the episode"
            )
        if not 0 <= c.seed <= limits.MAX_SEED:
            raise GaitlabError(f"seed: must be in [0, {limits.MAX_SEED}], got {c.seed}")
        return c


def crouched_start(sc: push.PushScenario, env: MjxInputs, seed: int) -> MjxInputs:
    """env starting in the crouched posture its controller holds (pelvis sc.crouch_m lower,
    same seed perturbation, soles on the start stone), so the first ticks do not drop it."""
    model = mjx_scene.scene_model(sc.cfg.k_stones)
    nominal, _ = start_state.initial_state(seed)
    crouched, _ = start_state.initial_state(
        seed, pelvis_height_m=robot.NOMINAL_PELVIS_HEIGHT_M - sc.crouch_m
    )
    top = float(env.qpos0[2]) - start_state.settle_height(model, nominal)[2]
    qpos = start_state.settle_height(model, crouched)
    qpos[2] += top
    return env.replace(qpos0=np.asarray(qpos, np.float32))


def case_inputs(sc: push.PushScenario, cases) -> tuple[list, list[MjxInputs]]:
    """The layout and the rollout inputs (MjxInputs) of each resolved case (PushTrial), in the
    crouched start when the scenario's preset crouches; shared by run_cases and the studies
    that run the scenario's cases with their own controller parameters."""
    layouts = [sc.layout(c.gap_width_m) for c in cases]
    envs = [
        mjx_inputs.env_inputs(
            lay,
            sc.cfg,
            int(footstep.strategy_from_name(c.strategy)),
            c.push_force_n,
            c.push_duration_s,
            c.push_direction_rad,
            c.push_onset_s,
            c.seed,
        )
        for lay, c in zip(layouts, cases)
    ]
    if sc.crouch_m:
        envs = [crouched_start(sc, env, c.seed) for env, c in zip(envs, cases)]
    return layouts, envs


def run_cases(
    sc: push.PushScenario,
    cases,
    record_every: int = 5,
    progress: Callable[[str], None] | None = None,
):
    """Run cases of one scenario in one batch. Returns (cases resolved, results, traces).

    results: dict of (B,) NumPy arrays (gaitlab.sim.mjx.rollout's columns). traces: one dict per
    case with the Telemetry fields (T, ...), qpos (T, NQ) and time_s (T,) every record_every ticks
    (None when record_every is 0). All cases share the strategy's compiled tick (it is traced).
    Every case is resolved (validated) before anything is built. progress, if given, is called
    with one line per phase (building, compiling, simulating), as compiling takes most of a
    small batch's time.
    """
    cases = [c.resolve(sc) for c in cases]
    say = progress or (lambda text: None)
    say(f"building {len(cases)} {sc.name} scene{'s' * (len(cases) > 1)}...")
    layouts, envs = case_inputs(sc, cases)
    fn = mjx_rollout.batched_rollout(
        sc.cfg, terrain.stack_layouts(layouts), sc.params(cases[0].strategy), record_every
    )
    inputs = mjx_inputs.stack_inputs(envs)
    say(f"compiling the rollout (batch {len(cases)})...")
    fn = compiled(fn, inputs)
    say(f"simulating {len(cases)} rollout{'s' * (len(cases) > 1)} of {sc.cfg.episode_s:.1f} s...")
    results, trace = jax.device_get(fn(inputs))
    results = {k: np.asarray(v) for k, v in results.items()}
    if trace is None:
        return cases, results, None
    tel, qpos = trace
    times = record_every * robot.TIMESTEP_S * np.arange(1, qpos.shape[1] + 1)
    traces = []
    for i in range(len(cases)):
        r = {f: np.asarray(getattr(tel, f)[i]) for f in controller.Telemetry.__dataclass_fields__}
        r.update(qpos=np.asarray(qpos[i]), time_s=times)
        traces.append(r)
    return cases, results, traces


def compiled(fn, inputs):
    """fn, as gaitlab.sim.mjx.rollout.batched_rollout returns it (a jitted function with the
    model bound first), compiled ahead of time for inputs: the same computation, so that
    compiling and simulating can be reported apart. Other callables are returned as they are."""
    if isinstance(fn, functools.partial) and hasattr(fn.func, "lower"):
        return functools.partial(fn.func.lower(*fn.args, inputs).compile(), *fn.args)
    return fn


def describe(case: PushTrial, results: dict, i: int) -> str:
    """One line for case i: outcome, failure time, first landing and capture statistics."""
    out = outcomes.name(results["outcome"][i])
    fail = results["failure_time_s"][i]
    cases = "".join(
        f"{lab}{int(results[f'case_counts_{lab}'][i])} " for lab in footstep.CASE_LABELS
    )
    return (
        f"{case.strategy:>15} F={case.push_force_n:6.1f} N x {case.push_duration_s:.2f} s "
        f"at {case.push_onset_s:.2f} s, gap {case.gap_width_m:.2f} m, seed {case.seed}: "
        f"{out}{'' if np.isnan(fail) else f' at {fail:.2f} s'}; first landing x "
        f"{results['first_landing_x_m'][i]:+.3f} m at "
        f"{results['first_landing_time_s'][i]:.2f} s,"
        f" landings {int(results['landings_total'][i])} "
        f"({int(results['landings_in_region'][i])}"
        f" in a region), step-time change {results['max_step_time_change_s'][i]:.2f} s, "
        f"torque peak {results['max_cog_torque_nm'][i]:.0f} N m; Fig. 5 cases {cases.strip()}"
    )


def largest_survived(forces_n, success) -> float:
    """Largest force below which every tested force succeeded (0 if the smallest failed)."""
    best = 0.0
    for f, ok in sorted(zip(forces_n, success)):
        if not ok:
            break
        best = f
    return best


def compare_strategies(
    sc: push.PushScenario,
    forces_n,
    seed: int = 0,
    log=print,
    progress: Callable[[str], None] | None = None,
):
    """The strategy comparison: every strategy at every force (other push fields at
    the scenario's defaults), one batch. Returns (cases, results, rows) with one row per
    strategy: largest force survived below the first failure [N] and that failure.
    progress: as for run_cases."""
    cases = [PushTrial(s, f, seed=seed) for s in footstep.STRATEGY_NAMES for f in forces_n]
    cases, results, _ = run_cases(sc, cases, record_every=0, progress=progress)
    rows = []
    for s in footstep.STRATEGY_NAMES:
        idx = sorted((c.push_force_n, i) for i, c in enumerate(cases) if c.strategy == s)
        ok = [results["outcome"][i] == outcomes.SUCCESS for _, i in idx]
        first = next(
            ((f, outcomes.name(results["outcome"][i])) for (f, i), k in zip(idx, ok) if not k), None
        )
        rows.append(
            dict(
                strategy=s,
                largest_survived_n=largest_survived([f for f, _ in idx], ok),
                first_failure_n=None if first is None else first[0],
                first_failure=None if first is None else first[1],
            )
        )
    for i, c in enumerate(cases):
        log(describe(c, results, i))
    return cases, results, rows


FLAT_HALF_M = 20.0  # half size of the level stone a flat-floor scenario runs on in MJX [m]


def flat_layout() -> terrain.Layout:
    """The flat floor as one level stone around the origin (top at z = 0)."""
    return terrain.make_layout([[0.0, 0.0, 0.0]], [[FLAT_HALF_M, FLAT_HALF_M, 0.2]], k_stones=1)


def flat_config(sc: flat.Scenario) -> MjxConfig:
    """MJX configuration of a flat-floor scenario (standing: a walk of no steps)."""
    steps = sc.num_steps if sc.mode == gait.MODE_STEP else 0
    return MjxConfig(
        k_stones=1,
        m_max=1,
        n_max=8,
        episode_s=sc.duration_s,
        step_length_m=sc.step_length_m,
        num_steps=steps,
    )


def flat_model() -> mujoco.MjModel:
    """MuJoCo C model of the flat-floor scenarios: the MJX scene with its stone in place."""
    return mjx_scene.layout_model(flat_layout())


def run_scenario(
    name: str,
    seeds: int,
    strategy: str = "full",
    sim: str = "mjx",
    record_every: int = 5,
    log=print,
    progress: Callable[[str], None] | None = None,
) -> list[dict]:
    """Run a named flat-floor scenario for seeds 0..seeds-1; print and return each seed's result
    dict (Telemetry fields, time_s, qpos every record_every ticks; outcome, fail_time_s,
    steps_done). progress: as for run_cases."""
    sc = flat.get(name)
    if sim not in ("c", "mjx"):
        raise GaitlabError(f"sim: unknown {sim!r}; expected one of c, mjx")
    say = progress or (lambda text: None)
    cfg = flat_config(sc)
    layout = flat_layout()
    t0 = time.perf_counter()
    results = []
    if sim == "c":
        model = flat_model()
        params = flat.default_params(strategy)
        footholds = mjx_inputs.footholds_for(layout, cfg)
        say(
            f"simulating {seeds} seed{'s' * (seeds > 1)} of {sc.duration_s:.1f} s on MuJoCo C, "
            "one after another..."
        )
        for s in range(seeds):
            q, v = start_state.initial_state(s)
            r = mujoco_c.rollout_c(
                model,
                start_state.settle_height(model, q),
                v,
                sc.command(),
                footholds,
                params,
                cfg.n_ticks,
                record_every,
            )
            r["outcome"] = flat.final_outcome(r["outcome"], r["steps_done"], sc)
            results.append(r)
            _log_seed(log, s, r)
    elif sim == "mjx":
        code = int(footstep.strategy_from_name(strategy))
        envs = [
            mjx_inputs.env_inputs(layout, cfg, code, 0.0, 0.0, 0.0, 0.0, s) for s in range(seeds)
        ]
        fn = mjx_rollout.batched_rollout(
            cfg,
            terrain.stack_layouts([layout] * seeds),
            flat.default_params(strategy),
            record_every,
        )
        inputs = mjx_inputs.stack_inputs(envs)
        say(f"compiling the rollout (batch {seeds})...")
        fn = compiled(fn, inputs)
        say(f"simulating {seeds} rollout{'s' * (seeds > 1)} of {sc.duration_s:.1f} s...")
        res, (tel, qpos) = jax.device_get(fn(inputs))
        times = record_every * robot.TIMESTEP_S * np.arange(1, qpos.shape[1] + 1)
        for s in range(seeds):
            r = {
                f: np.asarray(getattr(tel, f)[s]) for f in controller.Telemetry.__dataclass_fields__
            }
            r.update(
                outcome=flat.final_outcome(int(res["outcome"][s]), int(res["steps_done"][s]), sc),
                fail_time_s=float(res["failure_time_s"][s]),
                steps_done=int(res["steps_done"][s]),
                time_s=times,
                qpos=np.asarray(qpos[s]),
            )
            results.append(r)
            _log_seed(log, s, r)
    ok = sum(r["outcome"] == outcomes.SUCCESS for r in results)
    log(
        f"scenario {name}, strategy {strategy}, sim {sim}: {sc.duration_s:.1f} s each, "
        f"wall {time.perf_counter() - t0:.1f} s"
    )
    log(f"outcomes: success {ok}/{seeds}")
    return results


def _log_seed(log, seed, r):
    fail = "" if not np.isfinite(r["fail_time_s"]) else f" at {r['fail_time_s']:.2f} s"
    log(f"seed {seed:3d}: {outcomes.NAMES[r['outcome']]}{fail}, steps {r['steps_done']}")
