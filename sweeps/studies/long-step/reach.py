"""The paper's long step over the 0.35 m ditch with a longer reachable region (docs/paper.md,
"The paper's long step over the 0.35 m ditch"): `paper-ditch` pushes, strategy `full`, in one
MJX batch, with the reachable rectangle's x_max set to the legs' straight-leg step at the
nominal hip height (2 sqrt((thigh + shank)^2 - h^2) = 0.757 m, h = 0.75 m, unless --x-max) and
the reach-aware pelvis drop on (pelvis_reach_margin_m); per case the outcome and the first
landing (across the ditch: sole centre x >= 0.735 m).

Run from the repository root, e.g.:
    python sweeps/studies/long-step/reach.py --forces 378,450 --onsets 1.2,1.6 \\
        [--x-max 0.757] [--pelvis-margin 0.03] [--gap-width 0.35]
"""

import argparse


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--forces", default="378,450", help="push forces [N], comma-separated")
    parser.add_argument("--onsets", default="1.2,1.6", help="push onsets [s], comma-separated")
    parser.add_argument("--gap-width", type=float, default=0.35)
    parser.add_argument(
        "--x-max",
        type=float,
        default=None,
        help="reachable rectangle's x_max [m] (default: the straight-leg step)",
    )
    parser.add_argument(
        "--pelvis-margin",
        type=float,
        default=0.03,
        help="pelvis_reach_margin_m [m] (0: no pelvis drop)",
    )
    args = parser.parse_args()

    import dataclasses

    import jax
    import numpy as np

    from gaitlab import terrain
    from gaitlab.humanoid import gait, robot
    from gaitlab.humanoid.params import ControllerParams, preset_fields
    from gaitlab.scenarios import push, runner
    from gaitlab.sim import outcomes
    from gaitlab.sim.mjx import inputs as mjx_inputs
    from gaitlab.sim.mjx import rollout as mjx_rollout
    from gaitlab.terrain import regions

    leg = robot.THIGH_LENGTH_M + robot.SHANK_LENGTH_M
    hip = robot.NOMINAL_PELVIS_HEIGHT_M + robot.HIP_OFFSET_M[0, 2] - robot.ANKLE_HEIGHT_M
    x_max = args.x_max if args.x_max is not None else 2.0 * float(np.sqrt(leg**2 - hip**2))
    sc = push.get("paper-ditch")
    cases = [
        runner.PushTrial(
            "full", float(f), push_onset_s=float(o), gap_width_m=args.gap_width
        ).resolve(sc)
        for f in args.forces.split(",")
        for o in args.onsets.split(",")
    ]
    layouts, envs = runner.case_inputs(sc, cases)
    params = ControllerParams.make(
        "full",
        preset=sc.preset,
        gait=gait.GaitParams(**preset_fields(sc.preset).get("gait", {})),
        reach=dataclasses.replace(regions.ReachableRect(), x_max_m=x_max),
        pelvis_reach_margin_m=args.pelvis_margin,
    )
    fn = mjx_rollout.batched_rollout(sc.cfg, terrain.stack_layouts(layouts), params)
    results, _ = jax.device_get(fn(mjx_inputs.stack_inputs(envs)))
    print(
        f"paper-ditch over {args.gap_width} m, reach x_max {x_max:.3f} m, pelvis margin "
        f"{args.pelvis_margin} m:"
    )
    for i, c in enumerate(cases):
        code = int(results["outcome"][i])
        print(
            f"  {c.push_force_n:.0f} N at {c.push_onset_s} s: {outcomes.name(code)}"
            + ("" if code == outcomes.SUCCESS else f" at {results['failure_time_s'][i]:.2f} s")
            + f"; first landing x {results['first_landing_x_m'][i]:+.3f} m at "
            f"{results['first_landing_time_s'][i]:.2f} s, landings "
            f"{int(results['landings_total'][i])} ({int(results['landings_in_region'][i])} in "
            f"a region), COG torque peak {results['max_cog_torque_nm'][i]:.0f} N m"
        )


if __name__ == "__main__":
    main()
