"""What the arms-and-waist drive delivers for torques held over a whole swing, standing in MuJoCo
C (gaitlab.sim.drive_capacity.held_command): per axis direction (+-x, +-y) and held torque, the
drive joints' angular impulse at the end of the hold and its peak, against the commanded
|tau| t; then, per drive, direction and swing duration, the one-swing impulse of
humanoid.arm_drive.DELIVERABLE: the largest impulse that, held evenly over the swing, the drive
joints still keep at >= 80 % when it ends (drive_capacity.swing_impulse). The decision spreads
one swing's impulse over the swing's remaining time, so it commands weaker torques held longer
than deliverable.py's 0.1 s, and a joint range (the waist's 0.2 rad of backward travel) can
end the delivery before the hold does.

Run from the repository root:
    python sweeps/studies/arm-drive/swing_holds.py [--swing-s 0.5]
        [--bound-swings-s 0.3,0.4,0.5,0.6,0.8,1.0,1.4,1.9]
        [--out results/arm-drive/swing-holds.json]
"""

import argparse
import json
import pathlib
import time

DIRECTIONS = {"+x": (1.0, 0.0), "-x": (-1.0, 0.0), "+y": (0.0, 1.0), "-y": (0.0, -1.0)}
# Held torques [N m]: about y up to the y bound's 228 N m, about x up to its 44 N m; the middle
# ones are one swing's impulse bound (26.5 and 6.5 N m s) spread over 0.5 s.
TORQUES_NM = {"x": (5.0, 13.0, 25.0, 44.0), "y": (15.0, 30.0, 53.0, 100.0, 228.0)}


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--swing-s", type=float, default=0.5, help="hold duration [s]")
    parser.add_argument(
        "--bound-swings-s",
        default="0.3,0.4,0.5,0.6,0.8,1.0,1.4,1.9",  # arm_drive.DELIVERABLE's swing_s
        help="swing durations of the one-swing impulse, comma-separated [s]",
    )
    parser.add_argument(
        "--out", type=pathlib.Path, default=pathlib.Path("results/arm-drive/swing-holds.json")
    )
    args = parser.parse_args()

    import numpy as np

    from gaitlab.humanoid import arm_drive
    from gaitlab.sim import drive_capacity

    drive = arm_drive.ArmDrive.ARMS_WAIST
    rows = []
    for label, direction in DIRECTIONS.items():
        for torque in TORQUES_NM[label[1]]:
            t0 = time.perf_counter()
            impulse = drive_capacity.held_command(
                drive, torque * np.asarray(direction), args.swing_s
            )
            commanded = torque * args.swing_s
            row = dict(
                direction=label,
                torque_nm=torque,
                commanded_nms=commanded,
                final_nms=float(impulse[-1]),
                peak_nms=float(np.max(impulse)),
                final_share=float(impulse[-1] / commanded),
            )
            rows.append(row)
            print(
                f"{label} {torque:6.1f} N m for {args.swing_s} s: commanded {commanded:6.2f}, "
                f"final {row['final_nms']:6.2f}, peak {row['peak_nms']:6.2f} N m s, share "
                f"{row['final_share']:5.2f} ({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
    swings_s = [float(v) for v in args.bound_swings_s.split(",") if v]
    bounds = {}
    for each in arm_drive.ArmDrive:
        per_swing = {}
        for swing_s in swings_s:
            t0 = time.perf_counter()
            per_swing[f"{swing_s:g}"] = {
                label: drive_capacity.swing_impulse(each, direction, swing_s)
                for label, direction in DIRECTIONS.items()
            }
            print(
                f"{each.name} one-swing impulse over {swing_s:g} s: {per_swing[f'{swing_s:g}']}"
                f" N m s ({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
        bounds[each.name.lower()] = per_swing
    out = dict(
        drive=drive.name.lower(),
        swing_s=args.swing_s,
        holds=rows,
        share=drive_capacity.SHARE,
        swing_impulse_nms=bounds,
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    print("wrote", args.out)


if __name__ == "__main__":
    main()
