"""Which limit binds when the arm-and-waist drive (ArmDrive.ARMS_WAIST) falls short of the
commanded COG torque in the stepping state: some rollouts of an mjx sweep, re-simulated on this
machine with the controller state and the MuJoCo state recorded every 2 ms tick.

The rollouts are rebuilt as gaitlab.sweep.backend_mjx.simulate does (spec, grid.cells,
row_inputs: each rollout's own field, push and start state; stones.randomize) and stepped with
gaitlab.sim.mjx.rollout.init and .step themselves, in one jitted, vmapped scan that returns
rollout.results (checked against the recorded row: outcome, failure time, commanded and drive
impulse per axis) and, per tick, the ArmState before and after the controller tick, the
sensors, the joint state, the servo targets and the actuator forces.  Offline, for each tick
with a torque command (after the push's onset, before any failure), arm_step's drive solve is
redone step by step from the recorded state (its result checked against the recorded next
ArmState): the momentum loop's rate asked for, the damped least-squares solve, its uniform
scale-down by the joints' acceleration bound (and which joint sets it), the joints braked at
their range, the spring clipped to the bound, the reference at its range; the servo targets
outside the actuators' ctrlrange, the actuators' force against its forcerange, the pelvis
orientation and waist yaw; and per world axis the angular impulse commanded (tau), asked of
the solve (the loop's rate), the solve's (the reference's momentum rate R A qdd + R dA/dt qd),
the encoders' (R A(q) qd, the loop's measure) and MuJoCo's (what the rollouts table's drive
columns count).  Two counterfactuals per tick: the solve's rate without the acceleration
scale-down, and its y rate if only the y component of the loop's rate were asked for.

Each commanded tick's y shortfall (commanded less MuJoCo's drive change) is summed over classes
of ticks (waist at its range; an arm joint at its range with or without the acceleration
scale-down; the scale-down alone; a saturated actuator; none of these), so that the limit
that the missing impulse goes with can be read off.

Run from the repository root (one simulation process; about 2-3 minutes on a 2-core CPU for
the default 10 rollouts of 4 s, compile included, plus the offline analysis):
    MUJOCO_GL=disable python sweeps/studies/arm-drive/stepping_trace.py \\
        [--run results/field-push] [--sideways ID,ID,...] [--forward ID,ID,...] \\
        [--json results/field-push/drive-trace.json] [--npz every-tick.npz]
"""

import argparse
import json
import pathlib
import time

# results/field-push, `full`: sideways pushes (30-60 deg) whose drive delivered < 0.65 of the
# commanded y impulse, at 600 N over a 0.35 m gap (+y commands, the bulk of the map's sideways
# rows) and at 360 N over 0.1-0.2 m (-y commands); forward ones (< 15 deg, share >= 0.9) at
# 600 N / 0.35 m and 360 N / 0.2-0.25 m.
SIDEWAYS = (38340, 38341, 38353, 38367, 21771, 22710)
FORWARD = (38342, 38359, 22664, 23111)
NEAR_RANGE_RAD = 0.02  # a joint this close to its hard range (or beyond it) is "at its range"
SAT_SHARE = 0.98  # an actuator asking for this share of its force limit is saturated


def _simulate(spec, cells):
    """(results, per-tick records) of the cells, as backend_mjx.simulate steps them."""
    import jax
    import jax.numpy as jnp
    import mujoco
    from mujoco import mjx

    from gaitlab import terrain
    from gaitlab.humanoid import robot
    from gaitlab.sim import outcomes
    from gaitlab.sim.mjx import rollout as mjx_rollout
    from gaitlab.sim.mjx import stones
    from gaitlab.sweep import backend_mjx

    cfg = backend_mjx.config_for(spec)
    mc = cfg.model()
    m = mjx.put_model(mc)
    d_template = mjx.put_data(mc, mujoco.MjData(mc))
    params = backend_mjx.controller_params(spec.controller)
    probe = terrain.stack_layouts([terrain.ditch(0.3, k_stones=cfg.k_stones)])
    _, in_axes = stones.randomize(m, probe)
    layouts, env = backend_mjx.row_inputs(spec, cells, workers=1)
    batched_m, _ = stones.randomize(m, terrain.stack_layouts(layouts))

    def one(m_env, env):
        zero = jnp.zeros(robot.NU, d_template.ctrl.dtype)

        def tick(carry, _):
            new, tel, _ = mjx_rollout.step(cfg, m_env, env, params, carry, zero)
            rec = dict(
                time_s=carry.d.time,
                alive=carry.outcome == outcomes.RUNNING,
                arm=carry.st.arm,
                arm_next=new.st.arm,
                sensordata=carry.d.sensordata,
                qpos=carry.d.qpos,
                qvel=carry.d.qvel,
                tau=tel.cog_torque_nm,
                phase=tel.phase,
                ctrl=new.d.ctrl,
                actuator_force=new.d.actuator_force,
                drive_angmom=new.stats.drive_angmom_prev_nms,
            )
            return new, rec

        carry0 = mjx_rollout.init(cfg, m_env, d_template, env, params)
        carry, rec = jax.lax.scan(tick, carry0, None, length=cfg.n_ticks)
        return mjx_rollout.results(cfg, env, carry), rec

    fn = jax.jit(jax.vmap(one, in_axes=(in_axes, 0)))
    out = jax.device_get(fn(batched_m, env))
    return out, params, mc, env


def _diagnose(params, dt_s):
    """A jitted f(arm, arm_next, sensordata, tau) -> dict of one tick's drive internals
    (arm_step's ARMS_WAIST solve redone with its intermediate values)."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from gaitlab.core import lipm
    from gaitlab.humanoid import arm_drive, robot
    from gaitlab.humanoid import estimate as est_mod

    ap = params.arm
    drive = arm_drive.ArmDrive(params.arm_momentum_drive)
    if drive != arm_drive.ArmDrive.ARMS_WAIST:
        raise SystemExit(f"stepping_trace: the run's drive is {drive.name}, not ARMS_WAIST")
    t, w = arm_drive.arm_tables(), arm_drive.waist_tables()
    q0 = np.r_[robot.NOMINAL_ARM_Q.ravel(), 0.0]
    acc_max = np.r_[t["acc_max"], w["acc_max"]]
    ranges = np.concatenate([robot.ARM_RANGE.reshape(8, 2), w["range_rad"][None]])
    omega = lipm.omega(params.com_height_m)  # the CP only; the drive does not read it

    def matrix_fn(x):
        return arm_drive.torso_momentum_matrix(x[:8].reshape(2, 4), x[8])

    def solve(a_mat, bias, rate, active, acc, free, base):
        """_dls_braked's solve, returning also its unscaled result, scale and the joint that
        sets it."""
        lam2 = jnp.asarray(ap.dls_damping_nm, a_mat.dtype) ** 2
        qdd, drive, ratio = arm_drive.drive_solve(a_mat, bias, rate, active, acc, free, base, lam2)
        return qdd, base + drive, jnp.min(ratio), jnp.argmin(ratio)

    def overrun(qdd, q, qd, acc, lo, hi, spring):
        return arm_drive.braking_overrun(qdd, q, qd, acc, lo, hi, spring, dt_s)

    def dls(a_mat, bias, rate, active, acc, lo, hi, spring_raw, q, qd):
        spring = jnp.clip(spring_raw, -acc, acc)
        blocked = jnp.zeros(9, bool)
        base = spring
        qdd, unscaled0, scale0, joint0 = solve(a_mat, bias, rate, active, acc, jnp.ones(9), base)
        scale, joint = scale0, joint0
        for _ in range(2):
            over, braked = overrun(qdd, q, qd, acc, lo, hi, spring)
            base = jnp.where(over & ~blocked, braked, base)
            blocked = blocked | over
            free = jnp.where(blocked, 0.0, 1.0)
            qdd, unscaled, scale, joint = solve(a_mat, bias, rate, active, acc, free, base)
        over, braked = overrun(qdd, q, qd, acc, lo, hi, spring)
        late = over & ~blocked
        scaled = qdd
        qdd = jnp.where(late, braked, qdd)
        return dict(
            qdd=qdd,
            scaled=scaled,
            unscaled_first=unscaled0,
            unscaled=unscaled,
            scale_first=scale0,
            joint_first=joint0,
            scale=scale,
            joint=joint,
            blocked=blocked,
            late_brake=late,
            spring_clipped=jnp.abs(spring_raw) > acc,
        )

    def one(arm, arm_next, sensordata, tau):
        e = est_mod.estimate(sensordata, omega)
        rot = est_mod.quat_to_mat(e.pelvis_quat)
        dtype = rot.dtype
        active = jnp.any(tau != 0.0)
        q_ref = jnp.concatenate([arm.q_rad.reshape(8), arm.waist_q_rad[None]])
        qd_ref = jnp.concatenate([arm.qd_rad_s.reshape(8), arm.waist_qd_rad_s[None]])
        q_meas, qd_meas = e.drive_q_rad, e.drive_qd_rad_s
        # the momentum loop
        angmom = jnp.sum(rot[:2] * (matrix_fn(q_meas) @ qd_meas)[None], 1)
        target = jnp.where(arm.tracking, arm.angmom_target_nms, angmom)
        rate = jnp.where(active, tau + ap.momentum_gain_per_s * (target - angmom), 0.0)
        # _momentum_qdd
        wn = 2.0 * np.pi * ap.return_freq_hz
        spring_raw = -wn * wn * (q_ref - q0) - 2.0 * ap.damping_ratio * wn * qd_ref
        a_loc, da_loc = jax.jvp(matrix_fn, (q_ref,), (qd_ref,))
        a_mat = jnp.sum(rot[:2, :, None] * a_loc[None], 1)
        bias = jnp.sum(rot[:2] * jnp.sum(da_loc * qd_ref, 1)[None], 1)
        acc = ap.force_fraction * jnp.asarray(acc_max, dtype)
        lo = jnp.asarray(ranges[:, 0], dtype) + ap.limit_margin_rad
        hi = jnp.asarray(ranges[:, 1], dtype) - ap.limit_margin_rad
        r = dls(a_mat, bias, rate, active, acc, lo, hi, spring_raw, q_ref, qd_ref)
        lib = arm_drive._momentum_qdd(
            matrix_fn, q0, acc_max, ranges, q_ref, qd_ref, rate, active, ap, dt_s, rot, dtype
        )
        # the y component alone (x of the loop's rate set to 0)
        rate_y = jnp.stack([jnp.zeros((), dtype), rate[1]])
        ry = dls(a_mat, bias, rate_y, active, acc, lo, hi, spring_raw, q_ref, qd_ref)
        step = arm_drive.arm_step(
            arm, tau, ap, dt_s, drive=drive, base_rot=rot, measured=(q_meas, qd_meas)
        )
        q_next = jnp.concatenate([arm_next.q_rad.reshape(8), arm_next.waist_q_rad[None]])
        q_step = jnp.concatenate([step.q_rad.reshape(8), step.waist_q_rad[None]])
        arm_tgt, waist_tgt = arm_drive.servo_targets(arm_next)
        targets = jnp.concatenate([arm_tgt.reshape(8), waist_tgt[None]])
        achieved = lambda qdd: jnp.sum(a_mat * qdd[None], 1) + bias  # noqa: E731
        return dict(
            rate=rate,
            loop_error=target - angmom,
            angmom_model=angmom,
            solve_rate=achieved(r["qdd"]),
            scaled_rate=achieved(r["scaled"]),
            unscaled_rate=achieved(r["unscaled"]),
            unscaled_first_rate=achieved(r["unscaled_first"]),
            y_alone_rate=achieved(ry["qdd"])[1],
            y_alone_scale=ry["scale"],
            scale=r["scale"],
            scale_first=r["scale_first"],
            scale_joint=r["joint"],
            scale_joint_first=r["joint_first"],
            blocked=r["blocked"],
            late_brake=r["late_brake"],
            spring_clipped=r["spring_clipped"],
            acc=acc,
            qdd=r["qdd"],
            spring=jnp.clip(spring_raw, -acc, acc),
            replica_error=jnp.max(jnp.abs(r["qdd"] - lib)),
            step_error=jnp.max(jnp.abs(q_step - q_next)),
            q_ref_next=q_next,
            lo=lo,
            hi=hi,
            q_meas=q_meas,
            targets=targets,
            rot=rot,
        )

    return jax.jit(jax.vmap(one))


def _euler_deg(rot):
    """(roll, pitch, yaw) [deg] of world-from-pelvis matrices (..., 3, 3), ZYX convention."""
    import numpy as np

    yaw = np.arctan2(rot[..., 1, 0], rot[..., 0, 0])
    pitch = np.arcsin(np.clip(-rot[..., 2, 0], -1.0, 1.0))
    roll = np.arctan2(rot[..., 2, 1], rot[..., 2, 2])
    return np.degrees(np.stack([roll, pitch, yaw], -1))


def _analyse(i, rec, res, diag, mc, row, cells):
    """The per-rollout summary (dict) of rollout i of the batch."""
    import numpy as np

    from gaitlab.humanoid import robot
    from gaitlab.sim import outcomes

    dt = robot.TIMESTEP_S
    n = len(rec["time_s"][i])
    tau = rec["tau"][i]
    alive = rec["alive"][i]
    onset = float(cells["push_onset_s"][i])
    # alive over the tick's interval too (the rollouts table counts a torque when the next
    # tick's statistics update runs, which a failure stops)
    alive_next = np.r_[alive[1:], False]
    commanded = alive_next & (rec["time_s"][i] >= onset - 1e-6) & np.any(tau != 0.0, -1)
    # the drive's momentum change over tick k (its torque's interval): L[k+1] - L[k]
    dl = np.zeros((n, 3))
    dl[:-1] = np.diff(rec["drive_angmom"][i], axis=0)
    dm = np.zeros((n, 2))
    dm[:-1] = np.diff(diag["angmom_model"], axis=0)
    k = np.flatnonzero(commanded)
    k = k[k < n - 1]
    names = list(robot.DRIVE_JOINTS)
    acts = np.r_[robot.ARM_ACT_ID.ravel(), robot.WAIST_ACT_ID[1]]
    qadr, dadr = robot.ACT_QPOS_ADR[acts], robot.ACT_DOF_ADR[acts]
    fmax = np.minimum(np.abs(mc.actuator_forcerange[acts, 0]), mc.actuator_forcerange[acts, 1])
    kp, kv = mc.actuator_gainprm[acts, 0], -mc.actuator_biasprm[acts, 2]
    q, qd = rec["qpos"][i][:, qadr], rec["qvel"][i][:, dadr]
    ctrl = rec["ctrl"][i][:, acts]
    raw_force = kp * (ctrl - q) - kv * qd
    force = rec["actuator_force"][i][:, acts]
    lo_c, hi_c = mc.actuator_ctrlrange[acts, 0], mc.actuator_ctrlrange[acts, 1]
    waist_y = rec["qpos"][i][:, robot.ACT_QPOS_ADR[robot.WAIST_ACT_ID[0]]]
    euler = _euler_deg(diag["rot"])

    sel = lambda x: np.asarray(x)[k]  # noqa: E731
    # the encoders within NEAR_RANGE_RAD of the range the reference keeps (limit less margin)
    near = (sel(diag["q_meas"]) <= sel(diag["lo"]) + NEAR_RANGE_RAD) | (
        sel(diag["q_meas"]) >= sel(diag["hi"]) - NEAR_RANGE_RAD
    )
    ref_at = (np.abs(sel(diag["q_ref_next"]) - sel(diag["lo"])) < 1e-5) | (
        np.abs(sel(diag["q_ref_next"]) - sel(diag["hi"])) < 1e-5
    )
    # saturated: the servo's force k_p (target - q) - k_v qd asks for the force limit or more
    # (MJX applies the clipped force, rec['actuator_force'])
    sat = np.abs(raw_force[k]) >= SAT_SHARE * fmax
    force_gap = np.max(np.abs(np.clip(raw_force[k], -fmax, fmax) - force[k])) if len(k) else 0.0
    ctrl_clip = (sel(diag["targets"]) < lo_c - 1e-6) | (sel(diag["targets"]) > hi_c + 1e-6)
    scaled = sel(diag["scale"]) < 0.999
    braked = sel(diag["blocked"]) | sel(diag["late_brake"])
    spring_clip = sel(diag["spring_clipped"])

    def per_joint(mask):
        counts = mask.sum(0)
        return {names[j]: int(counts[j]) for j in np.argsort(-counts) if counts[j] > 0}

    def frac(mask):
        return float(np.mean(mask)) if len(mask) else float("nan")

    scale_joint = sel(diag["scale_joint"])
    binding = {
        "accel_bound_scale": frac(scaled),
        "range_braked": frac(braked.any(1)),
        "reference_at_range": frac(ref_at.any(1)),
        "measured_at_range": frac(near.any(1)),
        "spring_clipped": frac(spring_clip.any(1)),
        "actuator_force_saturated": frac(sat.any(1)),
        "servo_target_outside_ctrlrange": frac(ctrl_clip.any(1)),
    }
    joints = {
        "accel_bound_scale_set_by": {
            names[j]: int(c) for j, c in zip(*np.unique(scale_joint[scaled], return_counts=True))
        },
        "range_braked": per_joint(braked),
        "reference_at_range": per_joint(ref_at),
        "measured_at_range": per_joint(near),
        "spring_clipped": per_joint(spring_clip),
        "actuator_force_saturated": per_joint(sat),
        "servo_target_outside_ctrlrange": per_joint(ctrl_clip),
    }
    imp = lambda x: [float(v) for v in dt * np.sum(np.asarray(x)[k], 0)[:2]]  # noqa: E731
    impulse = {
        "commanded": imp(tau),
        "loop_rate_asked": imp(diag["rate"]),
        "solve_unscaled": imp(diag["unscaled_rate"]),
        "solve_scaled": imp(diag["scaled_rate"]),
        "solve": imp(diag["solve_rate"]),
        "encoders_model": [float(v) for v in np.sum(dm[k], 0)],
        "mujoco_drive": [float(v) for v in np.sum(dl[k, :2], 0)],
        "y_alone_solve": float(dt * np.sum(sel(diag["y_alone_rate"]))),
    }
    # Where the y impulse went missing: per commanded tick the commanded y impulse less MuJoCo's
    # drive change about y, signed along the rollout's commanded y impulse, summed over the
    # ticks of each class (the first that applies, in this order).
    sy = np.sign(np.sum(tau[k, 1])) or 1.0
    short_y = sy * (dt * tau[k, 1] - dl[k, 1])
    waist = names.index("waist_p")
    classes = {
        "waist_p braked or at range": braked[:, waist] | ref_at[:, waist] | near[:, waist],
        "arm joint braked or at range, scale < 1": (braked | ref_at | near)[:, :waist].any(1)
        & scaled,
        "arm joint braked or at range, scale 1": (braked | ref_at | near)[:, :waist].any(1),
        "accel bound scale < 1, nothing at range": scaled,
        "actuator force saturated": sat.any(1),
        "none of these, x commanded too": tau[k, 0] != 0.0,
        "none of these, y alone": np.ones(len(k), bool),
    }
    taken = np.zeros(len(k), bool)
    shortfall = {}
    for label, mask in classes.items():
        m_ = mask & ~taken
        taken |= m_
        shortfall[label] = {
            "ticks": int(m_.sum()),
            "commanded_y_nms": float(sy * dt * np.sum(tau[k[m_], 1])),
            "shortfall_y_nms": float(np.sum(short_y[m_])),
        }
    cum = np.cumsum(sy * dl[k, 1])
    wq = sel(diag["q_ref_next"])[:, waist]
    # model (encoders, pelvis frame rotated) against MuJoCo's drive momentum, per tick
    model_err = sel(diag["angmom_model"]) - rec["drive_angmom"][i][k, :2]
    rid = int(cells["rollout_id"][i])
    rec_cols = ("commanded_angular_impulse", "drive_angular_impulse")
    replay = {
        "outcome": outcomes.name(int(res["outcome"][i])),
        "failure_time_s": float(res["failure_time_s"][i]),
        **{f"{c}_{a}_nms": float(res[f"{c}_{a}_nms"][i]) for c in rec_cols for a in "xy"},
    }
    recorded = {
        "outcome": str(row["outcome"]),
        "failure_time_s": float(row["failure_time_s"]),
        **{f"{c}_{a}_nms": float(row[f"{c}_{a}_nms"]) for c in rec_cols for a in "xy"},
    }

    def q5(x):
        if not len(x):
            return None
        return [float(v) for v in np.percentile(np.abs(x), [50, 90, 100], 0).ravel()]

    return {
        "rollout_id": rid,
        "push_force_n": float(cells["push_force_n"][i]),
        "gap_width_m": float(cells["gap_width_m"][i]),
        "push_direction_deg": float(cells["push_direction_deg"][i]),
        "push_onset_s": onset,
        "recorded": recorded,
        "replayed": replay,
        "commanded_ticks": int(len(k)),
        "commanded_span_s": [float(rec["time_s"][i][k[0]]), float(rec["time_s"][i][k[-1]])]
        if len(k)
        else None,
        "binding_fraction": binding,
        "y_shortfall_by_class": shortfall,
        "y_sign": float(sy),
        "drive_y_impulse_peak_and_final_nms": [float(np.max(cum, initial=0.0)), float(cum[-1])]
        if len(k)
        else None,
        "median_abs_tau_nm_xy": [float(v) for v in np.median(np.abs(tau[k]), 0)]
        if len(k)
        else None,
        "ticks_x_and_y_both": int(np.sum(np.all(tau[k] != 0.0, -1))),
        "waist_p_reference_first_min_max_rad": [float(wq[0]), float(wq.min()), float(wq.max())]
        if len(k)
        else None,
        "binding_joint_ticks": joints,
        "impulse_xy_nms": impulse,
        "median_scale": float(np.median(sel(diag["scale"]))) if len(k) else float("nan"),
        "median_scale_y_alone": float(np.median(sel(diag["y_alone_scale"])))
        if len(k)
        else float("nan"),
        "loop_error_nms_p50_p90_max_xy": q5(sel(diag["loop_error"])),
        "model_minus_mujoco_drive_momentum_nms_p50_p90_max_xy": q5(model_err),
        "pelvis_roll_pitch_yaw_deg_p50_p90_max": q5(euler[k]),
        "waist_yaw_rad_p50_p90_max": q5(waist_y[k]),
        "replica_max_error_rad_s2": float(np.max(sel(diag["replica_error"]), initial=0.0)),
        "actuator_force_model_max_error_nm": float(force_gap),
        "commanded_impulse_check_xy_nms": [float(v) for v in dt * np.sum(tau[k], 0)],
        "arm_step_max_error_rad": float(np.max(np.asarray(diag["step_error"])[alive_next])),
    }


def _no_nan(x):
    """x with every NaN float replaced by None (strict JSON)."""
    if isinstance(x, dict):
        return {k: _no_nan(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_no_nan(v) for v in x]
    if isinstance(x, float) and x != x:
        return None
    return x


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--run", type=pathlib.Path, default=pathlib.Path("results/field-push"))
    parser.add_argument(
        "--sideways",
        default=",".join(map(str, SIDEWAYS)),
        help="comma-separated rollout ids of sideways pushes",
    )
    parser.add_argument(
        "--forward",
        default=",".join(map(str, FORWARD)),
        help="comma-separated rollout ids of forward pushes (the controls)",
    )
    parser.add_argument("--json", type=pathlib.Path, default=None, help="write the numbers here")
    parser.add_argument(
        "--npz", type=pathlib.Path, default=None, help="also write every tick's values here"
    )
    args = parser.parse_args()

    import jax
    import numpy as np

    from gaitlab.humanoid import robot
    from gaitlab.sweep import grid, store

    groups = {
        "sideways": [int(x) for x in args.sideways.split(",") if x],
        "forward": [int(x) for x in args.forward.split(",") if x],
    }
    ids = np.array(groups["sideways"] + groups["forward"])
    spec = store.read_spec(args.run)
    table = store.read_rollouts(args.run, spec)
    rows = {}
    for rid in ids:
        j = int(np.flatnonzero(table["rollout_id"] == rid)[0])
        rows[int(rid)] = {c: table[c][j] for c in table}
    cells = grid.cells(spec, ids)
    t0 = time.perf_counter()
    (res, rec), params, mc, _ = _simulate(spec, cells)
    sim_s = time.perf_counter() - t0
    print(f"simulated {len(ids)} rollouts in {sim_s:.0f} s", flush=True)
    diag_fn = _diagnose(params, robot.TIMESTEP_S)
    flat = lambda x: x.reshape((-1,) + x.shape[2:])  # noqa: E731
    diag = diag_fn(
        jax.tree_util.tree_map(flat, rec["arm"]),
        jax.tree_util.tree_map(flat, rec["arm_next"]),
        flat(rec["sensordata"]),
        flat(rec["tau"]),
    )
    diag = jax.device_get(diag)
    n_ticks = rec["tau"].shape[1]
    if args.npz:
        np.savez_compressed(
            args.npz,
            rollout_id=ids,
            **{
                f"diag_{key}": v.reshape((len(ids), n_ticks) + v.shape[1:])
                for key, v in diag.items()
            },
            **{f"rec_{key}": v for key, v in rec.items() if key not in ("arm", "arm_next")},
            **{f"res_{key}": v for key, v in res.items()},
        )
    out = []
    for i, rid in enumerate(ids):
        di = {key: v.reshape((len(ids), n_ticks) + v.shape[1:])[i] for key, v in diag.items()}
        s = _analyse(i, rec, res, di, mc, rows[int(rid)], cells)
        s["group"] = "sideways" if int(rid) in groups["sideways"] else "forward"
        out.append(s)

    print("\nreplay against the recorded row (outcome, failure time, drive/commanded x, y):")
    for s in out:
        a, b = s["recorded"], s["replayed"]

        def share(r, ax):
            c = r[f"commanded_angular_impulse_{ax}_nms"]
            return r[f"drive_angular_impulse_{ax}_nms"] / c if c else float("nan")

        print(
            f" {s['rollout_id']} {s['group']:8s} {s['push_direction_deg']:6.1f} deg: "
            f"{a['outcome']}/{b['outcome']} {a['failure_time_s']:.2f}/{b['failure_time_s']:.2f} s"
            f"  cmd x {a['commanded_angular_impulse_x_nms']:.1f}/"
            f"{b['commanded_angular_impulse_x_nms']:.1f}"
            f" y {a['commanded_angular_impulse_y_nms']:.1f}/"
            f"{b['commanded_angular_impulse_y_nms']:.1f}  share x {share(a, 'x'):.2f}/"
            f"{share(b, 'x'):.2f} y {share(a, 'y'):.2f}/{share(b, 'y'):.2f}"
        )
    print("\nfraction of commanded ticks each limit binds:")
    keys = list(out[0]["binding_fraction"])
    short = ["acc-scale", "braked", "ref@rng", "q@rng", "spr-clip", "F-sat", "ctrl-clip"]
    print(f" {'rollout':>8s} {'group':8s} {'ticks':>5s} " + " ".join(f"{h:>9s}" for h in short))
    for s in out:
        print(
            f" {s['rollout_id']:8d} {s['group']:8s} {s['commanded_ticks']:5d} "
            + " ".join(f"{s['binding_fraction'][key]:9.2f}" for key in keys)
        )
    print("\nangular impulse over the commanded ticks, x | y [N m s]:")
    ik = list(out[0]["impulse_xy_nms"])[:-1]
    print(f" {'rollout':>8s} " + " ".join(f"{h:>17s}" for h in ik) + "   y-alone")
    for s in out:
        im = s["impulse_xy_nms"]
        print(
            f" {s['rollout_id']:8d} "
            + " ".join(f"{im[key][0]:8.1f}|{im[key][1]:8.1f}" for key in ik)
            + f" {im['y_alone_solve']:8.1f}"
        )
    print("\nwhere the y impulse went missing (commanded | shortfall [N m s], ticks):")
    for s in out:
        parts = [
            f"{label}: {v['commanded_y_nms']:.1f} | {v['shortfall_y_nms']:.1f} ({v['ticks']})"
            for label, v in s["y_shortfall_by_class"].items()
            if v["ticks"]
        ]
        pk = s["drive_y_impulse_peak_and_final_nms"]
        print(f" {s['rollout_id']} ({s['group']}, y sign {s['y_sign']:+.0f}): " + "; ".join(parts))
        if pk:
            print(
                f"   drive y impulse peak {pk[0]:.1f}, final {pk[1]:.1f}; median |tau| x, y "
                f"{np.round(s['median_abs_tau_nm_xy'], 1).tolist()} N m; waist_p reference "
                f"first/min/max {np.round(s['waist_p_reference_first_min_max_rad'], 2).tolist()}"
            )
    print("\nwhich joints (commanded ticks):")
    for s in out:
        print(f" {s['rollout_id']} ({s['group']}):")
        if not s["commanded_ticks"]:
            print("   no commanded ticks")
            continue
        for key, v in s["binding_joint_ticks"].items():
            if v:
                print(f"   {key}: {v}")
        print(
            f"   median scale {s['median_scale']:.2f} (y alone {s['median_scale_y_alone']:.2f});"
            f" pelvis |roll, pitch, yaw| p50/p90/max "
            f"{np.round(s['pelvis_roll_pitch_yaw_deg_p50_p90_max'], 1).tolist()} deg;"
            f" model - MuJoCo momentum p50/p90/max x,y "
            f"{np.round(s['model_minus_mujoco_drive_momentum_nms_p50_p90_max_xy'], 2).tolist()}"
        )
        print(
            f"   checks: replica {s['replica_max_error_rad_s2']:.2e} rad/s^2, "
            f"arm_step {s['arm_step_max_error_rad']:.2e} rad"
        )

    if args.json:
        from gaitlab import provenance

        doc = {
            "run": str(args.run),
            "git": provenance.git_state(),
            "cpu": provenance.cpu_name(),
            "device": jax.default_backend(),
            "simulate_s": sim_s,
            "near_range_rad": NEAR_RANGE_RAD,
            "saturated_share": SAT_SHARE,
            "rollouts": out,
        }
        doc = _no_nan(doc)
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(doc, indent=1) + "\n")
        print(f"\nwrote {args.json}")


if __name__ == "__main__":
    main()
