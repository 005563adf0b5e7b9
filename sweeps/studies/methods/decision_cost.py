"""The footstep decision's cost per strategy, interleaved: `gaitlab bench math`'s inputs (16
regions x 8 vertices), one batch, every round timing each variant once, so that a shared host's
load falls on all of them alike. Variants: decide_footstep with the strategy traced (as the
backends call it; a traced switch computes the paper's decision too) for full, position+time,
capture-region and dcm-timing, and capture_region.decide and dcm_timing.decide alone.

Run from the repository root, e.g.:
    python sweeps/studies/methods/decision_cost.py [--batch 1024] [--rounds 15]
"""

import argparse


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--batch", type=int, default=1024, help="robots per call (1024)")
    parser.add_argument("--rounds", type=int, default=15, help="timed rounds (15)")
    args = parser.parse_args()

    import time

    import jax
    import jax.numpy as jnp
    import numpy as np

    from gaitlab.bench import math as bench_math
    from gaitlab.bench import timing
    from gaitlab.core import capture_region, dcm_timing, footstep, polygon
    from gaitlab.humanoid import robot

    rng = np.random.default_rng(0)
    regions = bench_math._regular_region_set(16, 8, rng)
    support = polygon.from_points(robot.SOLE_CORNERS_M + np.array([0.0, -0.09]), 8)
    params = footstep.step_params()
    states = bench_math._states(args.batch, rng)
    switch = jax.jit(jax.vmap(footstep.decide_footstep, in_axes=(None, 0, None, None, None)))
    variants = {}
    for name in ("full", "position+time", "capture-region", "dcm-timing"):
        code = jnp.int32(footstep.strategy_from_name(name))
        variants[f"switch {name}"] = lambda c=code: switch(c, states, support, regions, params)
    for name, fn in (("capture-region", capture_region.decide), ("dcm-timing", dcm_timing.decide)):
        alone = jax.jit(jax.vmap(fn, in_axes=(0, None, None, None)))
        variants[f"alone {name}"] = lambda f=alone: f(states, support, regions, params)
    for run in variants.values():
        jax.block_until_ready(run())
    times = {name: [] for name in variants}
    for _ in range(args.rounds):
        for name, run in variants.items():
            t0 = time.perf_counter()
            jax.block_until_ready(run())
            times[name].append(time.perf_counter() - t0)
    print(
        f"device: {timing.device_name()}; batch {args.batch}, 16 regions x 8 vertices, "
        f"median of {args.rounds} interleaved rounds"
    )
    print("| variant | median ms per call | min | max | us per robot |")
    print("|---|---|---|---|---|")
    for name, t in times.items():
        print(
            f"| {name} | {1e3 * np.median(t):.2f} | {1e3 * np.min(t):.2f} | "
            f"{1e3 * np.max(t):.2f} | {1e6 * np.median(t) / args.batch:.2f} |"
        )


if __name__ == "__main__":
    main()
