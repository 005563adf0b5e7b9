"""sweep.rerun: chosen rollouts of a sweep run again, rollout by rollout the same cells, with the
[controller] table changed."""

import pathlib

import numpy as np
import pytest

from gaitlab.errors import GaitlabError
from gaitlab.humanoid import arm_drive
from gaitlab.sim import outcomes
from gaitlab.sweep import backend_mjx, backends, engine, grid, rerun, store
from gaitlab.sweep import spec as spec_mod


def _lipm_spec():
    return spec_mod.from_dict(
        {
            "scenario": "rerun-test",
            "sim": "lipm",
            "strategies": ["position+time", "full"],
            "replicates": 2,
            "episode_s": 2.0,
            "seed": 3,
            "batch_size": 8,
            "terrain": {"kind": "ditch"},
            "axes": {
                "push_force_n": [200.0, 500.0],
                "gap_width_m": [0.2, 0.4],
                "push_direction_deg": [0.0],
                "push_onset_s": [0.5],
                "push_duration_s": [0.1],
            },
        }
    )


@pytest.mark.slow
def test_rerun_gives_the_rows_of_a_full_run_for_the_same_ids():
    spec = _lipm_spec()
    ids = np.arange(spec.n_rollouts)
    module = backends.load(spec.sim)
    # The full run in batches of 8 in id order (the batch shape of the rerun below, and of the
    # other 2 s pendulum sweeps of the suite: one compile).
    parts = []
    for start in range(0, spec.n_rollouts, 8):
        cells = grid.cells(spec, ids[start : start + 8])
        parts.append(
            backends.check_results(spec.sim, module.run_batch(spec, cells), cells["valid"])
        )
    results = {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
    full = engine.rollouts_table(spec, {**results, "rollout_id": ids})
    pick = np.array([13, 2, 7, 9, 0, 15, 4, 11, 6])  # any order, two batches (one padded)
    table = rerun.rerun(spec, pick, batch_size=8)
    np.testing.assert_array_equal(table["rollout_id"], pick)
    for name in ("strategy", "push_force_n", "gap_width_m", "replicate", "outcome"):
        np.testing.assert_array_equal(table[name], full[name][pick])
    np.testing.assert_allclose(table["max_cog_torque_nm"], full["max_cog_torque_nm"][pick])


def test_controller_overrides_change_the_spec_and_are_validated():
    spec = spec_mod.load("sweeps/preview.toml")
    changed = rerun.with_controller(spec, {"arm_momentum_drive": 1})
    assert dict(changed.controller) == {"preset": "map", "arm_momentum_drive": 1.0}
    assert changed.push_force_n == spec.push_force_n and changed.n_rollouts == spec.n_rollouts
    with pytest.raises(GaitlabError, match="controller.swing_speed_max_mps"):
        rerun.with_controller(spec, {"swing_speed_max_mps": -1.0})
    with pytest.raises(GaitlabError, match="controller"):
        rerun.with_controller(spec, {"no_such_field": 1.0})


@pytest.mark.parametrize(
    "ids, match",
    [([], "at least one"), ([0, 0], "at most once"), ([-1], "must lie"), ([10**6], "must lie")],
)
def test_bad_rollout_ids_are_refused(ids, match):
    with pytest.raises(GaitlabError, match=match):
        rerun.rerun(_lipm_spec(), ids)


def test_rerun_on_mjx_gives_the_backend_the_committed_cells_and_the_changed_controller(
    monkeypatch,
):
    # Two of the committed preview's `full` rollouts (800 N over 0.5 m), rerun with the arms
    # alone (arm_momentum_drive 1) instead of the default arms and waist. The MJX batch itself
    # (backend_mjx.simulate) is replaced by one that keeps what it is given: the rollouts
    # themselves are tests/mjx_batch.py's, the sweep program is what `make run` runs.
    spec = spec_mod.load("sweeps/preview.toml")
    table = store.read_rollouts(pathlib.Path("results/preview"), spec)
    ids = np.array([spec.n_rollouts - 1, spec.n_rollouts - 2])
    rows = [int(np.flatnonzero(table["rollout_id"] == i)[0]) for i in ids]
    committed = {name: column[rows] for name, column in table.items()}
    given = []

    def simulate(changed, cells, record_every=0):
        given.append((changed, cells))
        n = len(cells["rollout_id"])
        return {"outcome": np.full(n, outcomes.SUCCESS), "failure_time_s": np.full(n, np.nan)}, None

    monkeypatch.setattr(backend_mjx, "simulate", simulate)
    arms = rerun.rerun(spec, ids, {"arm_momentum_drive": 1})
    [(changed, cells)] = given  # one batch of the two
    np.testing.assert_array_equal(cells["rollout_id"], ids)
    np.testing.assert_array_equal(arms["rollout_id"], ids)
    for name in ("strategy", "push_force_n", "gap_width_m", "replicate"):
        np.testing.assert_array_equal(arms[name], committed[name])
    assert set(arms["strategy"]) == {"full"}
    # The changed table gives the arms' drive and its torque bound (the parameters
    # backend_mjx._compiled builds the batch's program from), the same MJX configuration.
    params = backend_mjx.controller_params(changed.controller)
    default = backend_mjx.controller_params(spec.controller)
    assert params.arm_momentum_drive == arm_drive.ArmDrive.ARMS
    assert default.arm_momentum_drive == arm_drive.ArmDrive.ARMS_WAIST
    np.testing.assert_array_equal(
        params.step.torque_max_nm, arm_drive.DELIVERABLE[arm_drive.ArmDrive.ARMS].torque_nm
    )
    assert backend_mjx.config_for(changed) == backend_mjx.config_for(spec)
