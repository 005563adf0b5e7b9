"""How much of the commanded COG torque's angular impulse reaches the whole body, over the
body's own response: push cases of a scenario run in MJX with `full` and with `position+time`
(the same step decision without the torque), every tick recorded; over the ticks where `full`
commands a torque, the change of the whole body's angular momentum about its COM less the
push's moment (the rollouts' realized_angular_impulse_nms) in `full`, the same ticks' change in
`position+time`, and their difference, each projected on `full`'s commanded direction.

A push above the COM turns the body; the posture servos turn it back through the ground, and
over the ticks right after a push that change of the whole body's momentum outweighs the drive's
(`position+time` has it too): the difference isolates what the torque adds.

Run from the repository root, e.g.:
    python sweeps/studies/arm-drive/baseline_difference.py paper-ditch --forces 378,300 \\
        --onsets 1.2,1.6 [--drive arms] [--json OUT]
"""

import argparse
import json
import pathlib


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("scenario", help="paper-ditch or stones-push")
    parser.add_argument("--forces", default="378", help="push forces [N], comma-separated")
    parser.add_argument("--onsets", default=None, help="push onsets [s] (default: the scenario's)")
    parser.add_argument("--gap-width", type=float, default=None)
    parser.add_argument("--drive", default=None, help="arms or arms_waist (default: the default)")
    parser.add_argument("--json", type=pathlib.Path, default=None)
    args = parser.parse_args()

    import jax
    import jax.numpy as jnp
    import mujoco
    import numpy as np
    from mujoco import mjx

    from gaitlab import terrain
    from gaitlab.humanoid import gait, robot
    from gaitlab.humanoid.params import ControllerParams, preset_fields
    from gaitlab.scenarios import push, runner
    from gaitlab.sim import outcomes
    from gaitlab.sim.mjx import inputs as mjx_inputs
    from gaitlab.sim.mjx import rollout as mjx_rollout
    from gaitlab.sim.mjx import stones

    sc = push.get(args.scenario)
    forces = [float(f) for f in args.forces.split(",")]
    onsets = [float(o) for o in args.onsets.split(",")] if args.onsets else [None]
    trials = [(f, o) for f in forces for o in onsets]
    cases = [
        runner.PushTrial(s, f, push_onset_s=o, gap_width_m=args.gap_width).resolve(sc)
        for f, o in trials
        for s in ("full", "position+time")
    ]
    layouts, envs = runner.case_inputs(sc, cases)
    gait_fields = preset_fields(sc.preset).get("gait", {})
    if sc.initial_shift_s is not None:
        gait_fields["initial_shift_s"] = sc.initial_shift_s
    extra = {"arm_momentum_drive": args.drive} if args.drive else {}
    params = ControllerParams.make(
        "full", preset=sc.preset, gait=gait.GaitParams(**gait_fields), **extra
    )
    cfg = sc.cfg
    mc = cfg.model()
    batched, in_axes = stones.randomize(mjx.put_model(mc), terrain.stack_layouts(layouts))
    template = mjx.put_data(mc, mujoco.MjData(mc))
    zero = jnp.zeros(robot.NU, jnp.float32)

    def one(m_env, env):
        def tick(c, _):
            c, _, _ = mjx_rollout.step(cfg, m_env, env, params, c, zero)
            s = c.stats  # after the step: the state it started from and its command
            return c, (
                s.angmom_prev_nms,
                s.drive_angmom_prev_nms,
                s.push_moment_prev_nm,
                s.torque_prev_nm,
                c.outcome,
            )

        carry = mjx_rollout.init(cfg, m_env, template, env, params)
        carry, rec = jax.lax.scan(tick, carry, None, length=cfg.n_ticks)
        return mjx_rollout.results(cfg, env, carry), rec

    results, rec = jax.device_get(
        jax.jit(jax.vmap(one, in_axes=(in_axes, 0)))(batched, mjx_inputs.stack_inputs(envs))
    )
    angmom, drive, moment, torque = (np.asarray(x, np.float64) for x in rec[:4])
    # the change from tick k to k + 1 counts while the rollout still runs at k + 1 (a failed
    # rollout is frozen: its momenta stop changing, its last command stays in the record)
    running = np.asarray(rec[4]) == outcomes.RUNNING
    dt = robot.TIMESTEP_S
    rows = []
    for i, (force, _onset) in enumerate(trials):
        a, b = 2 * i, 2 * i + 1  # full, position+time
        tau = np.where(running[a][:-1, None], torque[a][:-1], 0.0)  # drives tick k -> k+1
        size = np.linalg.norm(tau, axis=1)
        unit = np.where(size[:, None] > 0, tau / np.maximum(size, 1e-30)[:, None], 0.0)

        def along(j, momentum, push_moment=True):
            change = momentum[j][1:] - momentum[j][:-1]
            if push_moment:
                change = change - dt * moment[j][:-1]
            return float(np.sum(change[:, :2] * unit))  # noqa: B023 (called in this iteration)

        commanded = float(dt * size.sum())
        row = dict(
            push_force_n=force,
            push_onset_s=cases[a].push_onset_s,
            outcome_full=int(results["outcome"][a]),
            outcome_position_time=int(results["outcome"][b]),
            commanded_nms=commanded,
            whole_full_nms=along(a, angmom),
            whole_position_time_nms=along(b, angmom),
            drive_full_nms=along(a, drive, False),
            drive_position_time_nms=along(b, drive, False),
        )
        row["difference_nms"] = row["whole_full_nms"] - row["whole_position_time_nms"]
        row["difference_ratio"] = row["difference_nms"] / commanded if commanded else None
        rows.append(row)
        print(
            f"{args.scenario} {force:.0f} N at {row['push_onset_s']} s: commanded "
            f"{commanded:.2f} N m s; whole body full {row['whole_full_nms']:+.2f}, "
            f"position+time {row['whole_position_time_nms']:+.2f}, difference "
            f"{row['difference_nms']:+.2f}"
            + (f" ({100 * row['difference_ratio']:+.0f} %)" if commanded else "")
            + f"; drive joints full {row['drive_full_nms']:+.2f}; outcomes "
            f"{row['outcome_full']} / {row['outcome_position_time']}",
            flush=True,
        )
    if args.json:
        args.json.write_text(json.dumps(dict(scenario=args.scenario, rows=rows), indent=1) + "\n")
        print("wrote", args.json)


if __name__ == "__main__":
    main()
