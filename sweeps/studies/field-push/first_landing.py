"""Success of a field map's rollouts by where the first landing after the push went: onto the
start platform or past its front edge (onto the first row of stones), per gap width.

    python sweeps/studies/field-push/first_landing.py results/field-push --forces 300 420
"""

import argparse
import collections
import pathlib

import numpy as np

from gaitlab.sweep import store
from gaitlab.terrain import layout


def table(run_dir, strategies, force_low_n, force_high_n) -> list[dict]:
    """One row per (gap width, where): rollouts and success rate of the given strategies with
    push forces in [force_low_n, force_high_n]; where is "platform" (first landing x at most
    the platform's front edge, layout.EDGE_X_M), "stones" (beyond it) or "none" (no landing)."""
    rows = store.read_csv(store.rollouts_path(run_dir))
    keep = (
        np.isin(rows["strategy"], strategies)
        & (rows["push_force_n"] >= force_low_n)
        & (rows["push_force_n"] <= force_high_n)
    )
    x = rows["first_landing_x_m"][keep]
    where = np.where(np.isnan(x), "none", np.where(x > layout.EDGE_X_M, "stones", "platform"))
    counts = collections.defaultdict(lambda: [0, 0])
    for gap, w, ok in zip(rows["gap_width_m"][keep], where, rows["success"][keep]):
        counts[(float(gap), str(w))][0] += 1
        counts[(float(gap), str(w))][1] += bool(ok)
    return [
        {"gap_width_m": g, "first_landing": w, "rollouts": n, "success_rate": k / n}
        for (g, w), (n, k) in sorted(counts.items())
    ]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir", type=pathlib.Path, help="a results folder of a field map")
    p.add_argument("--strategies", nargs="+", default=["position+region", "position+time", "full"])
    p.add_argument(
        "--forces",
        nargs=2,
        type=float,
        default=[300.0, 420.0],
        metavar=("LOW_N", "HIGH_N"),
        help="push force range [N] (300 420)",
    )
    args = p.parse_args(argv)
    print(f"{'gap m':>6} {'first landing':>14} {'rollouts':>9} {'success':>8}")
    for r in table(args.run_dir, args.strategies, *args.forces):
        print(
            f"{r['gap_width_m']:>6.2f} {r['first_landing']:>14} {r['rollouts']:>9} "
            f"{r['success_rate']:>8.2f}"
        )


if __name__ == "__main__":
    main()
