"""The `gaitlab` command: the parser, its subcommands and the one-line error handling."""

import argparse
import ctypes.util
import os
import pathlib
import sys

# Offscreen rendering on headless Linux: MuJoCo picks its OpenGL backend when it is first
# imported, so this must be set before any subcommand imports it. Only where libEGL exists:
# elsewhere (macOS, a machine without EGL) `import mujoco` would fail with MUJOCO_GL=egl.
if sys.platform.startswith("linux") and ctypes.util.find_library("EGL"):
    os.environ.setdefault("MUJOCO_GL", "egl")


def _floats(text):
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}")


def _ints(text):
    try:
        return [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}")


def _positive_ints(text):
    values = _ints(text)
    if any(v < 1 for v in values):
        raise argparse.ArgumentTypeError(
            f"expected comma-separated positive integers, got {text!r}")
    return values


def _caps(text):
    values = _ints(text)
    if any(v < 1 and v != -1 for v in values):
        raise argparse.ArgumentTypeError(
            f"expected comma-separated contact caps, each positive or -1 (none), got {text!r}")
    return values


def _positive_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def cmd_info(args):
    import platform

    import jax

    from gaitlab import provenance


    print(f"python      {platform.python_version()} ({sys.executable})")
    for name, version in provenance.package_versions().items():
        print(f"{name:<11} {version or 'not installed'}")
    print(f"backend     {jax.default_backend()}")
    for d in jax.devices():
        print(f"device      {d.id}: {getattr(d, 'device_kind', d.platform)}")


def cmd_decide(args):

    from gaitlab.core import footstep
    from gaitlab.scenarios import ditch_decisions

    for s in args.strategies or []:
        footstep.strategy_from_name(s)
    scenario = ditch_decisions.DitchScenario(gap_width_m=args.gap_width,
                                       push_duration_s=args.push_duration, mass_kg=args.mass,
                                       time_to_liftoff_s=args.time_to_liftoff)
    rows = ditch_decisions.decision_table(args.forces, scenario, args.strategies)
    print(ditch_decisions.format_table(rows, scenario))


def cmd_terrain(args):

    from gaitlab.cli import terrain as cli_terrain

    cli_terrain.run(args)


def _bench_base(args) -> dict:
    """bench step's and profile's base configuration fields from --spec (none without it)."""
    from gaitlab.bench import step as bench_step

    if args.spec is None:
        return {}

    return bench_step.base_from_spec(args.spec)


def cmd_bench(args):
    from gaitlab.bench import figures as bench_figures
    from gaitlab.bench import lipm as bench_lipm
    from gaitlab.bench import math as bench_math
    from gaitlab.bench import profile as bench_profile
    from gaitlab.bench import step as bench_step
    from gaitlab.bench import tick as bench_tick
    from gaitlab.bench import timing

    if args.what == "step":     # its configurations run in processes of their own, one device
        os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")
    if args.what == "profile":  # XLA's CPU backend traces its kernels only when asked to
        flag = "--xla_cpu_enable_xprof_traceme=true"
        if flag not in os.environ.get("XLA_FLAGS", ""):
            os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {flag}".strip()
    import jax


    cpu = jax.default_backend() == "cpu"
    if args.what == "math":
        batches = args.batch or ([256, 1024, 4096] if cpu else [1024, 4096, 16384, 65536])
        rows = bench_math.run(batches, args.regions, args.vertices, args.repeats, args.strategy)
        table = bench_math.format_rows(rows)
    elif args.what == "lipm":

        batches = args.batch or ([64, 256] if cpu else [1024, 4096, 16384])
        rows = bench_lipm.run(batches, repeats=min(args.repeats, 3))
        table = bench_lipm.format_rows(rows)
    elif args.what == "tick":

        rows = bench_tick.run(repeats=min(args.repeats, 5),
                              arm_momentum_drive=args.arm_momentum_drive)
        table = bench_tick.format_rows(rows)
    elif args.what == "profile":

        batches = args.batch or ([64] if cpu else [bench_step.BASE_BATCH])
        rows = [bench_profile.profile(c, args.steps or bench_step.N_STEPS,
                                     repeats=min(args.repeats, 3),
                                     source_depth=args.source_depth or bench_profile.SOURCE_DEPTH)
                for c in bench_step.configs(batches, base_batch=batches[-1],
                                            strategy=args.strategy, **_bench_base(args))]
        table = "\n".join(bench_profile.format_row(r) for r in rows)
    else:

        batches = args.batch or ([4] if cpu else [1024, 4096, 16384, 32768])
        base = args.base_batch or (batches[-1] if cpu else bench_step.BASE_BATCH)
        cfgs = bench_step.configs(batches, args.stones, args.iterations, args.caps, base,
                                  args.strategy, **_bench_base(args))
        out = args.out or pathlib.Path("results/bench") / f"step-{jax.default_backend()}.json"
        rows = bench_step.run(cfgs, args.steps or bench_step.N_STEPS,
                              repeats=min(args.repeats, 3), workers=2 if cpu else 8,
                              on_rows=lambda rows: timing.write(rows, out, "step"))
        table = bench_step.format_rows(rows) + "\n" + bench_step.format_breakdown(rows)
    print(f"device: {timing.device_name()}")
    print(table)
    out = args.out or pathlib.Path("results/bench") / f"{args.what}-{jax.default_backend()}.json"
    doc = timing.write(rows, out, args.what)
    print(f"wrote {out}")
    if args.what == "step":

        print(f"wrote {bench_figures.plot_step(doc, out.with_suffix('.png'))}")


def cmd_strategies(args):

    from gaitlab.cli import run as cli_run

    cli_run.main_strategies(args)


def cmd_run(args):

    from gaitlab.analysis import run_figures, video
    from gaitlab.cli import run as cli_run
    from gaitlab.core import footstep
    from gaitlab.scenarios import flat, push, runner

    footstep.strategy_from_name(args.strategy)
    if args.seeds < 1:
        raise ValueError(f"seeds: must be >= 1, got {args.seeds}")
    if args.video and args.video.suffix.lower() != ".mp4":
        raise ValueError(f"video: expected a .mp4 file name, got {str(args.video)!r}")
    if args.scenario in push.SCENARIOS:
        cli_run.main_run(args)
        return
    if args.scenario not in flat.SCENARIOS:
        raise ValueError(f"scenario: unknown {args.scenario!r}; expected one of "
                         f"{', '.join([*flat.SCENARIOS, *push.SCENARIOS])}")
    given = [f"--{n.replace('_', '-')}" for n in PUSH_OPTIONS if getattr(args, n) is not None]
    if given or args.out:
        raise ValueError(f"{', '.join(given + (['--out'] if args.out else []))}: only for the "
                         f"push scenarios {', '.join(push.SCENARIOS)}")

    results = runner.run_scenario(args.scenario, args.seeds, strategy=args.strategy, sim=args.sim)
    if args.plot:
        run_figures.plot_result(results[0], str(args.plot), title=f"{args.scenario}, seed 0, {args.strategy}")
        print(f"plot: {args.plot}")
    if args.video:

        period_s = results[0]["time_s"][1] - results[0]["time_s"][0]
        stride = max(1, round(1.0 / (video.FPS * period_s)))
        video.video(runner.flat_model(), results[0]["qpos"][stride - 1::stride],
                     1.0 / (stride * period_s), args.video)
        print(f"video: {args.video}")


PUSH_OPTIONS = ("push_force", "push_duration", "push_direction", "push_onset", "gap_width")


# The packaged default spec (gaitlab.sweep.spec.SPECS_DIR; a path here keeps --help fast).
DEFAULT_SWEEP_SPEC = pathlib.Path(__file__).resolve().parents[1] / "specs" / "default.toml"


def cmd_sweep(args):
    from gaitlab.analysis import summary, sweep_figures
    from gaitlab.sweep import engine, spec

    path = args.spec or DEFAULT_SWEEP_SPEC
    resolved = spec.load(path, batch_size=args.batch_size, sim=args.sim)
    stem = pathlib.Path(path).stem + (f"-{args.sim}" if args.sim else "")
    out = args.out or pathlib.Path("results") / stem
    manifest = engine.run(resolved, out, progress=not args.quiet)
    print(engine.describe(manifest, out))
    print(f"wrote {summary.write(out)}")
    if not args.no_plots:

        for figure in sweep_figures.plot_run(out):
            print(f"wrote {figure}")


def cmd_render(args):

    from gaitlab.analysis import replay

    summary = replay.replay(args.run, args.rollout, args.out)
    print(f"rollout {args.rollout}: recorded {summary['recorded']}, replayed "
          f"{summary['replayed']}; wrote {summary['video']}")


def cmd_plot(args):

    from gaitlab.analysis import agreement, summary, sweep_figures

    if args.compare:

        written = sweep_figures.plot_compare(args.run, args.compare)
        path, text = agreement.write(args.run, args.compare)
        print(text, end="")
        if path is not None:
            written.append(path)
    else:
        written = [*sweep_figures.plot_run(args.run), summary.write(args.run)]
    for path in written:
        print(f"wrote {path}")


def build_parser() -> argparse.ArgumentParser:
    from gaitlab.core import paper   # plain constants: keeps --help fast

    parser = argparse.ArgumentParser(
        prog="gaitlab",
        description="Humanoid push recovery on sparse footholds (Kojio et al.), batched in JAX.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser("info", help="versions of gaitlab and its dependencies, JAX devices")
    p.set_defaults(func=cmd_info)

    p = sub.add_parser(
        "decide", help="footstep decisions for the paper's ditch scenario across push forces",
        description="Print the landing point, step time and COG torque that each strategy "
                    "decides for a push in front of the paper's ditch (Section V-C), from the "
                    "LIPM state right after the push (no simulation).")
    p.add_argument("--forces", type=_floats, default=[0, 100, 200, 300, 400, 500, 600, 800],
                   help="push forces [N], comma-separated (default: 0,100,...,600,800)")
    p.add_argument("--gap-width", type=float, default=0.35, help="ditch width [m] (0.35)")
    p.add_argument("--push-duration", type=float, default=0.1, help="push duration [s] (0.1)")
    p.add_argument("--mass", type=float, default=paper.JAXON_MASS_KG,
                   help="robot mass [kg] (JAXON: 127)")
    p.add_argument("--time-to-liftoff", type=float, default=0.35,
                   help="remaining single-support time when the push ends [s] (0.35)")
    p.add_argument("--strategies", type=lambda s: s.split(","), default=None,
                   help="comma-separated subset of none,position,position+region,"
                        "position+time,full (default: all)")
    p.set_defaults(func=cmd_decide)

    p = sub.add_parser(
        "render", help="re-simulate one rollout of an mjx sweep alone and write a video",
        description="Rebuild one rollout of a results folder (its cell, key, layout and initial "
                    "state) from the folder's spec, simulate it alone, check that its outcome "
                    "equals the recorded one, and write an mp4 with a still at the push.")
    p.add_argument("run", type=pathlib.Path, help="results folder of an mjx sweep")
    p.add_argument("--rollout", type=int, required=True, metavar="ID", help="rollout_id")
    p.add_argument("--out", type=pathlib.Path, default=None,
                   help="video file (default: RUN/rollout-ID.mp4)")
    p.set_defaults(func=cmd_render)

    p = sub.add_parser(
        "terrain", help="draw a layout with its footholds, regions and reachable rectangle",
        description="Draw a stepping-stone layout: footholds, shrunk steppable regions, their "
                    "convex pieces and the reachable rectangle of the support foot (Fig. 4, 9b).")
    p.add_argument("spec_or_name", metavar="SPEC-OR-NAME",
                   help="a layout kind (ditch, path, field, merged) or a TOML file with a "
                        "[terrain] table")
    p.add_argument("--out", type=pathlib.Path, required=True, help="output image, e.g. terrain.png")
    p.add_argument("--seed", type=int, default=0, help="layout seed (random fields)")
    p.add_argument("--gap-width-m", type=float, default=None, help="override the gap width [m]")
    p.add_argument("--support", type=float, nargs=3, metavar=("X_M", "Y_M", "YAW_RAD"),
                   default=(0.0, -0.09, 0.0),
                   help="support foot pose (default: the right foot at the start)")
    p.add_argument("--swing", choices=("left", "right"), default="left", help="swing foot")
    p.set_defaults(func=cmd_terrain)

    p = sub.add_parser("run", help="run a single-robot scenario for N seeds on the CPU",
                       description="Run a named scenario with the capture-point walking "
                                   "controller; print each seed's outcome and 'outcomes: success "
                                   "k/N'. Flat floor: stand, step-in-place, walk-flat. Stepping "
                                   "stones and pushes (MJX, gaitlab.push): paper-ditch, "
                                   "stones-push, stones-path.")
    p.add_argument("scenario", help="stand, step-in-place, walk-flat, paper-ditch, stones-push "
                                    "or stones-path")
    p.add_argument("--strategy", default="full",
                   help="footstep strategy: none, position, position+region, position+time, full")
    p.add_argument("--seeds", type=int, default=1, help="number of seeds, 0..N-1 (1)")
    p.add_argument("--sim", choices=("mjx", "c"), default="mjx",
                   help="simulator of the flat-floor scenarios: mjx (seeds batched with vmap) or "
                        "MuJoCo C (default mjx); the push scenarios always run on MJX")
    p.add_argument("--plot", type=pathlib.Path, default=None, help="time-series figure of seed 0")
    p.add_argument("--video", type=pathlib.Path, default=None, metavar="FILE.mp4",
                   help="video of seed 0 (MuJoCo offscreen renderer; MUJOCO_GL=egl headless)")
    p.add_argument("--push-force", type=_floats, default=None,
                   help="push force(s) [N], comma-separated: one case per force, onset and seed "
                        "(paper: 400 N on 127 kg, scaled by mass: 377.95 N)")
    p.add_argument("--push-duration", type=float, default=None, help="push duration [s] (0.1)")
    p.add_argument("--push-direction", type=float, default=None,
                   help="push direction [deg], 0 = forward (+x, from behind), 90 = to the left")
    p.add_argument("--push-onset", type=_floats, default=None,
                   help="push start(s) [s], comma-separated (paper-ditch 1.2, stones-push 0.5)")
    p.add_argument("--gap-width", type=float, default=None,
                   help="ditch or stone gap width [m] (paper-ditch 0.35, stones-* 0.25)")
    p.add_argument("--out", type=pathlib.Path, default=None, metavar="DIR",
                   help="push scenarios: write a results folder (cases.csv, traces.npz, a Fig. 8 "
                        "figure, manifest.json)")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser(
        "strategies", help="the largest push each strategy survives on a push scenario",
        description="Every strategy (none, position, position+region, position+time, full) at "
                    "every force, one batch on MJX (CPU); prints the largest push survived "
                    "below the first failure as a Markdown table.")
    p.add_argument("scenario", help="paper-ditch, stones-push or stones-path")
    p.add_argument("forces", type=_floats, help="push forces [N], comma-separated")
    p.add_argument("--seed", type=int, default=0, help="initial perturbation seed (0: none)")
    p.add_argument("--out", type=pathlib.Path, default=None,
                   help="write DIR/strategies.csv (one row per case) and DIR/strategies.json")
    p.set_defaults(func=cmd_strategies)

    p = sub.add_parser("bench", help="benchmarks that print a table and write JSON",
                       description="math: batched step modification, B robots x M regions x "
                                   "N vertices; lipm: pendulum-backend rollouts per second; "
                                   "step: raw mjx.step (a, its sensors computed; a0, XLA "
                                   "left to drop them) vs controller tick vs full MJX rollout "
                                   "step; tick: one robot's controller tick after jit (us); "
                                   "profile: where the full rollout step's time goes, kernel "
                                   "time and launches per part (controller, push, physics, "
                                   "failure, statistics, freeze). All on the default JAX "
                                   "device.")
    p.add_argument("what", choices=["math", "lipm", "step", "tick", "profile"],
                   help="what to benchmark")
    p.add_argument("--batch", type=_positive_ints, default=None,
                   help="batch sizes, comma-separated (default on a CPU / GPU: math 256,1024,"
                        "4096 / 1024-65536; lipm 64,256 / 1024-16384; step 4 / 1024-32768; "
                        "profile 64 / 16384)")
    p.add_argument("--regions", type=_positive_int, default=16, help="regions per robot, M (16)")
    p.add_argument("--vertices", type=_positive_int, default=8, help="vertices per region, N (8)")
    p.add_argument("--repeats", type=_positive_int, default=20, help="timed calls per batch size (20)")
    p.add_argument("--strategy", default="full",
                   help="math, step, profile: the strategy every robot runs (full; step with "
                        "none: the pipeline without the step modification)")
    p.add_argument("--arm-momentum-drive", action="store_true",
                   help="tick: also time `full` with the COG torque driven by the arms alone "
                        "(ControllerParams.arm_momentum_drive = arms; the default drives the "
                        "arms and the waist), row full+arms")
    p.add_argument("--stones", type=_positive_ints, default=[],
                   help="step: other stone pool sizes at the base batch, e.g. 8,32 (base: 16)")
    p.add_argument("--iterations", type=_positive_ints, default=[],
                   help="step: other Newton iteration counts at the base batch, e.g. 1,2,8 "
                        "(base: 4)")
    p.add_argument("--caps", type=_caps, default=[],
                   help="step: other MJX contact caps at the base batch, -1 for none (base: 16)")
    p.add_argument("--spec", type=pathlib.Path, default=None,
                   help="step, profile: the base configuration as a sweep runs it, from its "
                        "spec: the [controller] table and the [mjx] scene and solver (stones, "
                        "caps, iterations), e.g. sweeps/force-gap.toml (default: the defaults "
                        "of ControllerParams and MjxConfig)")
    p.add_argument("--base-batch", type=_positive_int, default=None,
                   help="step: batch of the stone, iteration and cap rows (GPU 16384; CPU: the "
                        "last --batch)")
    p.add_argument("--steps", type=_positive_int, default=None,
                   help="step, profile: steps per timed call, from 0.45 s into the episode "
                        "(400: one gait cycle, its lift-off, push, decisions and landing)")
    p.add_argument("--source-depth", type=_positive_int, default=None,
                   help="profile: frames of each kernel's call path its source names, from the "
                        "rollout step's part in (default 2: e.g. humanoid/controller.py:tick:519 > "
                        "humanoid/controller.py:_decide; 5 goes inside the decision)")
    p.add_argument("--out", type=pathlib.Path, default=None,
                   help="JSON output (default: results/bench/WHAT-<backend>.json)")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser(
        "sweep", help="success rates over push force x gap width, strategy by strategy",
        description="Run every rollout of a sweep spec (a grid of push force, gap width, push "
                    "direction, onset and duration, per strategy and replicate) in batches on all "
                    "local devices, and write the results folder: the resolved spec, one row per "
                    "rollout (rollouts.csv), success rates with Wilson 95% intervals per cell "
                    "(grid.csv), a manifest and figures. A sweep that was stopped carries on "
                    "where it stopped when started again with the same --out.")
    p.add_argument("spec", nargs="?", type=pathlib.Path, metavar="SPEC.toml",
                   help="sweep spec (default: sweeps/default.toml, a few CPU minutes)")
    p.add_argument("--out", type=pathlib.Path, default=None, metavar="DIR",
                   help="results folder (default: results/<spec name without .toml>[-SIM])")
    p.add_argument("--batch-size", type=int, default=None, metavar="B",
                   help="rollouts per backend call, overriding the spec's; a multiple of the "
                        "number of devices")
    p.add_argument("--sim", choices=["lipm", "mjx"], default=None,
                   help="simulator backend, overriding the spec's: lipm (ideal pendulum with "
                        "flywheel, fast) or mjx (the humanoid); the default folder gets -SIM")
    p.add_argument("--no-plots", action="store_true", help="write the tables only, no figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser(
        "plot", help="rebuild a sweep's figures, or compare two sweeps cell by cell",
        description="Draw the figures of a results folder into RUN/figures: success-rate maps per "
                    "strategy with k/n and Wilson 95% intervals, differences against 'full', "
                    "capture statistics and landing positions; and RUN/summary.md: each "
                    "strategy's successes, the largest push force it withstands per gap width, "
                    "the cells where it is above or below 'full'. With --compare OTHER, draw "
                    "instead the cell-by-cell difference of RUN minus OTHER over the cells both "
                    "hold (e.g. the lipm and mjx backends over one grid, or a run over a "
                    "sub-grid of another's).")
    p.add_argument("run", type=pathlib.Path, metavar="RUN", help="results folder of a sweep")
    p.add_argument("--compare", type=pathlib.Path, default=None, metavar="OTHER",
                   help="results folder of a sweep sharing cells with RUN")
    p.set_defaults(func=cmd_plot)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.func(args)
    except ValueError as e:
        parser.exit(2, f"gaitlab {args.command}: error: {e}\n")


if __name__ == "__main__":
    main()
