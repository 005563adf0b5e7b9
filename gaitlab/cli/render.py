"""`gaitlab render RUN --rollout ID`: re-simulate one rollout of an mjx sweep and film it."""


def main(args) -> None:
    """Check the video's name (a .mp4 in an existing folder) before anything is simulated; then
    replay the rollout, with a line per phase on stderr."""
    from gaitlab.cli import outputs
    from gaitlab.cli.progress import Phases, import_mjx

    import_mjx()
    from gaitlab.analysis import replay, video

    if args.out is not None:  # the default, RUN/rollout-ID.mp4, is checked with RUN
        outputs.file("--out", args.out, outputs.VIDEO_SUFFIXES)
    video.check_renderer()
    progress = Phases()
    summary = replay.replay(args.run, args.rollout, args.out, progress=progress)
    print(
        f"rollout {args.rollout}: recorded {summary['recorded']}, replayed "
        f"{summary['replayed']}; wrote {summary['video']}"
    )
    progress.done()
