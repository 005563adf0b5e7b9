"""Benchmark of whole sweeps, host work included (`gaitlab bench sweep`): what a random layout
per rollout costs against a fixed terrain, on the same cells, batch and device.

For a spec (e.g. sweeps/field-push.toml) it runs, in one process, the sweep itself and its
twin on a fixed terrain (the same cells, strategies, drawn pushes, seed, batch size and
controller; [terrain] replaced by the twin's table, e.g. the paper's ditch), each through
`gaitlab.sweep.engine.run` into a folder of its own, and reports each one's time per rollout
and env-steps/s over the batches after the first (the first holds the compile), the wall
time from each batch's results to the next one's, the host's building of the next batch's
layouts, regions and inputs included (the engine overlaps it with the device's run).
"""

import pathlib

from gaitlab.sweep import engine, store
from gaitlab.sweep import spec as sweep_spec

TWINS = {"ditch": {"kind": "ditch"}}  # the fixed terrains a spec can be compared with


def twin_spec(spec: sweep_spec.SweepSpec, twin: str) -> sweep_spec.SweepSpec:
    """spec on the fixed terrain TWINS[twin], its scenario named "<scenario>-<twin>" (a folder
    of its own); every other field the same."""
    data = spec.to_dict()
    data["terrain"] = dict(TWINS[twin])
    data["scenario"] = f"{spec.scenario}-{twin}"
    data.get("mjx", {}).pop("plan", None)  # a fixed terrain has no field to plan on
    return sweep_spec.from_dict(data)


def row(manifest: dict, folder: pathlib.Path) -> dict:
    """One run's timing: rollouts, batches, compile, s per rollout and env-steps/s (steady,
    over the batches after the first), and its folder."""
    t = manifest["timing"]
    return {
        "scenario": manifest["scenario"],
        "folder": str(folder),
        "rollouts": manifest["rollouts_this_writer"],
        "batch_size": manifest["batch_size"],
        "batches": t["calls"],
        "first_batch_s": t.get("first_call_s"),
        "compile_s": t.get("compile_s"),
        "wall_s": t.get("run_s"),
        "s_per_rollout": 1.0 / t["rollouts_per_s"] if t.get("rollouts_per_s") else None,
        "env_steps_per_s": t.get("env_steps_per_s"),
        "terrain": manifest.get("spec_terrain"),
    }


def run(spec_path, twin: str, runs_dir, *, progress: bool = True) -> list[dict]:
    """Rows of the spec's sweep and its twin's (in that order), run into runs_dir/<scenario>;
    a folder already finished is read, not re-run (its row's read_from_folder says so, its
    timing is the run's that made it)."""
    spec = sweep_spec.load(spec_path)
    rows = []
    for s in (spec, twin_spec(spec, twin)):
        folder = pathlib.Path(runs_dir) / s.scenario
        finished = (folder / store.MANIFEST_FILE).exists()
        manifest = engine.run(s, folder, progress=progress)
        rows.append(
            {
                **row({**manifest, "spec_terrain": s.terrain_config}, folder),
                "read_from_folder": finished,
            }
        )
    random_row, fixed_row = rows
    if random_row["s_per_rollout"] and fixed_row["s_per_rollout"]:
        random_row["time_per_rollout_vs_twin"] = (
            random_row["s_per_rollout"] / fixed_row["s_per_rollout"]
        )
    return rows


def format_rows(rows: list[dict]) -> str:
    lines = [
        f"{'scenario':<22} {'rollouts':>8} {'batch':>6} {'batches':>7} {'compile s':>9} "
        f"{'ms/rollout':>10} {'env-steps/s':>11}"
    ]
    for r in rows:
        ms = "n/a" if r["s_per_rollout"] is None else f"{1e3 * r['s_per_rollout']:.3f}"
        rate = "n/a" if r["env_steps_per_s"] is None else f"{r['env_steps_per_s']:.3g}"
        compile_s = "n/a" if r["compile_s"] is None else f"{r['compile_s']:.1f}"
        lines.append(
            f"{r['scenario']:<22} {r['rollouts']:>8} {r['batch_size']:>6} "
            f"{r['batches']:>7} {compile_s:>9} {ms:>10} {rate:>11}"
        )
    ratio = rows[0].get("time_per_rollout_vs_twin")
    if ratio is not None:
        lines.append(
            f"time per rollout, {rows[0]['scenario']} / {rows[1]['scenario']}: {ratio:.3f}"
        )
    return "\n".join(lines)
