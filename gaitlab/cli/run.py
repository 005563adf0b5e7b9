"""`gaitlab run` (the flat-floor scenarios on MJX or MuJoCo C, the push scenarios on MJX) and
`gaitlab strategies`."""

from __future__ import annotations

import math
import sys
import time

import numpy as np

STILL_AFTER_PUSH_S = 0.5  # the video's still frame, after the push onset
PUSH_OPTIONS = ("push_force", "push_duration", "push_direction", "push_onset", "gap_width")


def main(args) -> None:
    """`gaitlab run SCENARIO`: a push scenario (main_run) or a flat-floor one for N seeds.
    Every option is checked, and the files it names, before anything is simulated."""
    from gaitlab.cli import outputs
    from gaitlab.cli.progress import Phases, import_mjx

    import_mjx()
    from gaitlab.analysis import run_figures, video
    from gaitlab.core import footstep
    from gaitlab.errors import GaitlabError
    from gaitlab.scenarios import flat, push, runner

    footstep.strategy_from_name(args.strategy)
    if args.seeds < 1:
        raise ValueError(f"seeds: must be >= 1, got {args.seeds}")
    if args.scenario not in push.SCENARIOS and args.scenario not in flat.SCENARIOS:
        raise ValueError(
            f"scenario: unknown {args.scenario!r}; expected one of "
            f"{', '.join([*flat.SCENARIOS, *push.SCENARIOS])}"
        )
    if args.out:
        outputs.folder("--out", args.out)
    if args.plot:
        outputs.file("--plot", args.plot, outputs.image_suffixes(), inside=args.out)
    if args.video:
        outputs.file("--video", args.video, outputs.VIDEO_SUFFIXES, inside=args.out)
        video.check_renderer()
    if args.scenario in push.SCENARIOS:
        if args.sim not in (None, "mjx"):
            raise GaitlabError(
                f"--sim: {args.scenario} is a push scenario, and the push "
                f"scenarios ({', '.join(push.SCENARIOS)}) run on MJX only; "
                "allowed: mjx (or no --sim)"
            )
        main_run(args, progress=Phases())
        return
    given = [f"--{n.replace('_', '-')}" for n in PUSH_OPTIONS if getattr(args, n) is not None]
    if given or args.out:
        raise ValueError(
            f"{', '.join(given + (['--out'] if args.out else []))}: only for the "
            f"push scenarios {', '.join(push.SCENARIOS)}"
        )

    progress = Phases()
    results = runner.run_scenario(
        args.scenario, args.seeds, strategy=args.strategy, sim=args.sim or "mjx", progress=progress
    )
    if args.plot:
        progress(f"drawing {args.plot}...")
        run_figures.plot_result(
            results[0], str(args.plot), title=f"{args.scenario}, seed 0, {args.strategy}"
        )
        print(f"plot: {args.plot}")
    if args.video:
        progress(f"rendering {args.video}...")
        period_s = results[0]["time_s"][1] - results[0]["time_s"][0]
        stride = max(1, round(1.0 / (video.FPS * period_s)))
        video.video(
            runner.flat_model(),
            results[0]["qpos"][stride - 1 :: stride],
            1.0 / (stride * period_s),
            args.video,
        )
        print(f"video: {args.video}")
    progress.done()


def main_run(args, argv=None, log=print, progress=None) -> int:
    """`gaitlab run` for a push scenario: args from cli (strategy, seeds, push forces and onsets
    (lists), duration, direction [deg], gap, plot, video, out). One case per force, onset and
    seed, in one batch. Prints one line per case and 'outcomes: success k/N'; plot and video
    show the first case. progress: a gaitlab.cli.progress.Phases for the phases (None: none)."""
    from gaitlab.analysis import run_figures, video
    from gaitlab.humanoid import robot
    from gaitlab.scenarios import push, runner
    from gaitlab.sim import outcomes
    from gaitlab.sim.mjx import scene as mjx_scene

    sc = push.get(args.scenario)
    if args.push_direction is not None and abs(args.push_direction) > 360.0:
        raise ValueError(
            f"--push-direction: must be in [-360, 360] degrees (0 = forward, 90 = "
            f"to the left), got {args.push_direction:g}"
        )
    deg = None if args.push_direction is None else math.radians(args.push_direction)
    cases = [
        runner.PushTrial(args.strategy, force, args.push_duration, deg, onset, args.gap_width, seed)
        for force in (args.push_force or [None])
        for onset in (args.push_onset or [None])
        for seed in range(args.seeds)
    ]
    record = 5 if (args.plot or args.video or args.out) else 0
    say = progress or (lambda text: None)
    t0 = time.perf_counter()
    cases, results, traces = runner.run_cases(sc, cases, record_every=record, progress=progress)
    wall = time.perf_counter() - t0
    for i, c in enumerate(cases):
        log(runner.describe(c, results, i))
    ok = int(np.sum(results["outcome"] == outcomes.SUCCESS))
    log(
        f"scenario {sc.name}, strategy {args.strategy}, sim mjx: {sc.cfg.episode_s:.1f} s each, "
        f"batch {len(cases)}, wall {wall:.1f} s (compile included)"
    )
    log(f"outcomes: success {ok}/{len(cases)}")
    for path in (args.plot, args.video):  # checked by main: a missing folder is inside --out
        if path:
            path.parent.mkdir(parents=True, exist_ok=True)
    if args.plot:
        say(f"drawing {args.plot}...")
        run_figures.plot_result(
            traces[0], str(args.plot), title=f"{sc.name}, seed 0, {args.strategy}"
        )
        log(f"plot: {args.plot}")
    if args.video:
        say(f"rendering {args.video}...")
        still = args.video.with_suffix(".png")
        stride = max(1, round(1.0 / (video.FPS * record * robot.TIMESTEP_S)))
        video.video(
            mjx_scene.layout_model(sc.layout(cases[0].gap_width_m)),
            traces[0]["qpos"][stride - 1 :: stride],
            1.0 / (stride * record * robot.TIMESTEP_S),
            args.video,
            still_s=(
                cases[0].push_onset_s + STILL_AFTER_PUSH_S if sc.still_s is None else sc.still_s
            ),
            still_path=still,
        )
        log(f"video: {args.video}, still: {still}")
    if args.out:
        say(f"writing {args.out}...")
        for p in run_figures.write_results(
            args.out, sc, cases, results, traces, sys.argv[1:] if argv is None else argv, wall
        ):
            log(f"wrote {p}")
    if progress is not None:
        progress.done()
    return ok


def main_strategies(args, argv=None, log=print) -> int:
    """`gaitlab strategies SCENARIO FORCES [--seed S] [--out DIR]`: the strategy comparison
    (compare_strategies), printed as a Markdown table; --out writes DIR/strategies.csv and
    DIR/strategies.json."""
    from gaitlab.cli import outputs
    from gaitlab.cli.progress import Phases, import_mjx

    import_mjx()
    from gaitlab.analysis import run_figures
    from gaitlab.scenarios import push, runner

    sc = push.get(args.scenario)
    if not args.forces or min(args.forces) < 0:
        raise ValueError(f"forces: expected comma-separated forces >= 0 N, got {args.forces}")
    if args.out:
        outputs.folder("--out", args.out)
    progress = Phases()
    t0 = time.perf_counter()
    cases, results, rows = runner.compare_strategies(
        sc, args.forces, args.seed, log=log, progress=progress
    )
    wall = time.perf_counter() - t0
    log("| strategy | largest push survived | first failure |\n|---|---|---|")
    for r in rows:
        fail = (
            "none up to the largest"
            if r["first_failure_n"] is None
            else (f"{r['first_failure_n']:.0f} N {r['first_failure'].replace('_', ' ')}")
        )
        log(f"| {r['strategy']} | {r['largest_survived_n']:.0f} N | {fail} |")
    log(f"wall {wall:.1f} s (compile included), batch {len(cases)}")
    if args.out:
        argv = sys.argv[1:] if argv is None else argv
        for path in run_figures.write_comparison(args.out, sc, cases, results, rows, argv, wall):
            log(f"wrote {path}")
    progress.done()
    return 0
