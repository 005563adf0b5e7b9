"""Push-recovery scenarios on sparse footholds, one robot or a small batch at a time (MJX).

Scenarios (Kojio et al. Sec. V-C, VII-C; issue 4's stepping-stone walk):

    paper-ditch   stepping in place (0.7 s cycle) in front of a 0.35 m ditch, pushed forward on
                  the torso: the paper's 400 N for 0.1 s on JAXON (127 kg), scaled by mass to
                  this robot (robot.MASS_KG), i.e. PAPER_PUSH_FORCE_N (Figs. 7, 8). A support
                  foot lifts off only once the CP has reached it (controller.hold_liftoff), so
                  that after a long step across a narrower ditch (--gap-width 0.15) the rear
                  foot follows onto the far side; a step's time is at least what the swing foot
                  needs to reach its landing point (swing_speed_max_mps), so that a push late
                  in the swing is answered by a longer step across.
    stones-push   standing still on the start stone of a stepping-stone path, pushed from
                  behind; it steps only while its capture point asks for it (Figs. 14, 15).
    stones-path   walking forward on a regular path of stones with 0.25 m gaps, no push, with
                  a nominal footstep plan on the stones (path_step_plan): both feet on each
                  stone, a long step across each gap, a short one on the stone; a slower step
                  cycle, a 5 cm lower pelvis and a softer COM compliance (see SCENARIOS).

Every run goes through `gaitlab.mjx_sim` (the sweeps' rollout): one compile per batch shape,
cases (strategy, push, gap, seed) batched with vmap.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import pathlib
import platform
import sys
import time

import jax
import numpy as np

from gaitlab import (controller, footstep, gait, mjx_sim, outcomes, regions, robot, run_folder,
                     scenarios, terrain)

JAXON_MASS_KG = 127.0
PAPER_PUSH_FORCE_N = 400.0 * robot.MASS_KG / JAXON_MASS_KG   # the paper's push, scaled by mass
PAPER_PUSH_DURATION_S = 0.1

# The stepping-stone path of stones-push and stones-path: stones wide enough for both feet side
# by side and long enough for both feet one behind the other (their regions, eroded by the sole
# and shrunk by 3 cm, are 0.18 m long). Any step across a gap is at least gap + sole length +
# 2 x 3 cm (0.52 m for 0.25 m gaps) from sole centre to sole centre.
PATH_STONE_LENGTH_M = 0.45
PATH_STONE_WIDTH_M = 0.6
PATH_STONES = 4
PATH_GAP_M = 0.25
# The plan's landing points lie this far inside a region's back and front edges along x. At the
# landing tick (where mjx_sim counts landings in a region) the foot was 2-3 cm short of its
# reference after the 0.7 m swing of this path (two seeds), so the plan keeps more room behind
# a landing than in front.
PATH_BACK_MARGIN_M = 0.045
PATH_FRONT_MARGIN_M = 0.015
STILL_AFTER_PUSH_S = 0.5   # the video's still frame, after the push onset


def path_layout(gap_width_m: float = PATH_GAP_M, k_stones: int = PATH_STONES + 1):
    """The stepping-stone path of stones-push and stones-path: start platform, PATH_STONES
    level stones PATH_STONE_LENGTH_M x PATH_STONE_WIDTH_M, gaps gap_width_m, in a straight line."""
    return terrain.stone_path(gap_width_m, k_stones=k_stones, n_stones=PATH_STONES,
                              stone_length_m=PATH_STONE_LENGTH_M,
                              stone_width_m=PATH_STONE_WIDTH_M, lateral_stagger_m=0.0)


def path_step_plan(layout: terrain.Layout, back_margin_m: float = PATH_BACK_MARGIN_M,
                   front_margin_m: float = PATH_FRONT_MARGIN_M,
                   start_sole_x_m: float = float(robot.SOLE_CENTER_M[0])) -> tuple:
    """Nominal step lengths [m] (gait.Command.step_length_m) that put every nominal footstep
    on a stone of a straight path, both feet on each stone, and a closing step on the last.

    The steppable regions (Sec. IV-A: footholds shrunk by the authors' 0.03 m and eroded by the
    sole rectangle, so a sole centre inside keeps the whole sole on the stone) are ordered
    along x. The first (right) step goes front_margin_m inside the front edge of the start
    platform's region; then on each stone the left foot lands back_margin_m inside the
    region's back edge and the right foot front_margin_m inside its front edge. A gap of
    width g is thus crossed by a step of g + sole length + 2 x shrink + both margins (0.58 m
    for g = 0.25 m and the defaults), the step on a stone is the region's length less both
    margins. The footstep decision (Sec. V) still modifies every step from the measured CP.
    start_sole_x_m: sole centre x of both feet at the start (ankles at x = 0).
    """
    rs = regions.region_set(layout, m_max=layout.k_stones, n_max=8,
                            sole_half_m=robot.SOLE_HALF_M)
    spans = sorted((float(v[:c, 0].min()), float(v[:c, 0].max()))
                   for v, c in zip(np.asarray(rs.vertices_m), np.asarray(rs.count)) if c > 0)
    targets = [spans[0][1] - front_margin_m]
    for lo, hi in spans[1:]:
        if hi - lo < back_margin_m + front_margin_m:
            raise ValueError(f"back_margin_m, front_margin_m: a region {hi - lo:.3f} m long "
                             f"leaves no room for two footsteps {back_margin_m} m and "
                             f"{front_margin_m} m inside its edges")
        targets += [lo + back_margin_m, hi - front_margin_m]
    xs = [start_sole_x_m, *targets]
    return tuple(round(b - a, 6) for a, b in zip(xs[:-1], xs[1:]))


@dataclasses.dataclass(frozen=True)
class PushScenario:
    """A named push scenario: terrain, walking command, episode and default push.

    kind: terrain layout kind ("ditch" or "path"); gap_width_m its default gap.
    cfg: mjx_sim.MjxConfig (pool size, episode, command).
    push_*: defaults of the push (force [N], duration [s], direction [rad], 0 = +x = from behind,
      onset [s]). initial_shift_s: the double support before the first lift-off [s].
    single_support_s, double_support_s: the nominal swing and double support [s]
      (gait.GaitParams).
    crouch_m: pelvis and COM lowered by this from the controller's defaults [m] (longer reach).
    still_s: time of the video's still [s] (None: STILL_AFTER_PUSH_S after the push onset).
    zmp_feedback_gain_per_s: the COM-compliance gain (controller.ControllerParams; None: its
      default).
    liftoff_hold_max_s: longest extension of a double support while the CP has not reached the
      next support foot (controller.hold_liftoff; 0: no hold, the controller's default) [s].
    swing_speed_max_mps: the swing foot's mean speed limit of the step time
      (controller.ControllerParams; 0: no limit, the controller's default) [m/s].
    landing_tail_s: the swing foot comes down vertically this long before its landing
      (controller.ControllerParams; 0: the controller's default) [s].
    """

    name: str
    description: str
    kind: str
    gap_width_m: float
    cfg: mjx_sim.MjxConfig
    push_force_n: float
    push_duration_s: float
    push_direction_rad: float
    push_onset_s: float
    initial_shift_s: float = gait.GaitParams().initial_shift_s
    single_support_s: float = gait.GaitParams().single_support_s
    double_support_s: float = gait.GaitParams().double_support_s
    crouch_m: float = 0.0
    still_s: float | None = None
    zmp_feedback_gain_per_s: float | None = None
    liftoff_hold_max_s: float = 0.0
    swing_speed_max_mps: float = 0.0
    landing_tail_s: float = 0.0

    def layout(self, gap_width_m: float | None = None) -> terrain.Layout:
        gap = self.gap_width_m if gap_width_m is None else gap_width_m
        if self.kind == "ditch":
            return terrain.ditch(gap, k_stones=self.cfg.k_stones)
        return path_layout(gap, self.cfg.k_stones)

    def params(self, strategy: str) -> controller.ControllerParams:
        d = controller.ControllerParams
        gain = (d.zmp_feedback_gain_per_s if self.zmp_feedback_gain_per_s is None
                else self.zmp_feedback_gain_per_s)
        return d.make(strategy, gait=gait.GaitParams(initial_shift_s=self.initial_shift_s,
                                                     single_support_s=self.single_support_s,
                                                     double_support_s=self.double_support_s),
                      pelvis_height_m=d.pelvis_height_m - self.crouch_m,
                      com_height_m=d.com_height_m - self.crouch_m,
                      zmp_feedback_gain_per_s=gain, liftoff_hold_max_s=self.liftoff_hold_max_s,
                      swing_speed_max_mps=self.swing_speed_max_mps,
                      landing_tail_s=self.landing_tail_s)


# stones-path: the plan's steps (one onto the platform front, two per stone), then a closing
# step beside the last one, 2 s of standing after. A 0.58 m crossing started from rest (the
# CP on the stance sole centre) needs, by Eq. 14 at T_d = single + double support, a ZMP
# 0.58 / (e^{w T_d} - 1) behind the CP: 7.1 cm at the paper's 0.7 s cycle (the safe sole
# reaches 7.5 cm), 2.6 cm with a 0.9 s swing, which leaves the ZMP tracking a margin.
_PATH_PLAN = path_step_plan(path_layout())
_PATH_WALK_STEPS = len(_PATH_PLAN) + 1
_PATH_SINGLE_SUPPORT_S = 0.8
_PATH_CROUCH_M = 0.05
# In the double support after a crossing the feet are 0.58 m apart, and a small shift of load
# between them moves the measured ZMP far: at the default COM-compliance gain (15/s) that loop
# rocks the robot between the feet (loads alternating 0-1700 N for about 0.2 s); 5/s cuts the
# mean load change per 10 ms in double support from about 230 N to 60 N (4 seeds).
_PATH_ZMP_GAIN_PER_S = 5.0
_PATH_DOUBLE_SUPPORT_S = 0.3
_PATH_CYCLE_S = _PATH_SINGLE_SUPPORT_S + _PATH_DOUBLE_SUPPORT_S
# paper-ditch: after a long step across the ditch the CP lagged the landing foot (the measured
# ZMP stayed at the stance toe during the swing), and the rear foot lifted with the CP 0.1 m
# behind the far foot's safe sole: nothing on the far side could capture it and the robot tipped
# backwards about 1.1 s after landing (gaps 0.15 and 0.2 m, 378 and 450 N). The double support
# waits for the CP (controller.hold_liftoff, Eq. 7), at most this long [s].
_DITCH_LIFTOFF_HOLD_MAX_S = 1.0
# paper-ditch: pushed late in the swing (0.15 m ditch, 300-450 N at 1.4-1.5 s), the decision
# moved the landing 0.5 m forward with about 0.27 s left; the foot could not get there and came
# down on the near edge (4.4 kN). The step time of a landing d metres away is at least d / this
# (footstep.StepState's reach limit, the paper's "lower limit such that joint velocities ... do
# not exceed the hardware specification"). Seed 0, 300/378/450 N x onsets 1.2-1.5 s over 0.15 m:
# 11 of 15 succeed (9 without the limit, 10 at 1.0 m/s).
_DITCH_SWING_SPEED_MPS = 1.5
# paper-ditch: with that limit the late long steps still landed 3 cm short, the heel on the far
# stone's edge, or came down early on it (450 N at 1.4-1.5 s tipped): the foot was still moving
# forward while it descended. Its horizontal motion now ends this long before the landing, so it
# comes down vertically: 15 of the same 15 cases succeed, every landing in a region.
_DITCH_LANDING_TAIL_S = 0.08
# The still: halfway through the swing across the second gap (the initial shift of 0.5 s,
# three steps with their double supports, half a swing).
SCENARIOS = {s.name: s for s in [
    PushScenario("paper-ditch",
                 "step in place before a ditch (paper: 0.35 m), pushed forward (Sec. V-C)",
                 "ditch", 0.35, mjx_sim.MjxConfig(k_stones=2, m_max=4, episode_s=5.0),
                 PAPER_PUSH_FORCE_N, PAPER_PUSH_DURATION_S, 0.0, 1.2,
                 liftoff_hold_max_s=_DITCH_LIFTOFF_HOLD_MAX_S,
                 swing_speed_max_mps=_DITCH_SWING_SPEED_MPS,
                 landing_tail_s=_DITCH_LANDING_TAIL_S),
    PushScenario("stones-push", "stand on stepping stones, pushed from behind (Sec. VII-C)",
                 "path", PATH_GAP_M,
                 mjx_sim.MjxConfig(k_stones=PATH_STONES + 1, m_max=PATH_STONES + 1,
                                   episode_s=5.0, stand=True),
                 PAPER_PUSH_FORCE_N, PAPER_PUSH_DURATION_S, 0.0, 0.5, initial_shift_s=0.1),
    PushScenario("stones-path", "walk forward on stones with 0.25 m gaps (issue 4)",
                 "path", PATH_GAP_M,
                 mjx_sim.MjxConfig(k_stones=PATH_STONES + 1, m_max=PATH_STONES + 1,
                                   episode_s=0.5 + _PATH_CYCLE_S * _PATH_WALK_STEPS + 2.0,
                                   step_length_m=_PATH_PLAN, num_steps=_PATH_WALK_STEPS),
                 0.0, PAPER_PUSH_DURATION_S, 0.0, 1.0,
                 single_support_s=_PATH_SINGLE_SUPPORT_S,
                 double_support_s=_PATH_DOUBLE_SUPPORT_S, crouch_m=_PATH_CROUCH_M,
                 still_s=0.5 + 3 * _PATH_CYCLE_S + 0.5 * _PATH_SINGLE_SUPPORT_S,
                 zmp_feedback_gain_per_s=_PATH_ZMP_GAIN_PER_S),
]}


def get(name: str) -> PushScenario:
    """Push scenario by name; ValueError listing the valid names otherwise."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ValueError(f"scenario: unknown {name!r}; expected one of "
                         f"{', '.join(SCENARIOS)}") from None


@dataclasses.dataclass(frozen=True)
class Case:
    """One rollout of a scenario: strategy name, push, gap width [m] and seed (0: unperturbed)."""

    strategy: str = "full"
    push_force_n: float | None = None
    push_duration_s: float | None = None
    push_direction_rad: float | None = None
    push_onset_s: float | None = None
    gap_width_m: float | None = None
    seed: int = 0

    def resolve(self, sc: PushScenario) -> "Case":
        """This case with the scenario's defaults filled in; ValueError for bad values."""
        footstep.strategy_from_name(self.strategy)
        pick = lambda v, d: d if v is None else float(v)  # noqa: E731
        c = Case(self.strategy, pick(self.push_force_n, sc.push_force_n),
                 pick(self.push_duration_s, sc.push_duration_s),
                 pick(self.push_direction_rad, sc.push_direction_rad),
                 pick(self.push_onset_s, sc.push_onset_s), pick(self.gap_width_m, sc.gap_width_m),
                 int(self.seed))
        for name in ("push_force_n", "push_duration_s", "push_onset_s", "gap_width_m"):
            v = getattr(c, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: must be a finite number >= 0, got {v}")
        if not math.isfinite(c.push_direction_rad):
            raise ValueError(f"push_direction_rad: must be finite, got {c.push_direction_rad}")
        return c


def _crouched_start(sc: PushScenario, env: mjx_sim.EnvInputs, seed: int) -> mjx_sim.EnvInputs:
    """env starting in the crouched posture its controller holds (pelvis sc.crouch_m lower,
    same seed perturbation, soles on the start stone), so the first ticks do not drop it."""
    model = mjx_sim.scene_model(sc.cfg.k_stones)
    nominal, _ = scenarios.initial_state(seed)
    crouched, _ = scenarios.initial_state(
        seed, pelvis_height_m=robot.NOMINAL_PELVIS_HEIGHT_M - sc.crouch_m)
    top = float(env.qpos0[2]) - scenarios.settle_height(model, nominal)[2]
    qpos = scenarios.settle_height(model, crouched)
    qpos[2] += top
    return env.replace(qpos0=np.asarray(qpos, np.float32))


def run_cases(sc: PushScenario, cases, record_every: int = 5):
    """Run cases of one scenario in one batch. Returns (cases resolved, results, traces).

    results: dict of (B,) NumPy arrays (mjx_sim.rollout's columns). traces: one dict per case
    with the Telemetry fields (T, ...), qpos (T, NQ) and time_s (T,) every record_every ticks
    (None when record_every is 0). All cases share the strategy's compiled tick (it is traced).
    """
    cases = [c.resolve(sc) for c in cases]
    layouts = [sc.layout(c.gap_width_m) for c in cases]
    envs = [mjx_sim.env_inputs(lay, sc.cfg, int(footstep.strategy_from_name(c.strategy)),
                               c.push_force_n, c.push_duration_s, c.push_direction_rad,
                               c.push_onset_s, c.seed) for lay, c in zip(layouts, cases)]
    if sc.crouch_m:
        envs = [_crouched_start(sc, env, c.seed) for env, c in zip(envs, cases)]
    fn = mjx_sim.batched_rollout(sc.cfg, terrain.stack_layouts(layouts),
                                 sc.params(cases[0].strategy), record_every)
    results, trace = jax.device_get(fn(mjx_sim.stack_inputs(envs)))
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


def describe(case: Case, results: dict, i: int) -> str:
    """One line for case i: outcome, failure time, first landing and capture statistics."""
    out = outcomes.name(results["outcome"][i])
    fail = results["failure_time_s"][i]
    cases = "".join(f"{lab}{int(results[f'case_counts_{lab}'][i])} "
                    for lab in footstep.CASE_LABELS)
    return (f"{case.strategy:>15} F={case.push_force_n:6.1f} N x {case.push_duration_s:.2f} s "
            f"at {case.push_onset_s:.2f} s, gap {case.gap_width_m:.2f} m, seed {case.seed}: "
            f"{out}{'' if np.isnan(fail) else f' at {fail:.2f} s'}; first landing x "
            f"{results['first_landing_x_m'][i]:+.3f} m at {results['first_landing_time_s'][i]:.2f} s,"
            f" landings {int(results['landings_total'][i])} ({int(results['landings_in_region'][i])}"
            f" in a region), step-time change {results['max_step_time_change_s'][i]:.2f} s, "
            f"torque peak {results['max_cog_torque_nm'][i]:.0f} N m; Fig. 5 cases {cases.strip()}")


def largest_survived(forces_n, success) -> float:
    """Largest force below which every tested force succeeded (0 if the smallest failed)."""
    best = 0.0
    for f, ok in sorted(zip(forces_n, success)):
        if not ok:
            break
        best = f
    return best


def manifest(command_line: list[str], extra: dict) -> dict:
    """Versions, git commit, command line and device of a results folder."""
    git = run_folder.git_state()
    return dict(command=" ".join(["gaitlab", *command_line]), git_commit=git["commit"],
                git_dirty=git["dirty"], versions=run_folder.package_versions(),
                python=platform.python_version(),
                device=f"{jax.default_backend()}: {jax.devices()[0].device_kind}",
                host=f"{_cpu_name()}, {os.cpu_count()} cores", written=time.strftime(
                    "%Y-%m-%dT%H:%M:%S%z"), timestep_s=robot.TIMESTEP_S,
                robot_mass_kg=robot.MASS_KG, paper_mass_kg=JAXON_MASS_KG, **extra)


def _cpu_name() -> str:
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.machine()


FIGURE_CASES = 4   # fig8.png and traces.npz hold the first this many cases


def _write_cases_csv(path: pathlib.Path, cases, results) -> None:
    """One row per case: its fields, the outcome's name and every scalar result column."""
    cols = [k for k in results if np.ndim(results[k]) == 1]
    lines = [",".join(["strategy", "push_force_n", "push_duration_s", "push_direction_rad",
                       "push_onset_s", "gap_width_m", "seed", "outcome_name", *cols])]
    for i, c in enumerate(cases):
        vals = [c.strategy, c.push_force_n, c.push_duration_s, c.push_direction_rad,
                c.push_onset_s, c.gap_width_m, c.seed, outcomes.name(results["outcome"][i])]
        vals += [f"{float(results[k][i]):.6g}" for k in cols]
        lines.append(",".join(str(v) for v in vals))
    path.write_text("\n".join(lines) + "\n")


def write_results(out: pathlib.Path, sc: PushScenario, cases, results, traces, argv,
                  wall_s: float) -> list[pathlib.Path]:
    """A results folder: cases.csv (one row per case), traces.npz (landing target, step time,
    torque, CP, COM over time) and fig8.png of the first FIGURE_CASES cases, manifest.json.
    Returns the written paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "cases.csv", out / "traces.npz", out / "fig8.png", out / "manifest.json"]
    _write_cases_csv(paths[0], cases, results)
    keep = ("landing_m", "time_to_land_s", "phase", "cog_torque_nm", "cp_m", "com_m", "steps_done")
    shown = traces[:FIGURE_CASES]
    np.savez_compressed(paths[1], time_s=traces[0]["time_s"],
                        **{k: np.stack([t[k] for t in shown]).astype(np.float32) for k in keep})
    plot_fig8(sc, cases[:FIGURE_CASES], shown, paths[2])
    extra = dict(scenario=sc.name, description=sc.description, cases=len(cases),
                 batch=len(cases), figure_cases=len(shown), episode_s=sc.cfg.episode_s,
                 wall_s=round(wall_s, 1),
                 outcome_codes=outcomes.NAMES, push_force_note=(
                     f"paper: 400 N x 0.1 s on JAXON ({JAXON_MASS_KG:.0f} kg); scaled by mass "
                     f"to {PAPER_PUSH_FORCE_N:.1f} N for this {robot.MASS_KG:.0f} kg robot"))
    paths[3].write_text(json.dumps(manifest(argv, extra), indent=2) + "\n")
    return paths


def plot_fig8(sc: PushScenario, cases, traces, path) -> None:
    """Fig. 8 of the paper for each case: landing target (sole centre, x and y), time to landing
    (double supports shaded) and COG torque over time, with the push shaded and the gap's x
    range marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(cases)
    fig, ax = plt.subplots(3, n, figsize=(5.5 * n, 8), sharex=True, squeeze=False)
    off = robot.SOLE_CENTER_M
    for j, (c, r) in enumerate(zip(cases, traces)):
        t = r["time_s"]
        ss = r["phase"] == gait.PHASE_SINGLE
        land = np.where(ss[:, None], r["landing_m"][:, :2] + off, np.nan)
        a = ax[0, j]
        a.plot(t, land[:, 0], label="landing x (sole centre)")
        a.plot(t, land[:, 1], label="landing y")
        a.plot(t, r["cp_m"][:, 0], lw=0.8, alpha=0.6, label="CP x")
        if sc.kind == "ditch":
            a.axhspan(terrain.EDGE_X_M, terrain.EDGE_X_M + c.gap_width_m, color="0.85",
                      label="ditch (x)")
        a.set_ylabel("[m]")
        a.set_title(f"{c.strategy}, {c.push_force_n:.0f} N x {c.push_duration_s:.2f} s "
                    f"at {c.push_onset_s:.2f} s", fontsize=9)
        b = ax[1, j]
        b.plot(t, np.where(ss, r["time_to_land_s"], np.nan), label="time to landing")
        ds = (r["phase"] == gait.PHASE_DOUBLE).astype(int)
        edges = np.flatnonzero(np.diff(np.r_[0, ds, 0]))
        for k, (lo, hi) in enumerate(zip(edges[::2], edges[1::2])):
            b.axvspan(t[lo], t[hi - 1], color="tab:green", alpha=0.15,
                      label="double support" if k == 0 else None)
        b.set_ylabel("[s]")
        d = ax[2, j]
        d.plot(t, r["cog_torque_nm"][:, 1], label="COG torque about y (dL/dt)")
        d.plot(t, r["cog_torque_nm"][:, 0], label="COG torque about x")
        d.set_ylabel("[N m]")
        d.set_xlabel("time [s]")
        for a_ in (a, b, d):
            a_.axvspan(c.push_onset_s, c.push_onset_s + c.push_duration_s, color="tab:red",
                       alpha=0.2)
            a_.grid(True)
            a_.legend(loc="upper left", fontsize=7)
    fig.suptitle(f"{sc.name}: landing position, time and COG torque (cf. paper Fig. 8); "
                 "red: push")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main_run(args, argv=None, log=print) -> int:
    """`gaitlab run` for a push scenario: args from cli (strategy, seeds, push forces and onsets
    (lists), duration, direction [deg], gap, plot, video, out). One case per force, onset and
    seed, in one batch. Prints one line per case and 'outcomes: success k/N'; plot and video
    show the first case."""
    sc = get(args.scenario)
    deg = None if args.push_direction is None else math.radians(args.push_direction)
    cases = [Case(args.strategy, force, args.push_duration, deg, onset, args.gap_width, seed)
             for force in (args.push_force or [None]) for onset in (args.push_onset or [None])
             for seed in range(args.seeds)]
    record = 5 if (args.plot or args.video or args.out) else 0
    for path in (args.plot, args.video):
        if path:
            path.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    cases, results, traces = run_cases(sc, cases, record_every=record)
    wall = time.perf_counter() - t0
    for i, c in enumerate(cases):
        log(describe(c, results, i))
    ok = int(np.sum(results["outcome"] == outcomes.SUCCESS))
    log(f"scenario {sc.name}, strategy {args.strategy}, sim mjx: {sc.cfg.episode_s:.1f} s each, "
        f"batch {len(cases)}, wall {wall:.1f} s (compile included)")
    log(f"outcomes: success {ok}/{len(cases)}")
    if args.plot:
        from gaitlab import single

        single.plot_result(traces[0], str(args.plot), title=f"{sc.name}, seed 0, {args.strategy}")
        log(f"plot: {args.plot}")
    if args.video:
        from gaitlab import render

        still = args.video.with_suffix(".png")
        stride = max(1, round(1.0 / (render.FPS * record * robot.TIMESTEP_S)))
        render.video(render.scene_model(sc.layout(cases[0].gap_width_m)),
                     traces[0]["qpos"][stride - 1::stride],
                     1.0 / (stride * record * robot.TIMESTEP_S), args.video,
                     still_s=(cases[0].push_onset_s + STILL_AFTER_PUSH_S if sc.still_s is None
                              else sc.still_s), still_path=still)
        log(f"video: {args.video}, still: {still}")
    if args.out:
        for p in write_results(args.out, sc, cases, results, traces,
                               sys.argv[1:] if argv is None else argv, wall):
            log(f"wrote {p}")
    return ok


def compare_strategies(sc: PushScenario, forces_n, seed: int = 0, log=print):
    """The strategy comparison of issue 5: every strategy at every force (other push fields at
    the scenario's defaults), one batch. Returns (cases, results, rows) with one row per
    strategy: largest force survived below the first failure [N] and that failure."""
    cases = [Case(s, f, seed=seed) for s in footstep.STRATEGY_NAMES for f in forces_n]
    cases, results, _ = run_cases(sc, cases, record_every=0)
    rows = []
    for s in footstep.STRATEGY_NAMES:
        idx = sorted((c.push_force_n, i) for i, c in enumerate(cases) if c.strategy == s)
        ok = [results["outcome"][i] == outcomes.SUCCESS for _, i in idx]
        first = next(((f, outcomes.name(results["outcome"][i])) for (f, i), k in zip(idx, ok)
                      if not k), None)
        rows.append(dict(strategy=s, largest_survived_n=largest_survived(
            [f for f, _ in idx], ok), first_failure_n=None if first is None else first[0],
            first_failure=None if first is None else first[1]))
    for i, c in enumerate(cases):
        log(describe(c, results, i))
    return cases, results, rows


def write_comparison(path: pathlib.Path, sc: PushScenario, cases, results, rows, argv,
                     wall_s: float) -> list[pathlib.Path]:
    """strategies.csv (one row per case, as cases.csv) and strategies.json (the table, with
    the manifest fields) in path's folder. Returns the written paths."""
    path.mkdir(parents=True, exist_ok=True)
    out = [path / "strategies.csv", path / "strategies.json"]
    _write_cases_csv(out[0], cases, results)
    extra = dict(scenario=sc.name, cases=len(cases), episode_s=sc.cfg.episode_s,
                 wall_s=round(wall_s, 1), table=rows, outcome_codes=outcomes.NAMES)
    m = manifest([], extra)
    m["command"] = " ".join(["gaitlab", *argv])
    out[1].write_text(json.dumps(m, indent=2) + "\n")
    return out


def main_strategies(args, argv=None, log=print) -> int:
    """`gaitlab strategies SCENARIO FORCES [--seed S] [--out DIR]`: the strategy comparison
    (compare_strategies), printed as a Markdown table; --out writes DIR/strategies.csv and
    DIR/strategies.json."""
    sc = get(args.scenario)
    if not args.forces or min(args.forces) < 0:
        raise ValueError(f"forces: expected comma-separated forces >= 0 N, got {args.forces}")
    t0 = time.perf_counter()
    cases, results, rows = compare_strategies(sc, args.forces, args.seed, log=log)
    wall = time.perf_counter() - t0
    log("| strategy | largest push survived | first failure |\n|---|---|---|")
    for r in rows:
        fail = "none up to the largest" if r["first_failure_n"] is None else (
            f"{r['first_failure_n']:.0f} N {r['first_failure'].replace('_', ' ')}")
        log(f"| {r['strategy']} | {r['largest_survived_n']:.0f} N | {fail} |")
    log(f"wall {wall:.1f} s (compile included), batch {len(cases)}")
    if args.out:
        argv = sys.argv[1:] if argv is None else argv
        for path in write_comparison(args.out, sc, cases, results, rows, argv, wall):
            log(f"wrote {path}")
    return 0
