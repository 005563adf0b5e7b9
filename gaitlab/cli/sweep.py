"""`gaitlab sweep [SPEC.toml]`: every rollout of a sweep spec into a results folder."""

import pathlib
import shlex

# The packaged default spec (gaitlab.sweep.spec.SPECS_DIR; a path here keeps --help fast).
DEFAULT_SWEEP_SPEC = pathlib.Path(__file__).resolve().parents[1] / "specs" / "default.toml"


def main(args) -> None:
    """Run the sweep; Ctrl-C stops it with a KeyboardInterrupt whose message says how many
    rollouts are in the results folder and how to go on (the command turns it into one line)."""
    from gaitlab.analysis import summary, sweep_figures
    from gaitlab.sweep import engine, spec

    path = args.spec or DEFAULT_SWEEP_SPEC
    resolved = spec.load(path, batch_size=args.batch_size, sim=args.sim)
    stem = pathlib.Path(path).stem + (f"-{args.sim}" if args.sim else "")
    out = args.out or pathlib.Path("results") / stem
    if resolved.sim == "mjx":
        from gaitlab.cli.progress import import_mjx

        import_mjx()
    try:
        manifest = engine.run(resolved, out, progress=not args.quiet)
    except KeyboardInterrupt:
        again = ["gaitlab", "sweep", str(path), "--out", str(out)] + (
            ["--sim", args.sim] if args.sim else []
        )
        raise KeyboardInterrupt(interrupted(out, resolved.n_rollouts, shlex.join(again))) from None
    print(engine.describe(manifest, out))
    print(f"wrote {summary.write(out)}")
    if not args.no_plots:
        for figure in sweep_figures.plot_run(out):
            print(f"wrote {figure}")


def interrupted(out, n_rollouts: int, command: str) -> str:
    """The line for a sweep stopped by Ctrl-C: the rollouts in out's chunk files of n_rollouts,
    and the command that carries on where it stopped."""
    from gaitlab.sweep import store

    try:
        done = sum(stop - start for start, stop in store.finished_ranges(out))
    except (OSError, ValueError):  # a folder not made yet, or chunks that overlap
        done = 0
    return (
        f"interrupted: {done}/{n_rollouts} rollouts done in {out}; run the same command "
        f"again to resume where it stopped: {command}"
    )
