"""`full` on chosen cells of a committed force-gap sweep (default results/force-gap-cpu), re-run
with other [controller] settings (gaitlab.sweep.rerun: the same rollout ids, so the same
layouts and initial perturbations), against the committed outcomes: per cell the successes and
the mean failure time, and the realized share of the commanded angular impulse.

Run from the repository root, e.g.:
    python sweeps/studies/waist-drive/cells_run.py --drive arms --replicates 6 \\
        --cells 400:0.35,600:0.2 --out /tmp/cells.json
"""

import argparse
import json
import pathlib


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--run",
        type=pathlib.Path,
        default=pathlib.Path("results/force-gap-cpu"),
        help="a sweep's results folder (spec.toml, rollouts.csv)",
    )
    parser.add_argument(
        "--drive",
        default=None,
        help="ControllerParams.arm_momentum_drive: arms or arms_waist (default: the controller's)",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="another [controller] field, e.g. --set swing_speed_max_mps=1.2",
    )
    parser.add_argument("--replicates", type=int, default=6, help="replicates 0..R-1 of each cell")
    parser.add_argument(
        "--cells", default="400:0.35,400:0.5,600:0.35,600:0.5", help="FORCE:GAP,... [N:m]"
    )
    parser.add_argument("--strategy", default="full")
    parser.add_argument("--out", type=pathlib.Path, default=None, help="JSON of the rows")
    args = parser.parse_args()

    import numpy as np

    from gaitlab.humanoid import arm_drive
    from gaitlab.sweep import rerun, store

    spec, _, committed = store.read_tables(args.run)
    overrides = dict(kv.split("=", 1) for kv in args.set)
    overrides = {k: float(v) for k, v in overrides.items()}
    if args.drive:
        overrides["arm_momentum_drive"] = float(arm_drive.ArmDrive[args.drive.upper()].value)
    cells = [tuple(float(x) for x in c.split(":")) for c in args.cells.split(",")]
    pick = np.zeros(len(committed["rollout_id"]), bool)
    for force, gap in cells:
        pick |= np.isclose(committed["push_force_n"], force) & np.isclose(
            committed["gap_width_m"], gap
        )
    pick &= (committed["strategy"] == args.strategy) & (committed["replicate"] < args.replicates)
    ids = committed["rollout_id"][pick]
    table = rerun.rerun(spec, ids, overrides)
    rows = []
    for force, gap in cells:
        mine = np.isclose(table["push_force_n"], force) & np.isclose(table["gap_width_m"], gap)
        then = (
            pick
            & np.isclose(committed["push_force_n"], force)
            & np.isclose(committed["gap_width_m"], gap)
        )
        fail_then = committed["failure_time_s"][then].astype(float)
        fail_now = table["failure_time_s"][mine].astype(float)
        row = dict(
            push_force_n=force,
            gap_width_m=gap,
            n=int(mine.sum()),
            committed_successes=int(np.sum(committed["success"][then].astype(bool))),
            successes=int(np.sum(table["success"][mine])),
            committed_mean_failure_s=(
                float(np.nanmean(fail_then)) if np.isfinite(fail_then).any() else None
            ),
            mean_failure_s=(float(np.nanmean(fail_now)) if np.isfinite(fail_now).any() else None),
            commanded_angular_impulse_nms=float(
                np.mean(table["commanded_angular_impulse_nms"][mine])
            ),
            realized_angular_impulse_nms=float(
                np.mean(table["realized_angular_impulse_nms"][mine])
            ),
            drive_angular_impulse_nms=float(np.mean(table["drive_angular_impulse_nms"][mine])),
        )
        rows.append(row)
        print(
            f"{force:.0f} N x {gap} m: {row['successes']}/{row['n']} "
            f"(committed {row['committed_successes']}/{row['n']}); impulse commanded "
            f"{row['commanded_angular_impulse_nms']:.1f}, realized "
            f"{row['realized_angular_impulse_nms']:+.1f}, drive "
            f"{row['drive_angular_impulse_nms']:+.1f} N m s",
            flush=True,
        )
    if args.out:
        args.out.write_text(
            json.dumps(
                dict(
                    run=str(args.run),
                    overrides=overrides,
                    rows=rows,
                    rollouts={k: np.asarray(v).tolist() for k, v in table.items()},
                ),
                indent=1,
            )
            + "\n"
        )
        print("wrote", args.out)


if __name__ == "__main__":
    main()
