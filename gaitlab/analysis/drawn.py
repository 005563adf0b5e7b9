"""Success against a sweep's drawn push axes (spec.drawn), in bins, from its rollouts table.

Into RUN/figures/, for each drawn axis <axis>:
    success-vs-<axis>.png, .csv   per strategy, the success rate of the rollouts in equal-width
                                  bins of the axis's range [low, high], with k/n and the Wilson
                                  95 % interval; one panel over every rollout and, where the
                                  grid has several push forces, one per force (gap widths and
                                  the other drawn axes pooled)
and for a drawn push_onset_s also
    success-vs-onset-phase.png, .csv   the same against the onset's phase in the gait cycle.

Phase convention (`onset_phase`): the nominal gait of the backend (`gait_timing`) takes
initial_shift_s of double support before the first lift-off, then steps of single_support_s +
double_support_s each (gaitlab.humanoid.gait.GaitParams). Phase 0 is the nominal lift-off of a
swing foot; phase = ((onset - initial_shift_s) mod cycle) / cycle lies in [0, 1), single support
in [0, single_support_s / cycle), then the double support before the next lift-off. An onset
before the first lift-off (during the initial weight shift) has no phase and is left out (the
figure's title counts them). The times are the nominal gait's: nothing moves them before the
push, whose onset it is.
"""

import math
import pathlib

import numpy as np
from matplotlib.figure import Figure

from gaitlab.sweep import backends, stats, store
from gaitlab.sweep.spec import SweepSpec, Uniform

FORCE = "push_force_n"
ONSET = "push_onset_s"
PHASE = "onset_phase"
LABELS = {
    "push_force_n": "push force [N]",
    "push_direction_deg": "push direction [deg]",
    "push_onset_s": "push onset [s]",
    "push_duration_s": "push duration [s]",
    PHASE: "onset phase in the step cycle (0 = lift-off)",
}
MIN_PER_BIN = 30  # rollouts of a strategy per bin, on average, before adding a bin
MIN_BINS, MAX_BINS = 2, 12
MAX_LABELLED = 30  # bins x strategies up to which each point is labelled k/n
DPI = 120


def gait_timing(spec: SweepSpec) -> tuple[float, float, float] | None:
    """(initial_shift_s, single_support_s, double_support_s) of the spec's backend's nominal
    gait (its optional `gait_timing`), or None where the backend does not tell."""
    module = backends.load(spec.sim)
    timing = getattr(module, "gait_timing", None)
    return None if timing is None else tuple(float(t) for t in timing(spec))


def onset_phase(
    onset_s, initial_shift_s: float, single_support_s: float, double_support_s: float
) -> np.ndarray:
    """Phase in [0, 1) of push onsets (...,) [s] in the nominal step cycle (module docstring);
    NaN for an onset before the first lift-off."""
    cycle = single_support_s + double_support_s
    if not cycle > 0:
        raise ValueError(f"single_support_s + double_support_s: must be > 0, got {cycle}")
    since = np.asarray(onset_s, np.float64) - initial_shift_s
    with np.errstate(invalid="ignore"):
        return np.where(since >= 0, np.mod(since, cycle) / cycle, np.nan)


def n_bins(n_per_strategy: int) -> int:
    """Bins for n rollouts of a strategy: about MIN_PER_BIN a bin, MIN_BINS to MAX_BINS."""
    return int(np.clip(n_per_strategy // MIN_PER_BIN, MIN_BINS, MAX_BINS))


def binned(values, success, strategy, strategies, edges) -> dict[str, np.ndarray]:
    """Success per strategy and bin: a table of strategy, bin_low, bin_high, n, k,
    success_rate (NaN for an empty bin), success_ci_low, success_ci_high (Wilson 95 %).

    values, success, strategy (R,): the rollouts; values outside [edges[0], edges[-1]] and
    NaN values are left out; a value on an inner edge goes to the bin above it, the top edge
    to the last bin. edges (nb + 1,) increasing.
    """
    values = np.asarray(values, np.float64)
    edges = np.asarray(edges, np.float64)
    nb = len(edges) - 1
    inside = np.isfinite(values) & (values >= edges[0]) & (values <= edges[-1])
    bin_of = np.clip(np.searchsorted(edges, values, side="right") - 1, 0, nb - 1)
    rows = {name: [] for name in ("strategy", "bin_low", "bin_high", "n", "k")}
    for s in strategies:
        mine = inside & (np.asarray(strategy) == s)
        n = np.bincount(bin_of[mine], minlength=nb)
        k = np.bincount(bin_of[mine], weights=np.asarray(success, bool)[mine], minlength=nb)
        rows["strategy"] += [s] * nb
        rows["bin_low"] += edges[:-1].tolist()
        rows["bin_high"] += edges[1:].tolist()
        rows["n"] += n.tolist()
        rows["k"] += k.astype(np.int64).tolist()
    table = {name: np.asarray(v) for name, v in rows.items()}
    n, k = table["n"].astype(np.int64), table["k"].astype(np.int64)
    low, high = stats.wilson_interval(k, n)
    with np.errstate(invalid="ignore", divide="ignore"):
        table["success_rate"] = np.where(n > 0, k / np.maximum(n, 1), np.nan)
    table["success_ci_low"], table["success_ci_high"] = low, high
    table["n"], table["k"] = n, k
    return table


def plot(spec: SweepSpec, rollouts, out_dir, timing=None) -> list[pathlib.Path]:
    """Write the figures and tables of the module docstring for every drawn axis of spec;
    timing: `gait_timing(spec)` (None: no phase figure). Returns the paths written."""
    out_dir = pathlib.Path(out_dir)
    written = []
    for axis, dist in spec.drawn.items():
        written += _figure(
            spec,
            rollouts,
            out_dir,
            axis,
            rollouts[axis],
            (dist.low, dist.high),
            f"success-vs-{axis}",
            LABELS[axis],
            "",
        )
        if axis == ONSET and timing is not None:
            phase = onset_phase(rollouts[axis], *timing)
            early = int(np.sum(np.isnan(phase)))
            note = f"; {early} onsets before the first lift-off left out" if early else ""
            written += _figure(
                spec,
                rollouts,
                out_dir,
                PHASE,
                phase,
                (0.0, 1.0),
                "success-vs-onset-phase",
                LABELS[PHASE],
                f"; step cycle {timing[1]:g} s single + {timing[2]:g} s double "
                f"support, first lift-off at {timing[0]:g} s{note}",
            )
    return written


def _panels(spec: SweepSpec, rollouts) -> list[tuple[str, np.ndarray]]:
    """(title, rollout mask) per panel: every rollout, then each grid push force."""
    everything = np.ones(len(rollouts["rollout_id"]), bool)
    forces = spec.push_force_n
    if isinstance(forces, Uniform) or len(forces) < 2:
        return [("every rollout", everything)]
    force = np.asarray(rollouts[FORCE], np.float64)
    return [("every push force", everything)] + [(f"{f:g} N", force == f) for f in forces]


def _figure(spec, rollouts, out_dir, name, values, limits, stem, xlabel, note):
    panels = _panels(spec, rollouts)
    per_strategy = len(rollouts["rollout_id"]) // len(spec.strategies)
    edges = np.linspace(limits[0], limits[1], n_bins(per_strategy) + 1)
    tables = []
    for title, mask in panels:
        table = binned(
            np.asarray(values, np.float64)[mask],
            np.asarray(rollouts["success"], bool)[mask],
            np.asarray(rollouts["strategy"])[mask],
            spec.strategies,
            edges,
        )
        tables.append(
            {
                "panel": np.full(len(table["n"]), title),
                "axis": np.full(len(table["n"]), name),
                **table,
            }
        )
    joined = {key: np.concatenate([t[key] for t in tables]) for key in tables[0]}
    csv_path = out_dir / f"{stem}.csv"
    store.write_csv(csv_path, joined)

    ncols = min(len(panels), 3)
    nrows = math.ceil(len(panels) / ncols)
    fig = Figure(figsize=(5.0 * ncols, 3.4 * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    width = edges[1] - edges[0]
    offsets = (np.arange(len(spec.strategies)) - (len(spec.strategies) - 1) / 2) * (
        0.6 * width / max(len(spec.strategies), 1)
    )
    labelled = (len(edges) - 1) * len(spec.strategies) <= MAX_LABELLED
    for ax, (title, _), table in zip(axes, panels, tables):
        for offset, strategy in zip(offsets, spec.strategies):
            mine = table["strategy"] == strategy
            centre = 0.5 * (table["bin_low"][mine] + table["bin_high"][mine]) + offset
            rate = table["success_rate"][mine]
            err = np.stack(
                [rate - table["success_ci_low"][mine], table["success_ci_high"][mine] - rate]
            )
            ax.errorbar(
                centre,
                rate,
                yerr=err,
                marker="o",
                markersize=3,
                capsize=2,
                linewidth=1,
                label=strategy,
            )
            if labelled:
                for x, y, k, n in zip(centre, rate, table["k"][mine], table["n"][mine]):
                    if n:
                        ax.annotate(
                            f"{k}/{n}",
                            (x, y),
                            fontsize=6,
                            ha="center",
                            xytext=(0, 4),
                            textcoords="offset points",
                        )
        ax.set_xlim(edges[0], edges[-1])
        ax.set_xticks(edges)
        ax.tick_params(axis="x", labelsize=7, rotation=45)
        ax.set_ylim(-0.05, 1.12)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("success rate")
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes[len(panels) :]:
        ax.set_visible(False)
    axes[0].legend(fontsize=7)
    fig.suptitle(
        f"{spec.scenario} ({spec.sim}): success in bins of {xlabel}, Wilson 95 % "
        f"intervals, gap widths pooled{note}",
        fontsize=10,
    )
    png_path = out_dir / f"{stem}.png"
    fig.savefig(png_path, dpi=DPI)
    return [png_path, csv_path]
