"""Where a sweep's success map is not monotone: success rising with push force or gap width.

A harder push or a wider gap should not help. Along a row of the grid (one strategy, one gap
width, one push direction, onset and duration) success should not rise with the push force,
and along a column (one strategy, one force and push) not with the gap width. A pair of cells
of a row or column is flagged when the cell with the larger force (or wider gap) has the
higher success rate and the two Wilson 95 % intervals are disjoint.

Every ordered pair i < j of the row is compared, not only neighbours: a rise spread over
several cells (0.30, 0.45, 0.60 of 64: neighbours overlap, the ends do not) and a dip whose
neighbours are noisy are flagged too, at the price of several pairs per dip. `bands` lists
each dip once: a run of neighbouring cells that some harder cell beats, with those cells.
Disjoint 95 % intervals are a strict test for one pair (stricter than p < 0.05), but a map
has thousands of pairs, so an isolated flag may still be chance.

A grid table here is a dict of equally long columns with those of gaitlab.sweep.GRID_KEYS
and the cells' successes k of n (run_folder.GRID_FILE's columns). A drawn push axis (its
distribution's text in every cell, gaitlab.sweep.spec) has one value per row: nothing along it
is flagged.
"""

import dataclasses

import numpy as np

from gaitlab.sweep import stats

FORCE, GAP = "push_force_n", "gap_width_m"
AXES = (FORCE, GAP)
ROW_KEYS = ("strategy", FORCE, GAP, "push_direction_deg", "push_onset_s", "push_duration_s")
UNITS = {FORCE: "N", GAP: "m"}
CSV_FILE = "monotonicity.csv"  # in RUN/figures/


def rising_pairs(cells, along: str, confidence: float = 0.95) -> dict[str, np.ndarray]:
    """Every flagged pair of cells along `along` (FORCE or GAP), as a table.

    cells: a grid table (k, n and the ROW_KEYS columns). A pair (lower, upper) of cells that
    agree on every ROW_KEYS column but `along`, with lower's `along` value below upper's, is
    flagged when upper's success rate is higher and its Wilson interval (at `confidence`)
    lies wholly above lower's. Returns one row per flagged pair, ordered by row then by the
    lower and the upper value: `along`, the ROW_KEYS columns of the lower cell, `upper_value`
    (upper's `along` value), k, n, rate and interval of each (`_lower`, `_upper`).
    """
    if along not in AXES:
        raise ValueError(f"along: expected one of {', '.join(AXES)}, got {along!r}")
    missing = [c for c in ROW_KEYS + ("k", "n") if c not in cells]
    if missing:
        raise ValueError(f"cells: missing columns {', '.join(missing)}")
    k, n = np.asarray(cells["k"], np.int64), np.asarray(cells["n"], np.int64)
    low, high = stats.wilson_interval(k, n, confidence)
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = np.where(n > 0, k / np.maximum(n, 1), np.nan)
    fixed = [c for c in ROW_KEYS if c != along]
    keys, row_of = stats.group_index(cells, fixed)
    values = _numbers(cells[along])
    found = []
    for r in range(len(keys[fixed[0]])):
        members = np.flatnonzero(row_of == r)
        members = members[np.argsort(values[members], kind="stable")]
        for a, i in enumerate(members):
            for j in members[a + 1 :]:
                if values[j] > values[i] and rate[j] > rate[i] and high[i] < low[j]:
                    found.append((i, j))
    lower = np.asarray([i for i, _ in found], np.int64)
    upper = np.asarray([j for _, j in found], np.int64)
    table = {"along": np.full(len(found), along)}
    table.update({c: np.asarray(cells[c])[lower] for c in ROW_KEYS})
    table["upper_value"] = values[upper]
    for name, idx in (("lower", lower), ("upper", upper)):
        table[f"k_{name}"], table[f"n_{name}"] = k[idx], n[idx]
        table[f"rate_{name}"] = rate[idx]
        table[f"ci_low_{name}"], table[f"ci_high_{name}"] = low[idx], high[idx]
    return table


@dataclasses.dataclass(frozen=True)
class Band:
    """One dip along a row: neighbouring cells (`low`) each beaten by a harder cell (`high`).

    along: FORCE or GAP. row: the ROW_KEYS values other than `along` (strategy, the other axis,
    the push). low, high: (value of `along`, k, n) per cell, in increasing value; `high`
    holds every cell that beats some cell of `low` (disjoint intervals, higher rate).
    """

    along: str
    row: dict
    low: tuple
    high: tuple


def bands(cells, along: str, confidence: float = 0.95) -> list[Band]:
    """The flagged pairs of `rising_pairs` grouped into dips, each listed once.

    A dip is a maximal run of cells, neighbours along `along` in the row, each the lower cell
    of a flagged pair. Ordered by row as in `rising_pairs`, then by value.
    """
    pairs = rising_pairs(cells, along, confidence)
    fixed = [c for c in ROW_KEYS if c != along]
    values = _numbers(cells[along])
    out = []
    rows = {}
    for p in range(len(pairs["along"])):
        key = tuple(pairs[c][p].item() for c in fixed)
        rows.setdefault(key, []).append(p)
    for key, members in rows.items():
        in_row = np.ones(len(values), bool)
        for c, v in zip(fixed, key):
            in_row &= np.asarray(cells[c]) == v
        grid_values = np.unique(values[in_row])  # the row's cells, in order
        cell = {}
        for c in np.flatnonzero(in_row):
            cell[float(values[c])] = (float(values[c]), int(cells["k"][c]), int(cells["n"][c]))
        beaten = {}
        for p in members:
            beaten.setdefault(float(pairs[along][p]), set()).add(float(pairs["upper_value"][p]))
        position = {float(v): i for i, v in enumerate(grid_values)}
        run = []
        for v in sorted(beaten):
            if run and position[v] != position[run[-1]] + 1:
                out.append(_band(along, fixed, key, run, beaten, cell))
                run = []
            run.append(v)
        out.append(_band(along, fixed, key, run, beaten, cell))
    return out


def _numbers(column) -> np.ndarray:
    """An axis column as floats; a drawn axis's text column as zeros (one value, no pairs)."""
    column = np.asarray(column)
    if column.dtype.kind in "US":
        return np.zeros(len(column))
    return column.astype(np.float64)


def _text(value) -> str:
    return value if isinstance(value, str) else f"{value:g}"


def _band(along, fixed, key, run, beaten, cell) -> Band:
    high = sorted(set().union(*(beaten[v] for v in run)))
    return Band(
        along=along,
        row=dict(zip(fixed, key)),
        low=tuple(cell[v] for v in run),
        high=tuple(cell[v] for v in high),
    )


def markdown(all_bands: list[Band], show_push: bool = False) -> list[str]:
    """Table rows of the bands: strategy, along, the row's other axis, the low cells and the
    cells above them, each with k/n. show_push adds the push direction, onset and duration."""
    head = "| strategy | rising with | at | cells | beaten by |"
    if show_push:
        head = head[:-1] + " push |"
    lines = [head, "|---" * (head.count("|") - 1) + "|"]
    for b in all_bands:
        other = GAP if b.along == FORCE else FORCE
        low, high = (
            ", ".join(f"{v:g} {UNITS[b.along]} {k}/{n}" for v, k, n in cells)
            for cells in (b.low, b.high)
        )
        line = (
            f"| {b.row['strategy']} | {'force' if b.along == FORCE else 'gap width'} | "
            f"{_text(b.row[other])} {UNITS[other]} | {low} | {high} |"
        )
        if show_push:
            line += (
                f" {_text(b.row['push_direction_deg'])} deg at "
                f"{_text(b.row['push_onset_s'])} s for {_text(b.row['push_duration_s'])} s |"
            )
        lines.append(line)
    return lines


def all_pairs(cells, confidence: float = 0.95) -> dict[str, np.ndarray]:
    """rising_pairs along the force, then along the gap width, in one table."""
    parts = [rising_pairs(cells, along, confidence) for along in AXES]
    return {c: np.concatenate([p[c] for p in parts]) for c in parts[0]}
