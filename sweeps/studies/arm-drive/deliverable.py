"""What each arm drive delivers to the whole body's angular momentum, standing in MuJoCo C
(gaitlab.sim.drive_capacity): per drive and axis direction (+-x, +-y), the largest held COG
torque whose drive impulse stays at >= 80 % of the commanded one for 0.1 s, and the largest
commanded impulse a held torque keeps at that share. The bounds of
humanoid.arm_drive.DELIVERABLE are the smaller of each axis' two signs. --angles-deg adds
directions between the axes (angle from +x towards +y), to compare with the box the two axis
bounds span.

Run from the repository root:
    python sweeps/studies/arm-drive/deliverable.py [--out results/arm-drive/deliverable.json]
        [--drives arms_waist] [--angles-deg 45,67,113,135] [--no-axes]
"""

import argparse
import json
import math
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
    parser.add_argument(
        "--angles-deg", default="", help="more directions, comma-separated [deg from +x]"
    )
    parser.add_argument("--no-axes", action="store_true", help="only the --angles-deg ones")
    args = parser.parse_args()
    directions = {} if args.no_axes else dict(DIRECTIONS)
    for angle in filter(None, args.angles_deg.split(",")):
        a = math.radians(float(angle))
        directions[f"{float(angle):g} deg"] = (math.cos(a), math.sin(a))
    out = {"share": drive_capacity.SHARE, "hold_s": drive_capacity.HOLD_S, "drives": {}}
    for name in args.drives.split(","):
        drive = arm_drive.ArmDrive[name.upper()]
        rows = {}
        for label, direction in directions.items():
            t0 = time.perf_counter()
            rows[label] = drive_capacity.deliverable(drive, direction)
            print(
                f"{drive.name} {label}: {rows[label]} ({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
        out["drives"][drive.name.lower()] = dict(directions=rows)
        if not args.no_axes:
            bound = {
                axis: {
                    k: min(rows["+" + axis][k], rows["-" + axis][k])
                    for k in ("torque_nm", "impulse_nms")
                }
                for axis in ("x", "y")
            }
            out["drives"][drive.name.lower()]["bound"] = bound
            print(f"{drive.name} bound: {bound}", flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    print("wrote", args.out)


if __name__ == "__main__":
    main()
