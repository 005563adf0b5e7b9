"""Figures of a sweep's results folder, rebuilt from its files alone (`gaitlab plot RUN`).

Into RUN/figures/:
    success[-<push>].png      success rate per strategy over push force x gap width; each cell
                              shows k/n and the Wilson 95% interval
    vs-full[-<push>].png      each strategy's rate minus that of `full`; * where the intervals
                              do not overlap
    capture.png               capture statistics against push force, per strategy, and
                              the realized share of the commanded angular impulse
    landings.png              first landing points over the footholds, coloured by outcome
    success-vs-<axis>.png     for a spec with drawn push axes (spec.drawn): success against
                              each drawn axis in bins, and against the push onset's phase in
                              the gait cycle (gaitlab.analysis.drawn)
`plot_compare(A, B)` writes A/figures/compare-<B>[-<push>].png and compare-<B>.csv: the
cell-by-cell difference of two runs over the cells they share (e.g. the lipm and mjx backends
over one grid, or a run over a sub-grid of another's).
<push> names the push direction, onset and duration when a sweep has several of them (a drawn
one, the same text in every cell, is left out of the name). A drawn push force is one row of
the maps, labelled by its distribution.
"""

import dataclasses
import math
import pathlib

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Polygon as PolygonPatch

from gaitlab import terrain
from gaitlab.analysis import drawn
from gaitlab.errors import GaitlabError
from gaitlab.sim import outcomes
from gaitlab.sweep import stats, store
from gaitlab.sweep.engine import GRID_KEYS, stat_columns
from gaitlab.sweep.spec import VALIDATION_POOL, SweepSpec, Uniform

PUSH_KEYS = ("push_direction_deg", "push_onset_s", "push_duration_s")
BOOKKEEPING = ("env_steps",)  # result columns that are not capture statistics
# The COG torque's angular impulse (sim/mjx/rollout.results): averaged over every rollout that
# commanded one, recovered or not (what the body delivers does not depend on the outcome).
IMPULSE_COLUMNS = (
    "commanded_angular_impulse_nms",
    "realized_angular_impulse_nms",
    "angular_impulse_ratio",
    "drive_angular_impulse_nms",
    "drive_impulse_ratio",
    "commanded_angular_impulse_x_nms",
    "commanded_angular_impulse_y_nms",
    "drive_angular_impulse_x_nms",
    "drive_angular_impulse_y_nms",
)
OUTCOME_COLORS = {
    outcomes.SUCCESS: "tab:green",
    outcomes.FELL_INTO_GAP: "tab:red",
    outcomes.TIPPED: "tab:orange",
    outcomes.NON_FOOT_CONTACT: "tab:purple",
    outcomes.NAN: "tab:gray",
}
LANDING_GAPS = 3  # gap widths shown in landings.png (smallest, middle, largest)
DPI = 120


def plot_run(run_dir) -> list[pathlib.Path]:
    """Write every figure of a finished sweep; returns their paths."""
    run_dir = pathlib.Path(run_dir)
    spec, cells, rollouts = store.read_tables(run_dir)
    out_dir = _figures_dir(run_dir)
    written = []
    for suffix, title, rows in push_groups(cells):
        written.append(_success_maps(spec, cells, rows, out_dir / f"success{suffix}.png", title))
        if "full" in spec.strategies and len(spec.strategies) > 1:
            written.append(
                _difference_maps(spec, cells, rows, out_dir / f"vs-full{suffix}.png", title)
            )
    written.append(_capture_statistics(spec, rollouts, out_dir / "capture.png"))
    if {"first_landing_x_m", "first_landing_y_m"} <= set(rollouts):
        written.append(_landings(spec, rollouts, out_dir / "landings.png"))
    if spec.drawn:
        written += drawn.plot(spec, rollouts, out_dir, drawn.gait_timing(spec))
    return written


def plot_compare(run_a, run_b) -> list[pathlib.Path]:
    """Cell-by-cell difference of run A minus run B over the cells both hold (panels over the
    shared forces, gaps and strategies); GaitlabError if they share none."""
    run_a, run_b = pathlib.Path(run_a), pathlib.Path(run_b)
    spec_a, spec_b = store.read_spec(run_a), store.read_spec(run_b)
    a, b = _shared_cells(
        store.read_grid(run_a, spec_a), store.read_grid(run_b, spec_b), run_a, run_b
    )
    table = {name: a[name] for name in GRID_KEYS}
    for label, side in (("a", a), ("b", b)):
        for name in ("n", "k", "success_rate", "success_ci_low", "success_ci_high"):
            table[f"{name}_{label}"] = side[name]
    table["difference"] = a["success_rate"] - b["success_rate"]
    table["intervals_disjoint"] = disjoint(a, b)
    out_dir = _figures_dir(run_a)
    csv_path = out_dir / f"compare-{run_b.name}.csv"
    store.write_csv(csv_path, table)
    written = [csv_path]
    shared = dataclasses.replace(
        spec_a,
        strategies=tuple(s for s in spec_a.strategies if s in set(a["strategy"])),
        push_force_n=(
            spec_a.push_force_n
            if isinstance(spec_a.push_force_n, Uniform)
            else tuple(np.unique(a["push_force_n"]))
        ),
        gap_width_m=tuple(np.unique(a["gap_width_m"])),
    )
    label = f"{run_a.name} ({spec_a.sim}) - {run_b.name} ({spec_b.sim})"
    for suffix, title, rows in push_groups(a):
        fig, axes = _panels(shared, len(shared.strategies))
        for ax, strategy in zip(axes, shared.strategies):
            mine = rows & (a["strategy"] == strategy)
            image = _difference_panel(
                ax, shared, a, mine, table["difference"], table["intervals_disjoint"]
            )
            ax.set_title(strategy)
        fig.colorbar(image, ax=axes, label="success rate difference", shrink=0.8)
        fig.suptitle(f"{label}{title}; * intervals disjoint")
        written.append(_save(fig, out_dir / f"compare-{run_b.name}{suffix}.png"))
    return written


def _success_maps(spec: SweepSpec, cells, rows, path, title) -> pathlib.Path:
    fig, axes = _panels(spec, len(spec.strategies))
    for ax, strategy in zip(axes, spec.strategies):
        mine = rows & (cells["strategy"] == strategy)
        text = [
            f"{k}/{n}\n{100 * lo:.0f}-{100 * hi:.0f}%"
            for k, n, lo, hi in zip(
                cells["k"][mine],
                cells["n"][mine],
                cells["success_ci_low"][mine],
                cells["success_ci_high"][mine],
            )
        ]
        image = _heatmap(
            ax,
            spec,
            cells,
            mine,
            cells["success_rate"][mine],
            text,
            cmap="RdYlGn",
            limits=(0.0, 1.0),
        )
        ax.set_title(strategy)
    fig.colorbar(image, ax=axes, label="success rate", shrink=0.8)
    fig.suptitle(
        _wrap(f"{spec.scenario} ({spec.sim}): success rate, k/n and Wilson 95% interval{title}")
    )
    return _save(fig, path)


def _difference_maps(spec: SweepSpec, cells, rows, path, title) -> pathlib.Path:
    others = [s for s in spec.strategies if s != "full"]
    full = {
        name: values[aligned_to_strategy(cells, rows, "full")] for name, values in cells.items()
    }
    difference = cells["success_rate"] - full["success_rate"]
    apart = disjoint(cells, full)
    fig, axes = _panels(spec, len(others))
    for ax, strategy in zip(axes, others):
        mine = rows & (cells["strategy"] == strategy)
        image = _difference_panel(ax, spec, cells, mine, difference, apart)
        ax.set_title(f"{strategy} - full")
    fig.colorbar(image, ax=axes, label="success rate difference", shrink=0.8)
    fig.suptitle(
        _wrap(
            f"{spec.scenario} ({spec.sim}): success rate against full; * Wilson 95% "
            f"intervals disjoint{title}"
        )
    )
    return _save(fig, path)


def _difference_panel(ax, spec, cells, mine, difference, disjoint):
    text = [f"{d:+.2f}{'*' if s else ''}" for d, s in zip(difference[mine], disjoint[mine])]
    return _heatmap(ax, spec, cells, mine, difference[mine], text, cmap="RdBu", limits=(-1.0, 1.0))


def _heatmap(ax, spec: SweepSpec, cells, mine, values, text, *, cmap, limits):
    """Cells of `mine` drawn at their (gap width, push force) place, annotated with text."""
    gaps, forces = np.asarray(spec.gap_width_m), _map_rows(spec)
    gi = np.searchsorted(gaps, cells["gap_width_m"][mine])
    fi = np.searchsorted(forces, cells["push_force_n"][mine])
    image_values = np.full((len(forces), len(gaps)), np.nan)
    image_values[fi, gi] = values
    image = ax.imshow(
        image_values,
        origin="lower",
        aspect="auto",
        cmap=cmap,
        vmin=limits[0],
        vmax=limits[1],
        interpolation="nearest",
    )
    size = float(np.clip(70.0 / max(len(gaps), len(forces)), 4.5, 8.0))
    rgb = image.cmap(image.norm(values))[:, :3]
    dark = rgb @ np.array([0.299, 0.587, 0.114]) < 0.45
    for x, y, label, on_dark in zip(gi, fi, text, dark):
        ax.text(
            x,
            y,
            label,
            ha="center",
            va="center",
            fontsize=size,
            color="white" if on_dark else "black",
        )
    ax.set_xticks(range(len(gaps)), [f"{g:g}" for g in gaps], rotation=90)
    ax.set_yticks(range(len(forces)), [_text(f) for f in forces])
    ax.set_xlabel("gap width [m]")
    ax.set_ylabel("push force [N]")
    return image


def _map_rows(spec: SweepSpec) -> np.ndarray:
    """The push forces of the maps' rows: the grid's, or a drawn force's text (one row)."""
    forces = spec.push_force_n
    return np.array([forces.text]) if isinstance(forces, Uniform) else np.asarray(forces)


def _wrap(title: str, width: int = 90) -> str:
    """A long title broken before its push ("; push ..."), which drawn axes lengthen."""
    return title.replace("; push", "\npush", 1) if len(title) > width else title


def _text(value) -> str:
    """A cell's axis value as a label: a number in its shortest form, a drawn axis's text."""
    return value if isinstance(value, str) else f"{value:g}"


def _force_groups(spec: SweepSpec, rollouts) -> np.ndarray:
    """Each rollout's push force, or for a drawn force the centre of its bin (drawn.n_bins
    equal bins of the distribution), so that capture statistics average over a bin."""
    force = np.asarray(rollouts["push_force_n"], np.float64)
    dist = spec.push_force_n
    if not isinstance(dist, Uniform):
        return force
    edges = np.linspace(dist.low, dist.high, drawn.n_bins(len(force) // len(spec.strategies)) + 1)
    index = np.clip(np.searchsorted(edges, force, side="right") - 1, 0, len(edges) - 2)
    return 0.5 * (edges[index] + edges[index + 1])


def _capture_statistics(spec: SweepSpec, rollouts, path) -> pathlib.Path:
    columns = [
        c
        for c in stat_columns(rollouts)
        if c not in BOOKKEEPING
        and not c.startswith("case_counts_")
        and c not in ("first_landing_x_m", "first_landing_y_m")
    ]
    case_columns = [c for c in rollouts if c.startswith("case_counts_")]
    n_panels = len(columns) + bool(case_columns)
    ncols = min(n_panels, 3)
    nrows = math.ceil(n_panels / ncols)
    fig = Figure(figsize=(4.5 * ncols, 3.4 * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    success = rollouts["success"]
    force = _force_groups(spec, rollouts)
    for ax, name in zip(axes, columns):
        # Failure times describe failed rollouts, the angular impulses all that commanded a
        # torque, the other statistics the recovered ones.
        subset = (
            ~success
            if name == "failure_time_s"
            else np.ones_like(success)
            if name in IMPULSE_COLUMNS
            else success
        )
        values = np.where(subset, rollouts[name].astype(np.float64), np.nan)
        groups = {"strategy": rollouts["strategy"], "push_force_n": force}
        keys, inverse = stats.group_index(groups, ("strategy", "push_force_n"))
        means = stats.nan_mean(values, inverse, len(keys["strategy"]))
        for strategy in spec.strategies:
            line = np.flatnonzero(keys["strategy"] == strategy)
            line = line[np.argsort(keys["push_force_n"][line], kind="stable")]
            ax.plot(
                keys["push_force_n"][line], means[line], marker="o", markersize=3, label=strategy
            )
        which = (
            "failed"
            if name == "failure_time_s"
            else "all rollouts"
            if name in IMPULSE_COLUMNS
            else "recovered"
        )
        ax.set_title(f"{name} ({which})", fontsize=9)
        ax.set_xlabel("push force [N]")
        if name.endswith("_ratio"):
            ax.axhline(1.0, color="0.5", lw=0.8, ls=":")
            ax.axhline(0.0, color="0.5", lw=0.8)
    if case_columns:
        _case_counts(axes[len(columns)], spec, rollouts, case_columns)
    for ax in axes[n_panels:]:
        ax.set_visible(False)
    axes[0].legend(fontsize=7)
    fig.suptitle(
        f"{spec.scenario} ({spec.sim}): capture statistics, means over gap widths and replicates"
    )
    return _save(fig, path)


def _case_counts(ax, spec: SweepSpec, rollouts, case_columns):
    """Mean count per rollout of each decision case, a stacked bar per strategy."""
    bottom = np.zeros(len(spec.strategies))
    for name in case_columns:
        means = np.array(
            [rollouts[name][rollouts["strategy"] == s].mean() for s in spec.strategies]
        )
        ax.bar(
            range(len(spec.strategies)),
            means,
            bottom=bottom,
            label=name.removeprefix("case_counts_"),
        )
        bottom += means
    ax.set_xticks(range(len(spec.strategies)), spec.strategies, rotation=30, fontsize=7)
    ax.set_title("decision cases per rollout (Fig. 5)", fontsize=9)
    ax.legend(fontsize=7, title="case", title_fontsize=7)


def _landings(spec: SweepSpec, rollouts, path) -> pathlib.Path:
    gaps = np.asarray(spec.gap_width_m)
    shown = gaps[
        np.unique(np.linspace(0, len(gaps) - 1, min(LANDING_GAPS, len(gaps))).round().astype(int))
    ]
    nrows, ncols = len(spec.strategies), len(shown)
    fig = Figure(figsize=(3.6 * ncols, 2.6 * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False)
    x, y = rollouts["first_landing_x_m"], rollouts["first_landing_y_m"]
    landed = np.isfinite(x) & np.isfinite(y)  # NaN: the rollout never landed a step
    for col, gap in enumerate(shown):
        layout = spec.layout(gap, k_stones=VALIDATION_POOL)
        corners = terrain.footholds_m(layout)[np.asarray(layout.active)]
        for row, strategy in enumerate(spec.strategies):
            ax = axes[row, col]
            for stone in corners:
                ax.add_patch(PolygonPatch(stone, facecolor="0.85", edgecolor="0.5"))
            mine = (rollouts["strategy"] == strategy) & (rollouts["gap_width_m"] == gap) & landed
            for code, color in OUTCOME_COLORS.items():
                pick = mine & (rollouts["outcome_code"] == code)
                if pick.any():
                    ax.scatter(
                        x[pick], y[pick], s=4, color=color, alpha=0.6, label=outcomes.NAMES[code]
                    )
            near = mine if mine.any() else landed
            x_near, y_near = (x[near], y[near]) if near.any() else (np.zeros(1), np.zeros(1))
            ax.set_xlim(
                min(-0.3, x_near.min() - 0.1), max(terrain.EDGE_X_M + gap + 0.3, x_near.max() + 0.1)
            )
            ax.set_ylim(min(-0.4, y_near.min() - 0.1), max(0.4, y_near.max() + 0.1))
            ax.set_aspect("equal")
            ax.set_title(f"{strategy}, gap {gap:g} m", fontsize=8)
            if mine.any():
                ax.legend(fontsize=6, markerscale=2, loc="lower right")
    fig.suptitle(
        f"{spec.scenario} ({spec.sim}): first landing points [m] over the nominal footholds"
    )
    return _save(fig, path)


def _figures_dir(run_dir: pathlib.Path) -> pathlib.Path:
    out = run_dir / store.FIGURES_DIR
    out.mkdir(exist_ok=True)
    return out


def push_groups(cells):
    """(file suffix, title suffix, row mask) per combination of push direction, onset, duration.

    A drawn push axis (its distribution's text in every cell) shows in the title and is left out
    of the suffix."""
    keys, inverse = stats.group_index(cells, PUSH_KEYS)
    n = len(keys[PUSH_KEYS[0]])
    for i in range(n):
        d, onset, duration = (_text(keys[k][i]) for k in PUSH_KEYS)
        title = f"; push {d} deg at {onset} s for {duration} s"
        parts = [
            f"{prefix}{_text(keys[k][i])}{unit}"
            for k, prefix, unit in zip(PUSH_KEYS, ("-dir", "-at", "-for"), ("", "s", "s"))
            if not isinstance(keys[k][i], str)
        ]
        yield ("" if n == 1 else "".join(parts)), title, inverse == i


def _panels(spec: SweepSpec, n: int):
    """A figure with n heatmap panels sized for the grid; returns (figure, list of axes)."""
    ncols = min(n, 3)
    nrows = math.ceil(n / ncols)
    width = max(3.5, 0.55 * len(spec.gap_width_m) + 1.2)
    height = max(3.0, 0.4 * len(_map_rows(spec)) + 1.2)
    fig = Figure(figsize=(width * ncols + 1.0, height * nrows + 0.6), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig, list(axes[:n])


def aligned_to_strategy(cells, rows, strategy) -> np.ndarray:
    """For every row of `rows`, the index of the row of `strategy` in the same cell (else 0)."""
    cell_keys = [k for k in GRID_KEYS if k != "strategy"]
    index = {
        tuple(cells[k][i] for k in cell_keys): i
        for i in np.flatnonzero(rows & (cells["strategy"] == strategy))
    }
    out = np.zeros(len(cells["n"]), dtype=np.int64)
    for i in np.flatnonzero(rows):
        out[i] = index[tuple(cells[k][i] for k in cell_keys)]
    return out


def _shared_cells(a, b, run_a, run_b):
    """The rows of grid tables a and b for the cells both hold, in a's order; GaitlabError if
    none."""
    rows_a, rows_b = stats.match_rows(a, b, GRID_KEYS)
    if rows_a.size == 0:
        first = {name: a[name][0] for name in GRID_KEYS}
        raise GaitlabError(
            f"compare: {run_a} and {run_b} share no cell (e.g. {run_a} has "
            f"{first}, which {run_b} lacks)"
        )
    return (
        {name: values[rows_a] for name, values in a.items()},
        {name: values[rows_b] for name, values in b.items()},
    )


def disjoint(a, b) -> np.ndarray:
    """Whether the Wilson intervals of two aligned grid tables do not overlap, per cell."""
    return (a["success_ci_high"] < b["success_ci_low"]) | (
        b["success_ci_high"] < a["success_ci_low"]
    )


def _save(fig: Figure, path: pathlib.Path) -> pathlib.Path:
    fig.savefig(path, dpi=DPI)
    return path
