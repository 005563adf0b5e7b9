"""Figure of a `gaitlab bench step` JSON: throughput against batch size, stone count, Newton
iterations and contact cap, raw MJX beside the full pipeline, and where the base row's time per
env-step goes (`plot_step(doc, path)`; the CLI writes it next to the JSON)."""

import collections
import pathlib

from matplotlib.figure import Figure

from gaitlab.bench import step as bench_step

AXES = (
    ("batch", "batch size (envs)", True),
    ("stones", "stones per env", False),
    ("solver_iterations", "Newton iterations", False),
    ("contact_cap", "contact cap per geom pair", False),
)
SERIES = (
    ("raw_steps_per_s", "(a) raw mjx.step", "tab:gray", "o--"),
    ("raw_state_only_steps_per_s", "(a0) raw, sensors dropped", "silver", "^:"),
    ("pipeline_steps_per_s", "(c) full rollout step", "tab:blue", "s-"),
)


def _base_row(rows):
    """The row every other row varies one field of: the first at the batch most rows share
    (the stone, iteration and cap rows all run at the base batch)."""
    batch = collections.Counter(r["batch"] for r in rows).most_common(1)[0][0]
    return next(r for r in rows if r["batch"] == batch)


def _base(rows):
    """The base row's configuration."""
    base = _base_row(rows)
    return {k: base.get(k) for k in ("batch", "stones", "solver_iterations", "contact_cap")}


def _order(key, value):
    """Sort key of an axis value: no contact cap (-1) is the largest cap."""
    return float("inf") if key == "contact_cap" and value == -1 else value


def _along(rows, key):
    """Rows equal to the base configuration except in `key`, sorted by it."""
    base = _base(rows)
    same = [r for r in rows if all(r.get(k) == v for k, v in base.items() if k != key)]
    return sorted({r[key]: r for r in same}.values(), key=lambda r: _order(key, r[key]))


def _color(part: str) -> str:
    """A part's colour, the same in every figure."""
    return (
        "tab:gray"
        if part.startswith("raw")
        else "silver"
        if "sensors" in part
        else "tab:orange"
        if part.startswith("controller")
        else "tab:blue"
    )


def _plot_breakdown(ax, row):
    """One stacked bar of the base row's time per env-step, with the (c)/(a) = 0.9 line."""
    left = 0.0
    for name, ns in bench_step.breakdown_ns(row):
        ax.barh(0, ns, height=0.5, left=left, color=_color(name), label=f"{name}: {ns:.0f}")
        left += ns
    ax.axvline(1e9 / row["raw_steps_per_s"] / 0.9, color="k", ls="--", lw=1, label="(c)/(a) = 0.9")
    ax.set_yticks([])
    ax.set_ylim(-0.4, 1.5)  # room for the legend above the bar
    ax.set_xlim(0, 1.35 * left)
    ax.set_xlabel("ns per env-step")
    ax.set_title(f"base row: (c)/(a) {row['pipeline_over_raw']:.2f}", fontsize=8)
    ax.legend(fontsize=6, loc="upper left")


def plot_step(doc: dict, path: pathlib.Path) -> pathlib.Path:
    """One panel per axis that has at least two measurements (throughput in env-steps/s), then
    the base row's time per env-step by part."""
    rows = doc["rows"]
    panels = [(key, label, log) for key, label, log in AXES if len(_along(rows, key)) >= 2]
    fig = Figure(figsize=(4.2 * len(panels) + 5.0, 3.6), layout="constrained")
    base = _base(rows)
    cap = {None: "contact cap not recorded", -1: "no contact cap"}.get(
        base["contact_cap"], f"contact cap {base['contact_cap']}"
    )
    fig.suptitle(
        f"gaitlab bench step on {doc['device']}:\nbase batch {base['batch']}, "
        f"{base['stones']} stones, {base['solver_iterations']} Newton iterations, {cap}",
        fontsize=9,
    )
    grid = fig.add_gridspec(1, len(panels) + 1, width_ratios=[4.2] * len(panels) + [5.0])
    for i, (key, label, log) in enumerate(panels):
        ax = fig.add_subplot(grid[0, i])
        sel = _along(rows, key)
        values = [r[key] for r in sel]
        # Caps are categories (16, none); the other axes are numbers.
        x = list(range(len(sel))) if key == "contact_cap" else values
        for field, name, color, style in SERIES:
            if all(field in r for r in sel):  # rows before (a0) was timed lack it
                ax.plot(x, [r[field] for r in sel], style, color=color, label=name)
        for xi, r in zip(x, sel):
            ax.annotate(
                f"{r['pipeline_over_raw']:.2f}",
                (xi, r["pipeline_steps_per_s"]),
                textcoords="offset points",
                xytext=(0, -12),
                ha="center",
                fontsize=7,
                color="tab:blue",
            )
        if log:
            ax.set_xscale("log", base=2)
        ax.set_xticks(x, ["none" if key == "contact_cap" and v == -1 else str(v) for v in values])
        ax.set_xlabel(label)
        ax.set_ylabel("env-steps/s")
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        if i == 0:
            ax.legend(fontsize=7, title="numbers: (c)/(a)", title_fontsize=7)
    _plot_breakdown(fig.add_subplot(grid[0, -1]), _base_row(rows))
    fig.savefig(path, dpi=120)
    return path
