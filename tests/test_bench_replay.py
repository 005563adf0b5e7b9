"""bench step's replay check: a few envs apart is rounding; most apart is a wrong replay."""

import numpy as np

from gaitlab import bench_step


def _row(qpos_error, ctrl_error):
    return {"batch": len(qpos_error), "running_at_end": len(ctrl_error),
            **bench_step._replay_columns("qpos", np.asarray(qpos_error)),
            **bench_step._replay_columns("ctrl", np.asarray(ctrl_error))}


def test_replays_that_agree_say_nothing():
    assert bench_step._replay_warnings(_row([0.0] * 4, [0.0] * 3)) == []


def test_few_envs_apart_is_a_note_and_most_a_warning():
    row = _row([0.0, 0.0, 0.5, 0.0], [1.0, 1.0, 0.0])
    assert row["replay_qpos_apart"] == 1 and row["replay_qpos_error"] == 0.5
    assert row["replay_qpos_error_median"] == 0.0 and row["replay_ctrl_apart"] == 2
    note, warning = bench_step._replay_warnings(row)
    assert note.startswith("note: raw MJX's replay (a)") and "1 of 4 envs" in note
    assert warning.startswith("warning: the controller's replay (b)") and "2 of 3" in warning


def test_no_running_env_leaves_the_controller_unchecked():
    row = _row([0.0, 0.0], [])
    assert row["replay_ctrl_apart"] == 0 and bench_step._replay_warnings(row) == []
