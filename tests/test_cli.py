"""The gaitlab command: help, validation messages, and the ditch decision table."""

import subprocess
import sys

import pytest

from gaitlab.cli import app as cli
from gaitlab.scenarios import ditch_decisions


def test_help_lists_the_subcommands():
    out = subprocess.run(
        [sys.executable, "-m", "gaitlab.cli", "--help"], capture_output=True, text=True, check=True
    ).stdout
    for name in ("info", "decide", "run", "strategies", "sweep", "plot", "render", "bench"):
        assert name in out


def test_strategies_rejects_an_unknown_scenario_and_negative_forces(capsys):
    for argv, message in (
        (["strategies", "moon", "100"], "scenario: unknown 'moon'"),
        (["strategies", "paper-ditch", "100,-5"], "forces: expected"),
    ):
        with pytest.raises(SystemExit):
            cli.main(argv)
        assert message in capsys.readouterr().err


def test_bench_rejects_a_window_of_no_steps(capsys):
    for argv in (["bench", "step", "--steps", "0"], ["bench", "step", "--repeats", "x"]):
        with pytest.raises(SystemExit) as exit_info:
            cli.main(argv)
        assert exit_info.value.code == 2
        assert "expected a positive integer" in capsys.readouterr().err


def test_bench_rejects_counts_below_one_and_caps_other_than_minus_one(capsys):
    for argv, message in (
        (["bench", "step", "--stones", "8,-3"], "positive integers"),
        (["bench", "step", "--batch", "0"], "positive integers"),
        (["bench", "step", "--iterations", "x"], "comma-separated integers"),
        (["bench", "step", "--caps", "0"], "each positive or -1"),
    ):
        with pytest.raises(SystemExit) as exit_info:
            cli.main(argv)
        assert exit_info.value.code == 2
        assert message in capsys.readouterr().err


def test_bad_strategy_is_a_clear_error(capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["decide", "--strategies", "fast"])
    assert exit_info.value.code == 2
    assert "strategy: unknown 'fast'; expected one of none, position" in capsys.readouterr().err


def test_scenario_validation_names_the_field():
    with pytest.raises(ValueError, match="gap_width_m"):
        ditch_decisions.DitchScenario(gap_width_m=-0.1)
    with pytest.raises(ValueError, match="forces_n"):
        ditch_decisions.decision_table([-5.0])


@pytest.mark.slow
def test_decision_table_follows_the_strategies():
    rows = ditch_decisions.decision_table([0.0, 700.0], strategies=["none", "position", "full"])
    by = {(r["strategy"], r["push_force_n"]): r for r in rows}
    # No push: every strategy keeps the nominal step beside the support foot.
    for s in ("none", "position", "full"):
        assert by[(s, 0.0)]["case"] == "a" and by[(s, 0.0)]["landing_x_m"] == pytest.approx(0.0)
    # A hard push: position alone lands in the ditch; the paper's method stays on the ground.
    assert not by[("position", 700.0)]["in_region"]
    assert by[("full", 700.0)]["in_region"]
    assert by[("none", 700.0)]["landing_x_m"] == 0.0
