"""The realized share of the commanded COG torque's angular impulse over a sweep's `full`
rollouts (the rollouts table's angular impulse columns, gaitlab.sim.mjx.rollout.results):
quantiles (over the rollouts that commanded at least RATIO_MIN_IMPULSE_NMS) of the whole
body's share (angular_impulse_ratio) and of the drive joints' share (drive_impulse_ratio),
for the rollouts whose commanded impulse is within what the drive keeps over one nominal swing
(humanoid.arm_drive.DELIVERABLE at gait.GaitParams.single_support_s, about y, the larger sign)
and for the others, per push force; per world axis and sign where the table has the per-axis
columns (the drive's x and y impulse against the commanded one, over the rollouts that
commanded at least RATIO_MIN_IMPULSE_NMS about that axis, within that sign's one-swing
impulse); and the successes of `full` against `position+time` per cell.

Run from the repository root, after `gaitlab sweep sweeps/studies/arm-drive/impulse.toml
--out RUN`:
    python sweeps/studies/arm-drive/impulse_distribution.py RUN [--json OUT]
RUN may also be a rollouts table (.csv or .csv.gz), e.g. one that
sweeps/studies/force-gap/rerun_sample.py wrote.
"""

import argparse
import json
import pathlib

QUANTILES = (0.1, 0.25, 0.5, 0.75, 0.9)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "run", type=pathlib.Path, help="a sweep's results folder or a rollouts table"
    )
    parser.add_argument("--json", type=pathlib.Path, default=None, help="write the numbers here")
    parser.add_argument("--drive", default="arms_waist", help="the run's ArmDrive (its bound)")
    args = parser.parse_args()

    import numpy as np

    from gaitlab.humanoid import arm_drive, gait
    from gaitlab.sim.mjx.rollout import RATIO_MIN_IMPULSE_NMS
    from gaitlab.sweep import store

    rows = store.read_csv(args.run) if args.run.is_file() else store.read_tables(args.run)[2]
    swing_s = gait.GaitParams().single_support_s
    deliverable = arm_drive.DELIVERABLE[arm_drive.ArmDrive[args.drive.upper()]]
    bound = np.asarray(deliverable.swing_impulse_nms(swing_s), np.float64)  # (axis, sign)
    capacity = float(bound[1].max())
    # the ratios apply from RATIO_MIN_IMPULSE_NMS commanded on (NaN below)
    full = (rows["strategy"] == "full") & (
        rows["commanded_angular_impulse_nms"] >= RATIO_MIN_IMPULSE_NMS
    )
    within = rows["commanded_angular_impulse_nms"] <= capacity
    out = {"capacity_nms": capacity, "swing_s": swing_s, "groups": {}}

    def describe(label, sel):
        n = int(sel.sum())
        group = {"n": n}
        line = f"{label}: {n} rollouts"
        if n:
            for name in ("angular_impulse_ratio", "drive_impulse_ratio"):
                q = np.quantile(rows[name][sel].astype(float), QUANTILES)
                group[name] = dict(zip([f"q{int(100 * p)}" for p in QUANTILES], q.tolist()))
                group[name]["share_at_least_0.8"] = float(np.mean(rows[name][sel] >= 0.8))
                group[name]["share_negative"] = float(np.mean(rows[name][sel] < 0))
                line += (
                    f"\n  {name}: quantiles 10/25/50/75/90 % "
                    + " ".join(f"{v:+.2f}" for v in q)
                    + f"; >= 0.8 in {100 * group[name]['share_at_least_0.8']:.0f} %, "
                    f"< 0 in {100 * group[name]['share_negative']:.0f} %"
                )
            group["commanded_nms_median"] = float(
                np.median(rows["commanded_angular_impulse_nms"][sel])
            )
            line += f"\n  commanded impulse median {group['commanded_nms_median']:.1f} N m s"
        out["groups"][label] = group
        print(line)

    describe("full, all with a command", full)
    describe(f"full, commanded <= {capacity:g} N m s", full & within)
    describe(f"full, commanded > {capacity:g} N m s", full & ~within)
    for force in np.unique(rows["push_force_n"]):
        describe(f"full, {force:.0f} N", full & (rows["push_force_n"] == force))
    if "commanded_angular_impulse_x_nms" in rows:
        out["axes"] = {}
        for i, axis in enumerate("xy"):
            commanded = rows[f"commanded_angular_impulse_{axis}_nms"].astype(float)
            drive = rows[f"drive_angular_impulse_{axis}_nms"].astype(float)
            on_axis = (rows["strategy"] == "full") & (np.abs(commanded) >= RATIO_MIN_IMPULSE_NMS)
            share = drive[on_axis] / commanded[on_axis]
            positive = commanded[on_axis] > 0
            within_axis = np.abs(commanded[on_axis]) <= np.where(positive, bound[i, 1], bound[i, 0])
            group = {
                "n": int(on_axis.sum()),
                "bound_nms": {"negative": float(bound[i, 0]), "positive": float(bound[i, 1])},
            }
            line = f"full, about {axis}: {group['n']} rollouts command >= {RATIO_MIN_IMPULSE_NMS:g}"
            for label, sel in (
                ("all", np.ones_like(share, bool)),
                ("within", within_axis),
                ("within_negative", within_axis & ~positive),
                ("within_positive", within_axis & positive),
            ):
                if sel.any():
                    q = np.quantile(share[sel], QUANTILES)
                    group[label] = dict(
                        n=int(sel.sum()),
                        share_at_least_0_8=float(np.mean(share[sel] >= 0.8)),
                        share_negative=float(np.mean(share[sel] < 0)),
                        commanded_abs_median_nms=float(np.median(np.abs(commanded[on_axis][sel]))),
                        **{f"q{int(100 * p)}": v for p, v in zip(QUANTILES, q.tolist())},
                    )
                    line += (
                        f"\n  {label} ({int(sel.sum())}"
                        + (
                            f", |commanded| <= {bound[i, 0]:g} (-) / {bound[i, 1]:g} (+) N m s"
                            if label.startswith("within")
                            else ""
                        )
                        + "): drive/commanded quantiles 10/25/50/75/90 % "
                        + " ".join(f"{v:+.2f}" for v in q)
                        + f"; >= 0.8 in {100 * group[label]['share_at_least_0_8']:.0f} %"
                        + f", < 0 in {100 * group[label]['share_negative']:.0f} %"
                    )
            out["axes"][axis] = group
            print(line)
    if np.any(rows["strategy"] == "position+time"):
        print("\nsuccesses per cell, full / position+time:")
        cells = {}
        for force in np.unique(rows["push_force_n"]):
            for gap in np.unique(rows["gap_width_m"]):
                cell = (rows["push_force_n"] == force) & (rows["gap_width_m"] == gap)
                k = {
                    s: int(rows["success"][cell & (rows["strategy"] == s)].sum())
                    for s in ("full", "position+time")
                }
                n = int((cell & (rows["strategy"] == "full")).sum())
                cells[f"{force:.0f} N x {gap:g} m"] = dict(n=n, **k)
                print(f"  {force:.0f} N x {gap:g} m: {k['full']}/{n} / {k['position+time']}/{n}")
        out["cells"] = cells
    if args.json:
        args.json.write_text(json.dumps(out, indent=1) + "\n")
        print("wrote", args.json)


if __name__ == "__main__":
    main()
