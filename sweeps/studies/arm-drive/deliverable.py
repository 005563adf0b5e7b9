"""What each arm drive delivers to the whole body's angular momentum, standing in MuJoCo C
(gaitlab.sim.drive_capacity): per drive and axis direction (+-x, +-y), the largest held COG
torque whose drive impulse stays at >= 80 % of the commanded one for 0.1 s, and the largest
commanded impulse a held torque keeps at that share. The bounds of
humanoid.arm_drive.DELIVERABLE are the smaller of each axis' two signs.

Run from the repository root:
    python sweeps/studies/arm-drive/deliverable.py [--out results/arm-drive/deliverable.json]
"""

import argparse
import json
import pathlib
import time

from gaitlab.humanoid import arm_drive
from gaitlab.sim import drive_capacity

DIRECTIONS = {"+x": (1.0, 0.0), "-x": (-1.0, 0.0), "+y": (0.0, 1.0), "-y": (0.0, -1.0)}


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--out", type=pathlib.Path, default=pathlib.Path("results/arm-drive/deliverable.json")
    )
    parser.add_argument(
        "--drives",
        default=",".join(d.name.lower() for d in arm_drive.ArmDrive),
        help="comma-separated ArmDrive names (default: all)",
    )
    args = parser.parse_args()
    out = {"share": drive_capacity.SHARE, "hold_s": drive_capacity.HOLD_S, "drives": {}}
    for name in args.drives.split(","):
        drive = arm_drive.ArmDrive[name.upper()]
        rows = {}
        for label, direction in DIRECTIONS.items():
            t0 = time.perf_counter()
            rows[label] = drive_capacity.deliverable(drive, direction)
            print(
                f"{drive.name} {label}: {rows[label]} ({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
        bound = {
            axis: {
                k: min(rows["+" + axis][k], rows["-" + axis][k])
                for k in ("torque_nm", "impulse_nms")
            }
            for axis in ("x", "y")
        }
        out["drives"][drive.name.lower()] = dict(directions=rows, bound=bound)
        print(f"{drive.name} bound: {bound}", flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    print("wrote", args.out)


if __name__ == "__main__":
    main()
