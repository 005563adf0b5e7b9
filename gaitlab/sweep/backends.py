"""The simulator-backend interface of sweeps and the registry of backends by `sim` name.

A backend is a module (imported lazily, on first use) with

    run_batch(spec: SweepSpec, cells: dict[str, np.ndarray]) -> dict[str, array]
    compile_info(spec: SweepSpec) -> dict        # optional
    check_spec(spec: SweepSpec) -> None          # optional: ValueError for a spec it cannot run
    gait_timing(spec: SweepSpec) -> (initial_shift_s, single_support_s, double_support_s)
                                                 # optional: the nominal step timing, for the
                                                 # push onset's phase (gaitlab.analysis.drawn)

`cells` holds (B,) NumPy arrays, B = spec.batch_size in every call (so nothing recompiles):

    rollout_id          int64    index of the rollout in the grid (gaitlab.grid)
    strategy            int32    gaitlab.core.footstep.Strategy code
    push_force_n, push_duration_s, push_direction_deg, push_onset_s, gap_width_m   float64
    replicate           int64    replicate index within the cell
    valid               bool     False on padding rows, which repeat a valid row; ignored

The push columns hold each row's own push: a grid value, or for an axis the spec draws
(spec.drawn, gaitlab.sweep.grid.draw) the rollout's drawn value, which lies on no grid. A
backend takes every push value from its row and assumes no grid of them.

The rollout's randomness (layout jitter, initial perturbation) must come from
`gaitlab.grid.rollout_key(spec.seed, rollout_id)` only, so that a result depends on the rollout and
not on the batch it ran in. Per-row arrays that enter the backend's jitted rollout go through
`gaitlab.sharding.shard_rows` first: that splits the batch over all local devices.

`run_batch` returns (B,) arrays (NumPy or JAX), one row per cell row:

    outcome             int      a code of gaitlab.sim.outcomes (never RUNNING)
    failure_time_s      float    time of the first failure; NaN exactly when outcome is SUCCESS
    env_steps           int      optional: simulator steps taken (gives env-steps/s in the manifest)
    <statistic>_<unit>  numeric  any capture statistics, e.g. steps_to_recover,
                                 max_cog_torque_nm, first_landing_x_m, case_counts_a ...

The engine writes every returned column; names must be identifiers and must not clash with the
cell columns. `compile_info(spec)` returns JSON-serializable facts about the compiled rollout
(time step, model sizes) for the manifest. `check_spec(spec)` runs before the results folder is
made, so a spec the backend refuses leaves no folder behind.
"""

import importlib
import types
from collections.abc import Mapping

import numpy as np

from gaitlab.sim import outcomes

BACKENDS = {
    "lipm": "gaitlab.sweep.backend_lipm",
    "mjx": "gaitlab.sweep.backend_mjx",
}  # `sim` name -> module

CELL_COLUMNS = {
    "rollout_id": np.int64,
    "strategy": np.int32,
    "push_force_n": np.float64,
    "push_duration_s": np.float64,
    "push_direction_deg": np.float64,
    "push_onset_s": np.float64,
    "gap_width_m": np.float64,
    "replicate": np.int64,
    "valid": np.bool_,
}
REQUIRED_RESULTS = ("outcome", "failure_time_s")


def load(sim: str) -> types.ModuleType:
    """The backend module registered for `sim`; ValueError if unknown or not importable."""
    if sim not in BACKENDS:
        raise ValueError(f"sim: unknown {sim!r}; allowed: {', '.join(BACKENDS)}")
    try:
        module = importlib.import_module(BACKENDS[sim])
    except ImportError as e:
        raise ValueError(f"sim: backend {sim!r} ({BACKENDS[sim]}) cannot be imported: {e}") from e
    if not callable(getattr(module, "run_batch", None)):
        raise ValueError(f"sim: backend {sim!r} ({BACKENDS[sim]}) has no run_batch function")
    return module


def check_results(sim: str, results: Mapping, valid: np.ndarray) -> dict[str, np.ndarray]:
    """Host copies of a backend's results for one batch, validated against the interface.

    valid: (B,) the cells' valid mask; the checks of values apply to valid rows only.
    Raises ValueError naming the backend, the column and the first offending row.
    """
    where = f"backend {sim!r}"
    if not isinstance(results, Mapping):
        raise ValueError(
            f"{where}: run_batch must return a dict of arrays, got {type(results).__name__}"
        )
    missing = [name for name in REQUIRED_RESULTS if name not in results]
    if missing:
        raise ValueError(
            f"{where}: result column {missing[0]!r} missing; required: "
            f"{', '.join(REQUIRED_RESULTS)}"
        )
    host = {}
    for name, value in results.items():
        if not (isinstance(name, str) and name.isidentifier()) or name in CELL_COLUMNS:
            raise ValueError(
                f"{where}: result column {name!r} must be an identifier other than "
                f"the cell columns {', '.join(CELL_COLUMNS)}"
            )
        array = np.asarray(value)
        if array.shape != valid.shape:
            raise ValueError(
                f"{where}: result column {name!r} has shape {array.shape}, expected {valid.shape}"
            )
        if not (np.issubdtype(array.dtype, np.number) or array.dtype == np.bool_):
            raise ValueError(
                f"{where}: result column {name!r} has dtype {array.dtype}; "
                "expected numbers or booleans"
            )
        host[name] = array
    outcome, failure_time_s = host["outcome"][valid], host["failure_time_s"][valid]
    if not np.issubdtype(host["outcome"].dtype, np.integer):
        raise ValueError(f"{where}: outcome must hold integer codes, got {host['outcome'].dtype}")
    unknown = ~np.isin(outcome, list(outcomes.NAMES))
    if unknown.any():
        row = np.flatnonzero(valid)[np.argmax(unknown)]
        raise ValueError(
            f"{where}: outcome {outcome[unknown][0]} in row {row} is not a code of "
            f"gaitlab.outcomes; allowed: {outcomes.NAMES}"
        )
    wrong = np.isnan(failure_time_s) != (outcome == outcomes.SUCCESS)
    if wrong.any():
        row = np.flatnonzero(valid)[np.argmax(wrong)]
        raise ValueError(
            f"{where}: failure_time_s must be NaN exactly for successful rollouts; "
            f"row {row} has outcome {outcomes.name(outcome[np.argmax(wrong)])} and "
            f"failure_time_s {failure_time_s[np.argmax(wrong)]}"
        )
    return host
