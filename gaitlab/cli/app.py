"""The `gaitlab` command: the parser, the dispatch to each subcommand's module (gaitlab.cli.info,
decide, render, terrain, run, bench, sweep, plot; each imports its library modules when it runs,
so `gaitlab --help` stays fast) and the one-line error handling."""

import argparse
import ctypes.util
import importlib
import math
import os
import pathlib
import re
import sys

from gaitlab.sim import limits

# Offscreen rendering on headless Linux: MuJoCo picks its OpenGL backend when it is first
# imported, so this must be set before any subcommand imports it. Only where libEGL exists:
# elsewhere (macOS, a machine without EGL) `import mujoco` would fail with MUJOCO_GL=egl.
if sys.platform.startswith("linux") and ctypes.util.find_library("EGL"):
    os.environ.setdefault("MUJOCO_GL", "egl")

EXIT_INTERRUPTED = 130  # 128 + SIGINT, as shells report a command stopped by Ctrl-C
# A value that starts with a minus and a digit ("-100", "-5,100", "-.5"): no option of gaitlab
# looks like that, so it is a (negative) value, which the command then refuses or takes.
_NEGATIVE_VALUE = re.compile(r"-\.?\d")


class _Parser(argparse.ArgumentParser):
    """argparse with the command's conventions: a usage error is one line (naming the argument
    and what is allowed, pointing to --help), and a value with a leading minus is a value."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see `{self.prog} --help`)\n")

    def _parse_optional(self, arg_string):
        if _NEGATIVE_VALUE.match(arg_string):
            return None
        return super()._parse_optional(arg_string)


def _number(text):
    """A finite number that fits float32 (every number reaches the device as float32)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value) or abs(value) > limits.FLOAT32_MAX:
        raise argparse.ArgumentTypeError(
            f"expected a finite number of at most "
            f"{limits.FLOAT32_MAX:.3g} in size (float32), "
            f"got {text!r}"
        )
    return value


def _floats(text):
    """A non-empty comma-separated list of finite numbers that fit float32."""
    parts = [x for x in text.split(",") if x.strip()]
    if not parts:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers (at least one), got {text!r}"
        )
    try:
        return [_number(x) for x in parts]
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated finite numbers (float32), got {text!r}"
        ) from None


def _seed(text):
    """A seed: an integer in [0, 2**32 - 1] (jax.random.PRNGKey takes a uint32)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer seed, got {text!r}") from None
    if not 0 <= value <= limits.MAX_SEED:
        raise argparse.ArgumentTypeError(f"expected a seed in [0, {limits.MAX_SEED}], got {text!r}")
    return value


def _ints(text):
    try:
        return [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated integers, got {text!r}"
        ) from None


def _positive_ints(text):
    values = _ints(text)
    if any(v < 1 for v in values):
        raise argparse.ArgumentTypeError(
            f"expected comma-separated positive integers, got {text!r}"
        )
    return values


def _caps(text):
    values = _ints(text)
    if any(v < 1 and v != -1 for v in values):
        raise argparse.ArgumentTypeError(
            f"expected comma-separated contact caps, each positive or -1 (none), got {text!r}"
        )
    return values


def _positive_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _vertices(text):
    value = _positive_int(text)
    if value < 4:
        raise argparse.ArgumentTypeError(
            f"expected an integer >= 4 (a region holds the support sole's 4 corners), got {text!r}"
        )
    return value


def _command(module: str, function: str = "main"):
    """The subcommand function `function` of gaitlab.cli.<module>, imported when it is called."""

    def call(args):
        return getattr(importlib.import_module(f"gaitlab.cli.{module}"), function)(args)

    return call


def build_parser() -> argparse.ArgumentParser:
    from gaitlab.core import paper  # plain constants: keeps --help fast

    parser = _Parser(
        prog="gaitlab",
        description="Humanoid push recovery on sparse footholds (Kojio et al.), batched in JAX.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser("info", help="versions of gaitlab and its dependencies, JAX devices")
    p.set_defaults(func=_command("info"))

    p = sub.add_parser(
        "decide",
        help="footstep decisions for the paper's ditch scenario across push forces",
        description="Print the landing point, step time and COG torque that each strategy "
        "decides for a push in front of the paper's ditch (Section V-C), from the "
        "LIPM state right after the push (no simulation).",
    )
    p.add_argument(
        "--forces",
        type=_floats,
        default=[0, 100, 200, 300, 400, 500, 600, 800],
        help="push forces [N], comma-separated (default: 0,100,...,600,800)",
    )
    p.add_argument("--gap-width", type=_number, default=0.35, help="ditch width [m] (0.35)")
    p.add_argument("--push-duration", type=_number, default=0.1, help="push duration [s] (0.1)")
    p.add_argument(
        "--mass", type=_number, default=paper.JAXON_MASS_KG, help="robot mass [kg] (JAXON: 127)"
    )
    p.add_argument(
        "--time-to-liftoff",
        type=_number,
        default=0.35,
        help="remaining single-support time when the push ends [s] (0.35)",
    )
    p.add_argument(
        "--strategies",
        type=lambda s: s.split(","),
        default=None,
        help="comma-separated subset of none,position,position+region,"
        "position+time,full,capture-region,dcm-timing (default: all)",
    )
    p.set_defaults(func=_command("decide"))

    p = sub.add_parser(
        "render",
        help="re-simulate one rollout of an mjx sweep alone and write a video",
        description="Rebuild one rollout of a results folder (its cell, key, layout and initial "
        "state) from the folder's spec, simulate it alone, check that its outcome "
        "equals the recorded one, and write an mp4 with a still at the push.",
    )
    p.add_argument("run", type=pathlib.Path, help="results folder of an mjx sweep")
    p.add_argument("--rollout", type=int, required=True, metavar="ID", help="rollout_id")
    p.add_argument(
        "--out", type=pathlib.Path, default=None, help="video file (default: RUN/rollout-ID.mp4)"
    )
    p.set_defaults(func=_command("render"))

    p = sub.add_parser(
        "terrain",
        help="draw a layout with its footholds, regions and reachable rectangle",
        description="Draw a stepping-stone layout: footholds, shrunk steppable regions, their "
        "convex pieces and the reachable rectangle of the support foot (Fig. 4, 9b).",
    )
    p.add_argument(
        "spec_or_name",
        metavar="SPEC-OR-NAME",
        help="a layout kind (ditch, path, field, merged) or a TOML file with a [terrain] table",
    )
    p.add_argument("--out", type=pathlib.Path, required=True, help="output image, e.g. terrain.png")
    p.add_argument("--seed", type=_seed, default=0, help="layout seed (random fields)")
    p.add_argument("--gap-width-m", type=_number, default=None, help="override the gap width [m]")
    p.add_argument(
        "--support",
        type=_number,
        nargs=3,
        metavar=("X_M", "Y_M", "YAW_RAD"),
        default=(0.0, -0.09, 0.0),
        help="support foot pose (default: the right foot at the start)",
    )
    p.add_argument("--swing", choices=("left", "right"), default="left", help="swing foot")
    p.set_defaults(func=_command("terrain", "run"))

    p = sub.add_parser(
        "run",
        help="run a single-robot scenario for N seeds on the CPU",
        description="Run a named scenario with the capture-point walking "
        "controller; print each seed's outcome and 'outcomes: success "
        "k/N'. Flat floor: stand, step-in-place, walk-flat. Stepping "
        "stones and pushes (MJX, gaitlab.push): paper-ditch, "
        "stones-push, stones-path.",
    )
    p.add_argument(
        "scenario", help="stand, step-in-place, walk-flat, paper-ditch, stones-push or stones-path"
    )
    p.add_argument(
        "--strategy",
        default="full",
        help="footstep strategy: none, position, position+region, position+time, full, "
        "capture-region, dcm-timing",
    )
    p.add_argument("--seeds", type=_positive_int, default=1, help="number of seeds, 0..N-1 (1)")
    p.add_argument(
        "--sim",
        choices=("mjx", "c"),
        default=None,
        help="simulator of the flat-floor scenarios: mjx (seeds batched with vmap) or "
        "MuJoCo C (default mjx); the push scenarios run on MJX only",
    )
    p.add_argument("--plot", type=pathlib.Path, default=None, help="time-series figure of seed 0")
    p.add_argument(
        "--video",
        type=pathlib.Path,
        default=None,
        metavar="FILE.mp4",
        help="video of seed 0 (MuJoCo offscreen renderer; MUJOCO_GL=egl headless)",
    )
    p.add_argument(
        "--push-force",
        type=_floats,
        default=None,
        help="push force(s) [N], comma-separated: one case per force, onset and seed "
        "(paper: 400 N on 127 kg, scaled by mass: 377.95 N)",
    )
    p.add_argument("--push-duration", type=_number, default=None, help="push duration [s] (0.1)")
    p.add_argument(
        "--push-direction",
        type=_number,
        default=None,
        help="push direction [deg], 0 = forward (+x, from behind), 90 = to the left",
    )
    p.add_argument(
        "--push-onset",
        type=_floats,
        default=None,
        help="push start(s) [s], comma-separated (paper-ditch 1.2, stones-push 0.5)",
    )
    p.add_argument(
        "--gap-width",
        type=_number,
        default=None,
        help="ditch or stone gap width [m] (paper-ditch 0.35, stones-* 0.25)",
    )
    p.add_argument(
        "--out",
        type=pathlib.Path,
        default=None,
        metavar="DIR",
        help="push scenarios: write a results folder (cases.csv, traces.npz, a Fig. 8 "
        "figure, manifest.json)",
    )
    p.set_defaults(func=_command("run"))

    p = sub.add_parser(
        "strategies",
        help="the largest push each strategy survives on a push scenario",
        description="Every strategy (none, position, position+region, position+time, full, "
        "capture-region, dcm-timing) at "
        "every force, one batch on MJX (CPU); prints the largest push survived "
        "below the first failure as a Markdown table.",
    )
    p.add_argument("scenario", help="paper-ditch, stones-push or stones-path")
    p.add_argument("forces", type=_floats, help="push forces [N], comma-separated")
    p.add_argument("--seed", type=_seed, default=0, help="initial perturbation seed (0: none)")
    p.add_argument(
        "--out",
        type=pathlib.Path,
        default=None,
        help="write DIR/strategies.csv (one row per case) and DIR/strategies.json",
    )
    p.set_defaults(func=_command("run", "main_strategies"))

    p = sub.add_parser(
        "bench",
        help="benchmarks that print a table and write JSON",
        description="math: batched step modification, B robots x M regions x "
        "N vertices; lipm: pendulum-backend rollouts per second; "
        "step: raw mjx.step (a, its sensors computed; a0, XLA "
        "left to drop them) vs controller tick vs full MJX rollout "
        "step; tick: one robot's controller tick after jit (us); "
        "profile: where the full rollout step's time goes, kernel "
        "time and launches per part (controller, push, physics, "
        "failure, statistics, freeze); sweep: a sweep spec and its "
        "twin on a fixed terrain (same cells and batch), time per "
        "rollout with the host's work. All on the default JAX "
        "device.",
    )
    p.add_argument(
        "what",
        choices=["math", "lipm", "step", "tick", "profile", "sweep"],
        help="what to benchmark",
    )
    p.add_argument(
        "--batch",
        type=_positive_ints,
        default=None,
        help="batch sizes, comma-separated (default on a CPU / GPU: math 256,1024,"
        "4096 / 1024-65536; lipm 64,256 / 1024-16384; step 4 / 1024-32768; "
        "profile 64 / 16384)",
    )
    p.add_argument("--regions", type=_positive_int, default=16, help="regions per robot, M (16)")
    p.add_argument("--vertices", type=_vertices, default=8, help="vertices per region, N (8)")
    p.add_argument(
        "--repeats", type=_positive_int, default=20, help="timed calls per batch size (20)"
    )
    p.add_argument(
        "--strategy",
        default="full",
        help="math, step, profile: the strategy every robot runs (full; step with "
        "none: the pipeline without the step modification)",
    )
    p.add_argument(
        "--strategies",
        type=lambda s: s.split(","),
        default=None,
        help="tick: the strategies timed, comma-separated (default none,position,full)",
    )
    p.add_argument(
        "--arm-momentum-drive",
        action="store_true",
        help="tick: also time `full` with the COG torque driven by the arms alone "
        "(ControllerParams.arm_momentum_drive = arms; the default drives the "
        "arms and the waist), row full+arms",
    )
    p.add_argument(
        "--stones",
        type=_positive_ints,
        default=[],
        help="step: other stone pool sizes at the base batch, e.g. 8,32 (base: 16)",
    )
    p.add_argument(
        "--iterations",
        type=_positive_ints,
        default=[],
        help="step: other Newton iteration counts at the base batch, e.g. 1,2,8 (base: 4)",
    )
    p.add_argument(
        "--caps",
        type=_caps,
        default=[],
        help="step: other MJX contact caps at the base batch, -1 for none (base: 16)",
    )
    p.add_argument(
        "--spec",
        type=pathlib.Path,
        default=None,
        help="step, profile: the base configuration as a sweep runs it, from its "
        "spec: the [controller] table and the [mjx] scene and solver (stones, "
        "caps, iterations), e.g. sweeps/force-gap.toml (default: the defaults "
        "of ControllerParams and MjxConfig); sweep: the spec to run "
        "(required)",
    )
    p.add_argument(
        "--twin",
        choices=["ditch"],
        default="ditch",
        help="sweep: the fixed terrain the spec's sweep is compared with, run on "
        "the same cells (ditch: the paper's)",
    )
    p.add_argument(
        "--runs",
        type=pathlib.Path,
        default=None,
        help="sweep: the folder that holds both sweeps' results folders, "
        "<scenario> and <scenario>-<twin> (finished ones are read, not re-run; "
        "default: bench-sweep-runs beside --out)",
    )
    p.add_argument(
        "--base-batch",
        type=_positive_int,
        default=None,
        help="step: batch of the stone, iteration and cap rows (GPU 16384; CPU: the last --batch)",
    )
    p.add_argument(
        "--steps",
        type=_positive_int,
        default=None,
        help="step, profile: steps per timed call, from 0.45 s into the episode "
        "(400: one gait cycle, its lift-off, push, decisions and landing)",
    )
    p.add_argument(
        "--source-depth",
        type=_positive_int,
        default=None,
        help="profile: frames of each kernel's call path its source names, from the "
        "rollout step's part in (default 2: e.g. humanoid/controller.py:tick:519 > "
        "humanoid/controller.py:_decide; 5 goes inside the decision)",
    )
    p.add_argument(
        "--out",
        type=pathlib.Path,
        default=None,
        help="JSON output, replaced if it exists (step: and its figure, the same name "
        "in .png); default: a new file bench-WHAT-<device>-<time>.json in the "
        "current folder",
    )
    p.set_defaults(func=_command("bench"))

    p = sub.add_parser(
        "sweep",
        help="success rates over push force x gap width, strategy by strategy",
        description="Run every rollout of a sweep spec (a grid of push force, gap width, push "
        "direction, onset and duration, per strategy and replicate) in batches on all "
        "local devices, and write the results folder: the resolved spec, one row per "
        "rollout (rollouts.csv), success rates with Wilson 95% intervals per cell "
        "(grid.csv), a manifest and figures. A sweep that was stopped carries on "
        "where it stopped when started again with the same --out.",
    )
    p.add_argument(
        "spec",
        nargs="?",
        type=pathlib.Path,
        metavar="SPEC.toml",
        help="sweep spec (default: sweeps/default.toml, a few CPU minutes)",
    )
    p.add_argument(
        "--out",
        type=pathlib.Path,
        default=None,
        metavar="DIR",
        help="results folder (default: results/<spec name without .toml>[-SIM])",
    )
    p.add_argument(
        "--batch-size",
        type=int,
        default=None,
        metavar="B",
        help="rollouts per backend call, overriding the spec's; a multiple of the "
        "number of devices",
    )
    p.add_argument(
        "--sim",
        choices=["lipm", "mjx"],
        default=None,
        help="simulator backend, overriding the spec's: lipm (ideal pendulum with "
        "flywheel, fast) or mjx (the humanoid); the default folder gets -SIM",
    )
    p.add_argument("--no-plots", action="store_true", help="write the tables only, no figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_command("sweep"))

    p = sub.add_parser(
        "plot",
        help="rebuild a sweep's figures, or compare two sweeps cell by cell",
        description="Draw the figures of a results folder into RUN/figures: success-rate maps per "
        "strategy with k/n and Wilson 95% intervals, differences against 'full', "
        "capture statistics and landing positions; and RUN/summary.md: each "
        "strategy's successes, the largest push force it withstands per gap width, "
        "the cells where it is above or below 'full'. With --compare OTHER, draw "
        "instead the cell-by-cell difference of RUN minus OTHER over the cells both "
        "hold (e.g. the lipm and mjx backends over one grid, or a run over a "
        "sub-grid of another's).",
    )
    p.add_argument("run", type=pathlib.Path, metavar="RUN", help="results folder of a sweep")
    p.add_argument(
        "--compare",
        type=pathlib.Path,
        default=None,
        metavar="OTHER",
        help="results folder of a sweep sharing cells with RUN",
    )
    p.set_defaults(func=_command("plot"))
    return parser


def _one_line(error: BaseException) -> str:
    """error's message on one line (its lines joined by '; '), or its type where it has none."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    return "; ".join(lines) or type(error).__name__


def main(argv=None):
    """Run `gaitlab ARGV`. A refusal of a bad input (GaitlabError or another ValueError) is one
    line on stderr, `gaitlab COMMAND: error: ...`, exit status 2, and so is a usage error; a file
    that cannot be read or written (OSError) is one line, exit status 1; Ctrl-C is one line
    saying where the command stopped, exit status 130. Progress goes to stderr, results to
    stdout."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.func(args)
    except ValueError as e:
        parser.exit(2, f"gaitlab {args.command}: error: {_one_line(e)}\n")
    except OSError as e:
        where = f"{e.filename}: {e.strerror}" if e.filename and e.strerror else _one_line(e)
        parser.exit(1, f"gaitlab {args.command}: error: {where}\n")
    except KeyboardInterrupt as e:
        parser.exit(
            EXIT_INTERRUPTED,
            f"gaitlab {args.command}: {_one_line(e) if e.args else 'interrupted'}\n",
        )


if __name__ == "__main__":
    main()
