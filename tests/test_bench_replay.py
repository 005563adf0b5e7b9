"""bench step: its configurations (from a sweep spec too); its replay check (a few envs apart
is rounding, most apart is a wrong replay)."""

import dataclasses
import json

import numpy as np
import pytest

from gaitlab.bench import step as bench_step
from gaitlab.humanoid.params import ControllerParams


def _row(qpos_error, ctrl_error):
    return {
        "batch": len(qpos_error),
        "running_at_end": len(ctrl_error),
        **bench_step._replay_columns("qpos", np.asarray(qpos_error)),
        **bench_step._replay_columns("ctrl", np.asarray(ctrl_error)),
    }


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
    cfgs = bench_step.configs(
        [1024, 16384], stone_counts=[8], caps=[-1], base_batch=16384, strategy="none"
    )
    assert [(c.batch, c.stones, c.contact_cap) for c in cfgs] == [
        (1024, 16, 16),
        (16384, 16, 16),
        (16384, 8, 16),
        (16384, 16, -1),
    ]
    assert {c.strategy for c in cfgs} == {"none"}
    with pytest.raises(ValueError, match="strategy: unknown 'fastest'"):
        bench_step.configs([4], strategy="fastest")


def test_a_sweep_spec_sets_the_base_as_that_sweep_runs_it():
    base = bench_step.base_from_spec("sweeps/force-gap.toml")
    assert base == dict(
        stones=16,
        solver_iterations=4,
        ls_iterations=8,
        contact_cap=16,
        controller=(("preset", "map"),),
    )
    cfgs = bench_step.configs([1024], stone_counts=[8], base_batch=1024, **base)
    assert [c.stones for c in cfgs] == [16, 8]
    assert {c.controller for c in cfgs} == {base["controller"]}
    # As a configuration travels to its own process and back.
    assert all(bench_step.config_from_json(json.dumps(dataclasses.asdict(c))) == c for c in cfgs)
    # Its rows say which controller they timed.
    assert bench_step.controller_label({"controller": dict(base["controller"])}) == " + preset=map"
    assert bench_step.controller_label(
        {"controller": {"preset": "map", "landing_tail_s": 0.1}}
    ) == (" + preset=map, landing_tail_s=0.1")
    assert bench_step.controller_label({"controller": {}}) == ""


def test_the_controller_of_a_configuration_is_the_one_timed(monkeypatch):
    seen = {}

    def make(strategy, **overrides):
        seen.update(overrides, strategy=strategy)
        raise StopIteration  # before any model or compile

    monkeypatch.setattr(ControllerParams, "make", make)
    with pytest.raises(StopIteration):
        bench_step.functions(bench_step.Config(4, controller=(("liftoff_hold_max_s", 1.0),)), 2)
    assert seen == dict(strategy="full", preset="map", liftoff_hold_max_s=1.0)


def test_a_spec_bench_step_cannot_time_is_refused(tmp_path):
    with pytest.raises(ValueError, match="sim = 'lipm'; bench step times the MJX pipeline"):
        bench_step.base_from_spec("sweeps/default.toml")
    text = open("sweeps/force-gap.toml").read()
    caps = tmp_path / "caps.toml"
    caps.write_text(text + "\n[mjx]\nmax_contact_points = 8\nmax_geom_pairs = 16\n")
    with pytest.raises(
        ValueError,
        match=r"max_contact_points \(8\) and mjx.max_geom_pairs "
        r"\(16\) differ",
    ):
        bench_step.base_from_spec(caps)
    times = tmp_path / "times.toml"
    times.write_text(text.replace("[controller]\n", "[controller]\nmin_step_time_s = 0.05\n"))
    with pytest.raises(ValueError, match="controller.min_step_time_s: must be > "):
        bench_step.base_from_spec(times)


def test_interleaved_rounds_call_each_function_once_per_round_in_turn():
    order = []
    calls = {
        name: (lambda *a, name=name: order.append((name, a)), (name,), "extra")
        for name in ("a", "b")
    }
    times = bench_step.time_interleaved(calls, rounds=3)
    assert order == [("a", ("a",)), ("b", ("b",))] * 3
    assert {k: len(t) for k, t in times.items()} == {"a": 3, "b": 3}


def test_the_breakdown_table_gives_each_part_its_column():
    row = dict(
        batch=16384,
        stones=16,
        solver_iterations=4,
        contact_cap=16,
        raw_steps_per_s=1e6,
        raw_state_only_steps_per_s=1.25e6,
        controller_steps_per_s=2e7,
        pipeline_steps_per_s=1e9 / 1100,
    )
    old = {k: v for k, v in row.items() if k != "raw_state_only_steps_per_s"}
    header, new_line, old_line = bench_step.format_breakdown([row, old]).splitlines()
    assert header.split()[-6:] == ["(a0)", "sensors", "ctrl", "(b)", "rest", "(c)"]
    assert new_line.split()[-5:] == ["800", "200", "50", "50", "1100"]
    assert old_line.split()[-5:] == ["1000", "-", "50", "50", "1100"]
