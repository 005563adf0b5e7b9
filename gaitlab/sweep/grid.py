"""The grid of a sweep: each rollout's cell from its `rollout_id`, its key, and batch padding.

The grid is the cartesian product, in this order (the first varies slowest):

    push_force_n x gap_width_m x push_direction_deg x push_onset_s x push_duration_s
    x strategy x replicate

and a rollout's `rollout_id` is its flat index in it. Ids depend on the spec only, never on the
batch size, chunking or device count; so does each rollout's key. A drawn push axis
(spec.Uniform) counts as a dimension of size 1: each rollout draws its own value (`draw`).
"""

import jax
import jax.numpy as jnp
import numpy as np

from gaitlab import terrain
from gaitlab.core import footstep
from gaitlab.sweep.backends import CELL_COLUMNS
from gaitlab.sweep.spec import AXES, SweepSpec, Uniform

ORDER = AXES + ("strategy", "replicate")
LAYOUT_FOLD = 1  # fold of a rollout's key that seeds its layout and initial state
# Fold of a rollout's key that draws each axis (an axis of its own stream, away from LAYOUT_FOLD).
DRAW_FOLDS = {name: 100 + i for i, name in enumerate(AXES)}
DRAW_DIGITS = 6  # significant digits of a drawn value


def shape(spec: SweepSpec) -> tuple[int, ...]:
    """Sizes of the grid's dimensions, in ORDER (1 for a drawn axis)."""
    return tuple(1 if isinstance(v, Uniform) else len(v) for v in spec.axes.values()) + (
        len(spec.strategies),
        spec.replicates,
    )


def cells(spec: SweepSpec, rollout_id: np.ndarray) -> dict[str, np.ndarray]:
    """Cell columns (see gaitlab.sweep.backends.CELL_COLUMNS) of the given rollouts, all valid."""
    rollout_id = np.asarray(rollout_id, dtype=np.int64)
    if rollout_id.size and not (0 <= rollout_id.min() and rollout_id.max() < spec.n_rollouts):
        raise ValueError(
            f"rollout_id: must lie in [0, {spec.n_rollouts}), got "
            f"[{rollout_id.min()}, {rollout_id.max()}]"
        )
    index = dict(zip(ORDER, np.unravel_index(rollout_id, shape(spec))))
    strategy_codes = np.array([int(footstep.STRATEGY_NAMES[s]) for s in spec.strategies])
    columns = {
        name: draw(spec.seed, name, values, rollout_id)
        if isinstance(values, Uniform)
        else np.asarray(values, dtype=np.float64)[index[name]]
        for name, values in spec.axes.items()
    }
    columns.update(
        rollout_id=rollout_id,
        strategy=strategy_codes[index["strategy"]],
        replicate=index["replicate"],
        valid=np.ones(rollout_id.shape, bool),
    )
    return {name: columns[name].astype(dtype) for name, dtype in CELL_COLUMNS.items()}


def pad(columns: dict[str, np.ndarray], batch_size: int) -> dict[str, np.ndarray]:
    """Columns padded to batch_size rows by repeating the last row, marked valid = False."""
    n = len(columns["rollout_id"])
    if not 1 <= n <= batch_size:
        raise ValueError(f"batch: needs 1 to batch_size = {batch_size} rows, got {n}")
    take = np.minimum(np.arange(batch_size), n - 1)
    padded = {name: values[take] for name, values in columns.items()}
    padded["valid"] = np.arange(batch_size) < n
    return padded


def rollout_key(seed, rollout_id) -> jax.Array:
    """The PRNG key of one rollout: fold_in(PRNGKey(seed), rollout_id).

    For a batch: jax.vmap(rollout_key, in_axes=(None, 0))(seed, rollout_ids).
    """
    return jax.random.fold_in(jax.random.PRNGKey(seed), rollout_id)


def layout_seeds(seed: int, rollout_id) -> np.ndarray:
    """Host integer seeds for per-rollout random layouts and initial states, from each key
    (computed on the CPU device: the keys' bits are the same on every device, and a sweep's
    accelerator stays free for its rollouts)."""
    with jax.default_device(jax.local_devices(backend="cpu")[0]):
        keys = jax.vmap(rollout_key, in_axes=(None, 0))(seed, jnp.asarray(rollout_id))
        return np.asarray(
            jax.vmap(
                lambda k: jax.random.randint(jax.random.fold_in(k, LAYOUT_FOLD), (), 0, 2**31 - 1)
            )(keys)
        )


def draw(seed: int, axis: str, dist: Uniform, rollout_id) -> np.ndarray:
    """(B,) float64 values of a drawn axis for the given rollouts (host side).

    Rollout r's value comes from 32 random bits of fold_in(rollout_key(seed, r),
    DRAW_FOLDS[axis]) alone: u = (bits + 1/2) / 2^32 in (0, 1), low + (high - low) u rounded
    to DRAW_DIGITS significant digits and kept within [low, high]. So it does not depend on
    the batch, chunk or device the rollout runs in, and each axis draws independently.
    """
    rollout_id = np.asarray(rollout_id, dtype=np.int64)
    if rollout_id.size == 0:
        return np.zeros(0, np.float64)
    with jax.default_device(jax.local_devices(backend="cpu")[0]):  # as layout_seeds
        keys = jax.vmap(rollout_key, in_axes=(None, 0))(seed, jnp.asarray(rollout_id))
        bits = np.asarray(
            jax.vmap(
                lambda k: jax.random.bits(jax.random.fold_in(k, DRAW_FOLDS[axis]), (), jnp.uint32)
            )(keys)
        )
    u = (bits.astype(np.float64) + 0.5) / 2.0**32
    values = dist.low + (dist.high - dist.low) * u
    rounded = np.array([float(f"{v:.{DRAW_DIGITS}g}") for v in values.tolist()])
    return np.clip(rounded, dist.low, dist.high)


def row_layouts(terrain_config: dict, gap_widths_m, seeds, *, k_stones: int) -> list:
    """One layout per row; rows with the same layout share one object (host side).

    Only the random "field" kind depends on the row's seed; the others on the gap width alone.
    """
    cache, out = {}, []
    seeded = terrain_config.get("kind") == "field"
    for gap, seed in zip(gap_widths_m, seeds):
        key = (float(gap), int(seed) if seeded else 0)
        if key not in cache:
            cache[key] = terrain.from_config(
                {**terrain_config, "gap_width_m": key[0]}, k_stones=k_stones, seed=key[1]
            )
        out.append(cache[key])
    return out
