"""A sweep's success map in numbers (RUN/summary.md), from its grid table alone.

Per push (direction, onset, duration) of the grid:
- each strategy's successes k/n over all its cells;
- the largest push force each strategy withstands at each gap width: every force of the grid up
  to it recovered in at least THRESHOLD of its rollouts;
- each strategy against `full`: the cells where its Wilson interval lies wholly above or below
  full's, and its mean rate difference;
- where success rises with the push force or the gap width (gaitlab.monotonicity), each dip
  once; every flagged pair of cells goes to RUN/figures/monotonicity.csv.
"""

import pathlib

import numpy as np

from gaitlab.analysis import monotonicity
from gaitlab.analysis.sweep_figures import aligned_to_strategy, disjoint, push_groups
from gaitlab.sweep import store
from gaitlab.sweep.spec import SweepSpec

THRESHOLD = 0.9
FILE = "summary.md"


def withstood_force(forces_n, rates, threshold: float = THRESHOLD) -> float:
    """Largest force [N] up to which every rate is >= threshold (NaN if the smallest fails).

    forces_n, rates (F,): one gap width's cells, in any order.
    """
    order = np.argsort(forces_n)
    ok = np.asarray(rates)[order] >= threshold
    n_ok = len(ok) if ok.all() else int(np.argmin(ok))
    return float(np.asarray(forces_n)[order][n_ok - 1]) if n_ok else float("nan")


def summarize(spec: SweepSpec, cells) -> str:
    """The markdown summary of a grid table (store.GRID_FILE's columns)."""
    lines = [f"# {spec.scenario} ({spec.sim}): {int(np.sum(cells['n']))} rollouts", ""]
    for _, title, rows in push_groups(cells):
        lines += [
            "## " + title.lstrip("; ").capitalize(),
            "",
            "| strategy | successes | rate |",
            "|---|---|---|",
        ]
        for s in spec.strategies:
            mine = rows & (cells["strategy"] == s)
            k, n = int(np.sum(cells["k"][mine])), int(np.sum(cells["n"][mine]))
            lines.append(f"| {s} | {k}/{n} | {k / max(n, 1):.2f} |")
        if spec.drawn.get("push_force_n"):
            lines += [
                "",
                f"The push force is drawn per rollout "
                f"({spec.drawn['push_force_n'].text} N): no largest force withstood "
                f"(figures/success-vs-push_force_n.png bins it).",
            ]
            gaps = []
        else:
            lines += [
                "",
                f"Largest push force [N] with every force up to it recovered in at "
                f"least {THRESHOLD:.0%} of the rollouts (- : not even the smallest):",
                "",
                "| gap [m] | " + " | ".join(spec.strategies) + " |",
                "|---" * (len(spec.strategies) + 1) + "|",
            ]
            gaps = np.unique(cells["gap_width_m"])
        for gap in gaps:
            entries = []
            for s in spec.strategies:
                mine = rows & (cells["strategy"] == s) & (cells["gap_width_m"] == gap)
                f = withstood_force(cells["push_force_n"][mine], cells["success_rate"][mine])
                entries.append("-" if np.isnan(f) else f"{f:g}")
            lines.append(f"| {gap:g} | " + " | ".join(entries) + " |")
        if "full" in spec.strategies and len(spec.strategies) > 1:
            lines += [
                "",
                "Against `full`, cell by cell (Wilson 95 % intervals disjoint):",
                "",
                "| strategy | cells above | cells below | mean difference |",
                "|---|---|---|---|",
            ]
            lines += _against(spec, cells, rows, "full")
        lines += ["", MONOTONICITY_TITLE, ""]
        mine = {name: values[rows] for name, values in cells.items()}
        found = [b for along in monotonicity.AXES for b in monotonicity.bands(mine, along)]
        lines += monotonicity.markdown(found) if found else ["None."]
        lines.append("")
    return "\n".join(lines)


MONOTONICITY_TITLE = (
    "Success rising with the push force or the gap width (a harder cell's "
    "Wilson 95 % interval wholly above an easier one's, every pair of a row "
    "compared; each dip once, every pair in "
    f"`{store.FIGURES_DIR}/{monotonicity.CSV_FILE}`):"
)


def _against(spec: SweepSpec, cells, rows, reference: str) -> list[str]:
    """Table rows: per strategy, its cells above and below `reference` (disjoint intervals)."""
    ref = aligned_to_strategy(cells, rows, reference)
    out = []
    for s in spec.strategies:
        if s == reference:
            continue
        mine = rows & (cells["strategy"] == s)
        other = ref[mine]
        a = {k: v[mine] for k, v in cells.items()}
        b = {k: v[other] for k, v in cells.items()}
        apart = disjoint(a, b)
        above = int(np.sum(apart & (a["success_rate"] > b["success_rate"])))
        below = int(np.sum(apart & (a["success_rate"] < b["success_rate"])))
        diff = float(np.mean(a["success_rate"] - b["success_rate"]))
        out.append(f"| {s} | {above} | {below} | {diff:+.3f} |")
    return out


def write(run_dir) -> pathlib.Path:
    """Write RUN/summary.md from RUN's spec and grid table, and the flagged pairs of cells of
    gaitlab.analysis.monotonicity to RUN/figures/monotonicity.csv; returns summary.md's path."""
    run_dir = pathlib.Path(run_dir)
    spec = store.read_spec(run_dir)
    cells = store.read_grid(run_dir, spec)
    text = summarize(spec, cells)
    path = run_dir / FILE
    store.write_text(path, text)
    figures = run_dir / store.FIGURES_DIR
    figures.mkdir(exist_ok=True)
    store.write_csv(figures / monotonicity.CSV_FILE, monotonicity.all_pairs(cells))
    return path
