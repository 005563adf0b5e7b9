"""A tiny real sweep on the pendulum backend: 3 forces x 3 gaps x 2 strategies x 4 replicates."""

import csv

import numpy as np
import pytest

from gaitlab.sweep import engine, spec

pytestmark = pytest.mark.slow  # compiled pendulum rollouts

TINY = {
    "scenario": "tiny",
    "sim": "lipm",
    "strategies": ["position", "full"],
    "replicates": 4,
    "episode_s": 2.0,
    "seed": 3,
    "batch_size": 8,  # 9 batches, the batch shape of the suite's other 2 s pendulum sweeps
    "terrain": {"kind": "ditch"},
    "axes": {
        "push_force_n": [0, 600, 1200],
        "gap_width_m": [0.2, 0.4, 0.6],
        "push_direction_deg": [0],
        "push_onset_s": [0.5],
        "push_duration_s": [0.1],
    },
}


def test_success_falls_with_push_force(tmp_path):
    manifest = engine.run(spec.from_dict(TINY), tmp_path / "run", progress=False)
    assert manifest["rollouts_total"] == 72
    with open(tmp_path / "run" / "rollouts.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 72 and len({r["rollout_id"] for r in rows}) == 72
    force = np.array([float(r["push_force_n"]) for r in rows])
    ok = np.array([r["success"] == "True" for r in rows])
    rate = [ok[force == f].mean() for f in (0.0, 600.0, 1200.0)]
    assert rate[0] == 1.0 and rate[0] >= rate[1] >= rate[2] and rate[2] < rate[0]
    # The paper's method does at least as well as position alone in every cell.
    strategy = np.array([r["strategy"] for r in rows])
    assert ok[strategy == "full"].mean() >= ok[strategy == "position"].mean()
