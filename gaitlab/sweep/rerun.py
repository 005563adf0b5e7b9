"""Re-running chosen rollouts of a sweep with other controller settings (`rerun`): the same
cells, strategies, layouts and initial perturbations (all follow from the spec and the rollout
id), with the [controller] table changed, so that a study compares a setting rollout by rollout
against a committed run."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from gaitlab.errors import GaitlabError
from gaitlab.sweep import backends, engine, grid
from gaitlab.sweep import spec as spec_mod
from gaitlab.sweep.spec import SweepSpec


def with_controller(spec: SweepSpec, controller_overrides: Mapping) -> SweepSpec:
    """spec with its [controller] table updated by controller_overrides (field -> value, the
    fields of spec.CONTROLLER_FIELDS and `preset`), validated as a spec file's would be."""
    table = {**dict(spec.controller), **dict(controller_overrides)}
    return spec_mod.from_dict({**spec.to_dict(), "controller": table})


def rerun(
    spec: SweepSpec,
    rollout_ids: Sequence[int],
    controller_overrides: Mapping = (),
    *,
    batch_size: int | None = None,
) -> dict[str, np.ndarray]:
    """The rollouts table (engine.rollouts_table: one row per id, in the given order) of
    rollouts rollout_ids of spec, run again with its [controller] table updated by
    controller_overrides (with_controller).

    Runs the spec's backend in batches of batch_size (default: the spec's, lowered to the
    number of ids), the last one padded. GaitlabError for ids outside the grid or repeated,
    or for overrides the spec refuses.
    """
    ids = np.asarray(rollout_ids, dtype=np.int64).ravel()
    if ids.size == 0:
        raise GaitlabError("rollout_ids: need at least one rollout id")
    if not (ids.min() >= 0 and ids.max() < spec.n_rollouts):
        raise GaitlabError(
            f"rollout_ids: must lie in [0, {spec.n_rollouts}) for this spec, got "
            f"[{ids.min()}, {ids.max()}]"
        )
    if len(np.unique(ids)) != len(ids):
        raise GaitlabError("rollout_ids: each id at most once")
    changed = with_controller(spec, dict(controller_overrides))
    batch = min(batch_size or changed.batch_size, len(ids))
    module = backends.load(changed.sim)
    if hasattr(module, "check_spec"):
        module.check_spec(changed)
    parts = []
    for start in range(0, len(ids), batch):
        chunk = ids[start : start + batch]
        cells = grid.pad(grid.cells(changed, chunk), batch)
        results = backends.check_results(
            changed.sim, module.run_batch(changed, cells), cells["valid"]
        )
        parts.append({name: np.asarray(values)[: len(chunk)] for name, values in results.items()})
    results = {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
    results["rollout_id"] = ids
    return engine.rollouts_table(changed, results)
