"""`gaitlab render RUN --rollout ID`: re-simulate one rollout of a sweep alone and film it.

The rollout is rebuilt from the results folder's resolved spec and its rollout_id (cell, key,
layout, initial state), simulated alone on this machine's default device with the same
backend code, and its outcome checked against the recorded one; then MuJoCo's offscreen
renderer writes an mp4 (and a PNG still at the push).
"""

import csv
import pathlib
from collections.abc import Callable

import jax
import numpy as np

from gaitlab.analysis import video
from gaitlab.humanoid import robot
from gaitlab.sim import outcomes
from gaitlab.sim.mjx import scene as mjx_scene
from gaitlab.sweep import backend_mjx, grid, store
from gaitlab.sweep import spec as spec_mod

RECORD_EVERY = 20  # 2 ms steps per recorded frame: 25 frames per second


def recorded_row(run_dir: pathlib.Path, rollout_id: int) -> dict:
    """The row of rollouts.csv for rollout_id; ValueError if the run has no such rollout."""
    path = store.rollouts_path(run_dir)
    if not path.exists():
        raise ValueError(f"{run_dir}: no {store.ROLLOUTS_FILE}; is it a finished sweep?")
    with store.open_text(path) as f:
        for i, row in enumerate(csv.DictReader(f)):
            try:
                if int(row["rollout_id"]) == rollout_id:
                    return row
            except (KeyError, TypeError, ValueError):
                raise ValueError(
                    f"{path}: row {i + 1} has no integer rollout_id; not a sweep's "
                    "rollouts table, or one cut short"
                ) from None
    raise ValueError(f"rollout: {rollout_id} is not in {path}")


def replay(
    run_dir, rollout_id: int, out=None, progress: Callable[[str], None] | None = None
) -> dict:
    """Re-simulate rollout_id of a sweep; returns {recorded, replayed, video}.

    Raises ValueError for a run that is not an mjx sweep, an unknown rollout, or a replayed
    outcome that differs from the recorded one (after writing the video, for inspection).
    progress, if given, is called with one line per phase (simulating, filming).
    """
    say = progress or (lambda text: None)
    run_dir = pathlib.Path(run_dir)
    spec = spec_mod.load(run_dir / store.SPEC_FILE)
    if spec.sim != "mjx":
        raise ValueError(
            f"render: {run_dir} is a {spec.sim!r} sweep; only mjx sweeps have a humanoid to film"
        )

    row = recorded_row(run_dir, rollout_id)
    out = pathlib.Path(out) if out else run_dir / f"rollout-{rollout_id}.mp4"
    if out.suffix.lower() != ".mp4":  # refused before the simulation, not after it
        raise ValueError(f"video: expected a .mp4 file name, got {str(out)!r}")
    cells = grid.cells(spec, np.array([rollout_id]))
    say(f"compiling and simulating rollout {rollout_id} alone ({spec.episode_s:g} s)...")
    results, trace = jax.device_get(backend_mjx.simulate(spec, cells, RECORD_EVERY))
    replayed = outcomes.name(int(results["outcome"][0]))
    layouts, _ = backend_mjx.row_inputs(spec, cells)
    qpos = np.asarray(trace[1][0])
    fps = 1.0 / (RECORD_EVERY * robot.TIMESTEP_S)
    say(f"rendering {len(qpos)} frames into {out}...")
    video.video(
        mjx_scene.layout_model(layouts[0]),
        qpos,
        fps,
        out,
        still_s=float(cells["push_onset_s"][0]),
        still_path=out.with_suffix(".png"),
    )
    summary = dict(recorded=row["outcome"], replayed=replayed, video=str(out))
    if replayed != row["outcome"]:
        raise ValueError(
            f"render: rollout {rollout_id} replayed as {replayed}, recorded as "
            f"{row['outcome']} (video {out}); keys, layouts and pushes do not "
            "depend on the batch, but float rounding does, so a rollout on the "
            "edge of its cell's outcome can end the other way when simulated alone"
        )
    return summary
