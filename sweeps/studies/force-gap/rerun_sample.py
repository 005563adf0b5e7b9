"""Does a committed map still hold at today's code? A sample of its rollouts run again here
(gaitlab.sweep.rerun: the same cells, layouts and start perturbations), outcome by outcome
against the committed rollouts table, per strategy.

A strategy whose code did not change between the map's commit and this one measures the
agreement that the device and batch shape alone allow (outcomes on an edge follow float
rounding); a strategy that changed and agrees as often did not move beyond it.

The sample: the chosen strategies' rollouts of one replicate (or of all, --replicate -1) over
every N-th gap width, optionally only those that commanded at least --min-commanded-nms of
angular impulse or were pushed at least --min-abs-direction-deg off forward, then --sample of
them drawn at random (seed 0).

Run from the repository root, e.g.:
    python sweeps/studies/force-gap/rerun_sample.py results/force-gap \\
        --strategies full,position+time --replicate 0 --gap-stride 2 [--csv OUT] [--json OUT]
    python sweeps/studies/force-gap/rerun_sample.py results/field-push --strategies full \\
        --replicate -1 --gap-stride 1 --min-commanded-nms 1 --min-abs-direction-deg 30 \\
        --sample 160 --csv OUT
"""

import argparse
import json
import pathlib


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("run", type=pathlib.Path, help="a sweep's results folder")
    parser.add_argument(
        "--strategies", default="full,position+time", help="strategies, comma-separated"
    )
    parser.add_argument(
        "--replicate", type=int, default=0, help="the replicate re-run per cell (-1: all)"
    )
    parser.add_argument(
        "--gap-stride", type=int, default=2, help="every N-th gap width of the grid"
    )
    parser.add_argument("--min-commanded-nms", type=float, default=None)
    parser.add_argument("--min-abs-direction-deg", type=float, default=None)
    parser.add_argument("--sample", type=int, default=None, help="this many of them at random")
    parser.add_argument("--batch-size", type=int, default=160)
    parser.add_argument("--csv", type=pathlib.Path, default=None, help="the re-run rollouts")
    parser.add_argument("--json", type=pathlib.Path, default=None, help="the agreement")
    args = parser.parse_args()

    import jax
    import numpy as np

    from gaitlab import provenance
    from gaitlab.analysis import agreement
    from gaitlab.sweep import rerun, store

    spec = store.read_spec(args.run)
    _, _, rows = store.read_tables(args.run)
    strategies = args.strategies.split(",")
    gaps = np.unique(rows["gap_width_m"])[:: args.gap_stride]
    chosen = np.isin(rows["strategy"], strategies) & np.isin(rows["gap_width_m"], gaps)
    if args.replicate >= 0:
        chosen &= rows["replicate"] == args.replicate
    if args.min_commanded_nms is not None:
        chosen &= rows["commanded_angular_impulse_nms"] >= args.min_commanded_nms
    if args.min_abs_direction_deg is not None:
        chosen &= np.abs(rows["push_direction_deg"]) >= args.min_abs_direction_deg
    ids = rows["rollout_id"][chosen]
    if args.sample is not None and args.sample < len(ids):
        ids = np.sort(np.random.default_rng(0).choice(ids, args.sample, replace=False))
    print(f"{len(ids)} rollouts of {args.run}: {', '.join(strategies)}", flush=True)
    table = rerun.rerun(spec, ids, batch_size=args.batch_size)
    out = {
        "run": str(args.run),
        "git": provenance.git_state(),
        "device": str(jax.devices()[0].device_kind),
        "n": int(len(ids)),
        "strategies": {},
    }
    for strategy in strategies:
        now = {k: v[table["strategy"] == strategy] for k, v in table.items()}
        mine = (rows["strategy"] == strategy) & np.isin(rows["rollout_id"], now["rollout_id"])
        committed = {k: v[mine] for k, v in rows.items()}
        agree = agreement.agreement(now, committed)  # paired by cell, replicate and id
        out["strategies"][strategy] = agree | {
            "successes_now": int(np.sum(now["success"])),
            "successes_committed": int(np.sum(committed["success"])),
        }
        print(agreement.describe(agree, f"{strategy} now", "committed"), end="")
        print(
            f"successes: {out['strategies'][strategy]['successes_now']} now, "
            f"{out['strategies'][strategy]['successes_committed']} committed"
        )
    if args.csv:
        store.write_csv(args.csv, table)
    if args.json:
        args.json.write_text(json.dumps(out, indent=1) + "\n")
        print("wrote", args.json)


if __name__ == "__main__":
    main()
