"""`gaitlab bench WHAT`: the benchmarks (math, lipm, step, tick, profile): a table and JSON."""

import datetime
import os
import pathlib
import re

from gaitlab.errors import GaitlabError


def _device_slug(jax) -> str:
    """The default device's name for a file name: the backend on a CPU ("cpu"), the device kind
    elsewhere (e.g. "NVIDIA H100 80GB HBM3")."""
    device = jax.devices()[0]
    return (
        device.platform
        if device.platform == "cpu"
        else getattr(device, "device_kind", device.platform)
    )


def _bench_base(args) -> dict:
    """bench step's and profile's base configuration fields from --spec (none without it)."""
    from gaitlab.bench import step as bench_step

    if args.spec is None:
        return {}
    return bench_step.base_from_spec(args.spec)


def default_out(what: str, device: str, now: datetime.datetime, folder=".") -> pathlib.Path:
    """A new file in folder for a benchmark's JSON: bench-WHAT-DEVICE-YYYYMMDD-HHMMSS.json, with
    -2, -3, ... added where that name (or its .png) exists, so that no earlier result (such as
    the committed results/bench/*.json) is replaced unless --out names it."""
    slug = re.sub(r"[^a-z0-9]+", "-", device.lower()).strip("-") or "device"
    stem = f"bench-{what}-{slug}-{now:%Y%m%d-%H%M%S}"
    for n in range(1, 10_000):
        path = pathlib.Path(folder) / (stem + (f"-{n}" if n > 1 else "") + ".json")
        if not path.exists() and not path.with_suffix(".png").exists():
            return path
    raise FileExistsError(f"{folder}: {stem}*.json all exist")


def main(args) -> None:
    """Check --out (a .json in an existing folder) before any benchmark runs, then run it."""
    from gaitlab.cli import outputs

    if args.out is not None:
        outputs.file("--out", args.out, (".json",))
    if args.what == "sweep" and args.spec is None:
        raise GaitlabError("--spec: bench sweep needs the spec to run, e.g. sweeps/field-push.toml")
    if args.strategies:
        from gaitlab.core import footstep

        for name in args.strategies:
            footstep.strategy_from_name(name)
    if args.what == "step":  # its configurations run in processes of their own, one device
        os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")
    if args.what == "profile":  # XLA's CPU backend traces its kernels only when asked to
        flag = "--xla_cpu_enable_xprof_traceme=true"
        if flag not in os.environ.get("XLA_FLAGS", ""):
            os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {flag}".strip()
    import jax

    from gaitlab.cli.progress import import_mjx

    import_mjx()
    from gaitlab.bench import figures as bench_figures
    from gaitlab.bench import lipm as bench_lipm
    from gaitlab.bench import math as bench_math
    from gaitlab.bench import profile as bench_profile
    from gaitlab.bench import step as bench_step
    from gaitlab.bench import tick as bench_tick
    from gaitlab.bench import timing

    cpu = jax.default_backend() == "cpu"
    out = args.out or default_out(args.what, _device_slug(jax), datetime.datetime.now())
    if args.what == "math":
        batches = args.batch or ([256, 1024, 4096] if cpu else [1024, 4096, 16384, 65536])
        rows = bench_math.run(batches, args.regions, args.vertices, args.repeats, args.strategy)
        table = bench_math.format_rows(rows)
    elif args.what == "lipm":
        batches = args.batch or ([64, 256] if cpu else [1024, 4096, 16384])
        rows = bench_lipm.run(batches, repeats=min(args.repeats, 3))
        table = bench_lipm.format_rows(rows)
    elif args.what == "tick":
        rows = bench_tick.run(
            repeats=min(args.repeats, 5),
            strategies=args.strategies or bench_tick.STRATEGIES,
            arm_momentum_drive=args.arm_momentum_drive,
        )
        table = bench_tick.format_rows(rows)
    elif args.what == "profile":
        batches = args.batch or ([64] if cpu else [bench_step.BASE_BATCH])
        rows = [
            bench_profile.profile(
                c,
                args.steps or bench_step.N_STEPS,
                repeats=min(args.repeats, 3),
                source_depth=args.source_depth or bench_profile.SOURCE_DEPTH,
            )
            for c in bench_step.configs(
                batches, base_batch=batches[-1], strategy=args.strategy, **_bench_base(args)
            )
        ]
        table = "\n".join(bench_profile.format_row(r) for r in rows)
    elif args.what == "sweep":
        from gaitlab.bench import sweep as bench_sweep

        runs = args.runs or out.with_name(out.stem + "-runs")
        rows = bench_sweep.run(args.spec, args.twin, runs)
        table = bench_sweep.format_rows(rows)
    else:
        batches = args.batch or ([4] if cpu else [1024, 4096, 16384, 32768])
        base = args.base_batch or (batches[-1] if cpu else bench_step.BASE_BATCH)
        cfgs = bench_step.configs(
            batches,
            args.stones,
            args.iterations,
            args.caps,
            base,
            args.strategy,
            **_bench_base(args),
        )
        rows = bench_step.run(
            cfgs,
            args.steps or bench_step.N_STEPS,
            repeats=min(args.repeats, 3),
            workers=2 if cpu else 8,
            on_rows=lambda rows: timing.write(rows, out, "step"),
        )
        table = bench_step.format_rows(rows) + "\n" + bench_step.format_breakdown(rows)
    print(f"device: {timing.device_name()}")
    print(table)
    doc = timing.write(rows, out, args.what)
    print(f"wrote {out}")
    if args.what == "step":
        print(f"wrote {bench_figures.plot_step(doc, out.with_suffix('.png'))}")
