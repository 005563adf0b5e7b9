"""The figures and files of a single-robot run: the paper's Fig. 8 (landing target, time to
landing and COG torque over time), time series, cases.csv, traces.npz and the manifest."""

from __future__ import annotations

import json
import os
import pathlib
import platform
import time

import jax
import numpy as np

from gaitlab import provenance, terrain
from gaitlab.core import paper
from gaitlab.humanoid import gait, robot
from gaitlab.scenarios import push
from gaitlab.sim import outcomes


def run_manifest(command_line: list[str], extra: dict) -> dict:
    """Versions, git commit, command line and device of a results folder."""
    git = provenance.git_state()
    return dict(
        command=" ".join(["gaitlab", *command_line]),
        git_commit=git["commit"],
        git_dirty=git["dirty"],
        versions=provenance.package_versions(),
        python=platform.python_version(),
        device=f"{jax.default_backend()}: {jax.devices()[0].device_kind}",
        host=f"{provenance.cpu_name()}, {os.cpu_count()} cores",
        written=time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        timestep_s=robot.TIMESTEP_S,
        robot_mass_kg=robot.MASS_KG,
        paper_mass_kg=paper.JAXON_MASS_KG,
        **extra,
    )


FIGURE_CASES = 4  # fig8.png and traces.npz hold the first this many cases


def write_cases_csv(path: pathlib.Path, cases, results) -> None:
    """One row per case: its fields, the outcome's name and every scalar result column."""
    cols = [k for k in results if np.ndim(results[k]) == 1]
    lines = [
        ",".join(
            [
                "strategy",
                "push_force_n",
                "push_duration_s",
                "push_direction_rad",
                "push_onset_s",
                "gap_width_m",
                "seed",
                "outcome_name",
                *cols,
            ]
        )
    ]
    for i, c in enumerate(cases):
        vals = [
            c.strategy,
            c.push_force_n,
            c.push_duration_s,
            c.push_direction_rad,
            c.push_onset_s,
            c.gap_width_m,
            c.seed,
            outcomes.name(results["outcome"][i]),
        ]
        vals += [f"{float(results[k][i]):.6g}" for k in cols]
        lines.append(",".join(str(v) for v in vals))
    path.write_text("\n".join(lines) + "\n")


def write_results(
    out: pathlib.Path, sc: push.PushScenario, cases, results, traces, argv, wall_s: float
) -> list[pathlib.Path]:
    """A results folder: cases.csv (one row per case), traces.npz (landing target, step time,
    torque, CP, COM over time) and fig8.png of the first FIGURE_CASES cases, manifest.json.
    Returns the written paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "cases.csv", out / "traces.npz", out / "fig8.png", out / "manifest.json"]
    write_cases_csv(paths[0], cases, results)
    keep = ("landing_m", "time_to_land_s", "phase", "cog_torque_nm", "cp_m", "com_m", "steps_done")
    shown = traces[:FIGURE_CASES]
    np.savez_compressed(
        paths[1],
        time_s=traces[0]["time_s"],
        **{k: np.stack([t[k] for t in shown]).astype(np.float32) for k in keep},
    )
    plot_fig8(sc, cases[:FIGURE_CASES], shown, paths[2])
    extra = dict(
        scenario=sc.name,
        description=sc.description,
        cases=len(cases),
        batch=len(cases),
        figure_cases=len(shown),
        episode_s=sc.cfg.episode_s,
        wall_s=round(wall_s, 1),
        outcome_codes=outcomes.NAMES,
        push_force_note=(
            f"paper: 400 N x 0.1 s on JAXON ({paper.JAXON_MASS_KG:.0f} kg); "
            f"scaled by mass to {push.PAPER_PUSH_FORCE_N:.1f} N for this "
            f"{robot.MASS_KG:.0f} kg robot"
        ),
    )
    paths[3].write_text(json.dumps(run_manifest(argv, extra), indent=2) + "\n")
    return paths


def plot_fig8(sc: push.PushScenario, cases, traces, path) -> None:
    """Fig. 8 of the paper for each case: landing target (sole centre, x and y), time to landing
    (double supports shaded) and COG torque over time, with the push shaded and the gap's x
    range marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(cases)
    fig, ax = plt.subplots(3, n, figsize=(5.5 * n, 8), sharex=True, squeeze=False)
    off = robot.SOLE_CENTER_M
    for j, (c, r) in enumerate(zip(cases, traces)):
        t = r["time_s"]
        ss = r["phase"] == gait.PHASE_SINGLE
        land = np.where(ss[:, None], r["landing_m"][:, :2] + off, np.nan)
        a = ax[0, j]
        a.plot(t, land[:, 0], label="landing x (sole centre)")
        a.plot(t, land[:, 1], label="landing y")
        a.plot(t, r["cp_m"][:, 0], lw=0.8, alpha=0.6, label="CP x")
        if sc.kind == "ditch":
            a.axhspan(
                terrain.EDGE_X_M, terrain.EDGE_X_M + c.gap_width_m, color="0.85", label="ditch (x)"
            )
        a.set_ylabel("[m]")
        a.set_title(
            f"{c.strategy}, {c.push_force_n:.0f} N x {c.push_duration_s:.2f} s "
            f"at {c.push_onset_s:.2f} s",
            fontsize=9,
        )
        b = ax[1, j]
        b.plot(t, np.where(ss, r["time_to_land_s"], np.nan), label="time to landing")
        ds = (r["phase"] == gait.PHASE_DOUBLE).astype(int)
        edges = np.flatnonzero(np.diff(np.r_[0, ds, 0]))
        for k, (lo, hi) in enumerate(zip(edges[::2], edges[1::2])):
            b.axvspan(
                t[lo],
                t[hi - 1],
                color="tab:green",
                alpha=0.15,
                label="double support" if k == 0 else None,
            )
        b.set_ylabel("[s]")
        d = ax[2, j]
        d.plot(t, r["cog_torque_nm"][:, 1], label="COG torque about y (dL/dt)")
        d.plot(t, r["cog_torque_nm"][:, 0], label="COG torque about x")
        d.set_ylabel("[N m]")
        d.set_xlabel("time [s]")
        for a_ in (a, b, d):
            a_.axvspan(
                c.push_onset_s, c.push_onset_s + c.push_duration_s, color="tab:red", alpha=0.2
            )
            a_.grid(True)
            a_.legend(loc="upper left", fontsize=7)
    fig.suptitle(f"{sc.name}: landing position, time and COG torque (cf. paper Fig. 8); red: push")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def write_comparison(
    path: pathlib.Path, sc: push.PushScenario, cases, results, rows, argv, wall_s: float
) -> list[pathlib.Path]:
    """strategies.csv (one row per case, as cases.csv) and strategies.json (the table, with
    the manifest fields) in path's folder. Returns the written paths."""
    path.mkdir(parents=True, exist_ok=True)
    out = [path / "strategies.csv", path / "strategies.json"]
    write_cases_csv(out[0], cases, results)
    extra = dict(
        scenario=sc.name,
        cases=len(cases),
        episode_s=sc.cfg.episode_s,
        wall_s=round(wall_s, 1),
        table=rows,
        outcome_codes=outcomes.NAMES,
    )
    m = run_manifest([], extra)
    m["command"] = " ".join(["gaitlab", *argv])
    out[1].write_text(json.dumps(m, indent=2) + "\n")
    return out


def plot_result(r: dict, path: str, title: str = "") -> None:
    """Time-series figure of one rollout: COM, CP, desired and measured ZMP and footsteps in x and
    y; phase, step time left and the COG torque; vertical foot loads."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = r["time_s"]
    fig, ax = plt.subplots(4, 1, figsize=(11, 11), sharex=True)
    for i, axis in enumerate("xy"):
        a = ax[i]
        a.plot(t, r["com_m"][:, i], label="COM")
        a.plot(t, r["cp_m"][:, i], label="CP")
        a.plot(t, r["zmp_des_m"][:, i], label="ZMP desired (Eq. 10, projected)")
        a.plot(t, r["zmp_meas_m"][:, i], label="ZMP measured", alpha=0.6)
        ss = r["phase"] == gait.PHASE_SINGLE
        a.plot(t[ss], r["landing_m"][ss, i], ".", ms=2, label="swing landing target (ankle)")
        a.set_ylabel(f"{axis} [m]")
        a.grid(True)
        a.legend(loc="upper left", fontsize=7)
    ax[2].plot(t, r["time_to_land_s"], label="time to landing [s]")
    ax[2].plot(t, r["phase"] * 0.1, label="phase / 10 (0 stand, 1 double, 2 single)")
    ax[2].plot(t, r["cog_torque_nm"][:, 0] / 1000.0, label="COG torque x [kN m]")
    ax[2].plot(t, r["cog_torque_nm"][:, 1] / 1000.0, label="COG torque y [kN m]")
    ax[2].grid(True)
    ax[2].legend(loc="upper left", fontsize=7)
    ax[3].plot(t, r["foot_force_n"][:, 0], label="left foot load [N]")
    ax[3].plot(t, r["foot_force_n"][:, 1], label="right foot load [N]")
    ax[3].set_xlabel("time [s]")
    ax[3].grid(True)
    ax[3].legend(loc="upper left", fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
