"""bench step: its configurations; its replay check (a few envs apart is rounding, most apart
is a wrong replay)."""

import numpy as np
import pytest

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


def test_configurations_vary_one_axis_at_a_time_under_one_strategy():
    cfgs = bench_step.configs([1024, 16384], stone_counts=[8], caps=[-1], base_batch=16384,
                              strategy="none")
    assert [(c.batch, c.stones, c.contact_cap) for c in cfgs] == [
        (1024, 16, 16), (16384, 16, 16), (16384, 8, 16), (16384, 16, -1)]
    assert {c.strategy for c in cfgs} == {"none"}
    with pytest.raises(ValueError, match="strategy: unknown 'fastest'"):
        bench_step.configs([4], strategy="fastest")
