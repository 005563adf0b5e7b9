"""Phase changes and Fig. 5 cases of some force-gap rollouts, re-simulated on this machine.

For each rollout (one batch of the given ids of the spec, every 2 ms tick recorded) it prints
each phase change of the gait (1 double support, 2 single support) with the swing target, the
measured CP and the COM [m], then per step the ticks with a footstep decision in each case
(a)-(f) and the peak COG torque [N m]. results/force-gap/trace.txt holds its output for the
ten rollouts of the bands results/force-gap/README.md traces; that of the five-strategy map
made at e2a179d is `git show 086eb4e:results/force-gap/trace.txt`.

Run from the repository root:
    MUJOCO_GL=disable python sweeps/studies/force-gap/trace.py ID [ID ...] [--spec SPEC]
"""

import argparse

DT_S = 0.002


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("ids", type=int, nargs="+", help="rollout ids of the spec")
    parser.add_argument(
        "--spec",
        default="results/force-gap/spec.toml",
        help="the sweep's spec (default: results/force-gap/spec.toml)",
    )
    args = parser.parse_args()

    import jax
    import numpy as np

    from gaitlab.core import footstep
    from gaitlab.sim import outcomes
    from gaitlab.sweep import backend_mjx, grid
    from gaitlab.sweep import spec as spec_mod

    spec = spec_mod.load(args.spec)
    ids = np.array(args.ids)
    cells = grid.cells(spec, ids)
    results, (tel, _) = jax.device_get(backend_mjx.simulate(spec, cells, 1))
    np.set_printoptions(precision=3, suppress=True, linewidth=160)
    strategy_name = {int(code): name for name, code in footstep.STRATEGY_NAMES.items()}
    for i, rid in enumerate(ids):
        print(
            f"\n=== rollout {rid}: {strategy_name[int(cells['strategy'][i])]}, "
            f"{cells['push_force_n'][i]} N over {cells['gap_width_m'][i]} m: "
            f"{outcomes.name(int(results['outcome'][i]))}, failure at "
            f"{results['failure_time_s'][i]:.3f} s"
        )
        phase, steps, case = tel.phase[i], tel.steps_done[i], tel.case[i]
        for t in np.flatnonzero(np.diff(phase) != 0) + 1:
            print(
                f"t={t * DT_S:.3f} s phase {phase[t - 1]}->{phase[t]} steps {steps[t]} "
                f"target {tel.landing_m[i][t - 1]} cp {tel.cp_m[i][t]} com {tel.com_m[i][t][:2]}"
            )
        for s in np.unique(steps):
            m = steps == s
            counts = np.bincount(case[m][case[m] >= 0], minlength=6)  # -1: no decision
            print(
                f" step {s}: ticks {m.sum()} cases a-f {counts} "
                f"peak |tau| {np.abs(tel.cog_torque_nm[i][m]).max():.0f}"
            )


if __name__ == "__main__":
    main()
