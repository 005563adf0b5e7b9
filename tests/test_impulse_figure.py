"""The capture figure's angular impulse panels: means over every rollout, recovered or not."""

import types

import numpy as np

from gaitlab.analysis import sweep_figures


def test_impulse_ratio_is_averaged_over_all_rollouts_and_torque_over_recovered_ones(
    monkeypatch, tmp_path
):
    saved = {}
    monkeypatch.setattr(sweep_figures, "_save", lambda fig, path: saved.setdefault("fig", fig))
    success = np.array([True, False, True, False])
    rollouts = {
        "rollout_id": np.arange(4),
        "strategy": np.array(["full"] * 4),
        "push_force_n": np.array([100.0, 100.0, 200.0, 200.0]),
        "gap_width_m": np.full(4, 0.3),
        "success": success,
        "outcome_code": np.where(success, 0, 2),
        "failure_time_s": np.where(success, np.nan, 1.0),
        "max_cog_torque_nm": np.array([10.0, 50.0, 20.0, 70.0]),
        "angular_impulse_ratio": np.array([0.5, 1.0, 0.2, np.nan]),
    }
    spec = types.SimpleNamespace(
        strategies=("full",),
        scenario="t",
        sim="mjx",
        push_force_n=tuple(sorted(set(rollouts["push_force_n"]))),
    )
    sweep_figures._capture_statistics(spec, rollouts, tmp_path / "capture.png")
    axes = {ax.get_title(): ax for ax in saved["fig"].axes}
    ratio = axes["angular_impulse_ratio (all rollouts)"].lines[0].get_ydata()
    np.testing.assert_allclose(ratio, [0.75, 0.2])  # NaN (nothing commanded) skipped
    torque = axes["max_cog_torque_nm (recovered)"].lines[0].get_ydata()
    np.testing.assert_allclose(torque, [10.0, 20.0])
