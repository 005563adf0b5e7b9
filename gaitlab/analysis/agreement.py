"""Rollout-by-rollout agreement of two runs of the same rollouts: a speed setting against its
reference (fidelity of a faster setting), one backend against another on one grid.

Two rollouts are the same when their cell, replicate and rollout id match in runs of the same
seed (a rollout's random state is fold_in(seed, rollout_id), `grid.rollout_key`). For those,
`agreement` counts equal outcomes and measures how far failure times and first landings lie
apart; `write` puts it next to `sweep_figures.plot_compare`'s cell table.
"""

import pathlib

import numpy as np

from gaitlab.sweep import stats, store
from gaitlab.sweep.engine import GRID_KEYS

PAIR_KEYS = GRID_KEYS + ("replicate", "rollout_id")


def _spread(values) -> dict:
    values = np.asarray(values, dtype=np.float64)
    if values.size == 0:
        return {"median": float("nan"), "max": float("nan")}
    return {"median": float(np.median(values)), "max": float(np.max(values))}


def agreement(a, b) -> dict:
    """Counts and spreads over the paired rollouts of rollout tables a and b: same outcome,
    same success, |failure time difference| [s] over those failed in both, |first landing
    difference| [m] (x, y) over those landed in both, and each run's penetrating contact-ticks
    and those its caps would drop (over all its rollouts; None for a run without them: the
    pendulum backend has no contacts)."""
    ia, ib = stats.match_rows(a, b, PAIR_KEYS)
    outcome_a, outcome_b = np.asarray(a["outcome"])[ia], np.asarray(b["outcome"])[ib]
    differ = np.nonzero(outcome_a != outcome_b)[0]
    fail_a = np.asarray(a["failure_time_s"], np.float64)[ia]
    fail_b = np.asarray(b["failure_time_s"], np.float64)[ib]
    both_failed = np.isfinite(fail_a) & np.isfinite(fail_b)
    land = [
        np.stack([np.asarray(t[f"first_landing_{c}_m"], np.float64)[i] for c in "xy"], -1)
        for t, i in ((a, ia), (b, ib))
    ]
    both_landed = np.all(np.isfinite(land[0]) & np.isfinite(land[1]), axis=-1)
    return {
        "paired": int(ia.size),
        "same_outcome": int(ia.size - differ.size),
        "same_success": int(np.sum(np.asarray(a["success"])[ia] == np.asarray(b["success"])[ib])),
        "failed_in_both": int(both_failed.sum()),
        "failure_time_difference_s": _spread(np.abs(fail_a - fail_b)[both_failed]),
        "landed_in_both": int(both_landed.sum()),
        "first_landing_difference_m": _spread(
            np.linalg.norm(land[0] - land[1], axis=-1)[both_landed]
        ),
        "differing": [
            {k: a[k][ia[i]].item() for k in PAIR_KEYS}
            | {"outcome_a": str(outcome_a[i]), "outcome_b": str(outcome_b[i])}
            for i in differ
        ],
        **{
            name: [int(np.sum(t[name])) if name in t else None for t in (a, b)]
            for name in ("contact_ticks", "contacts_dropped_at_cap")
        },
    }


def describe(agree: dict, name_a: str, name_b: str) -> str:
    """A few lines of text on an `agreement`."""
    f, d = agree["failure_time_difference_s"], agree["first_landing_difference_m"]
    lines = [
        f"{name_a} against {name_b}: {agree['paired']} rollouts paired (same cell, replicate "
        "and seed)",
        f"same outcome: {agree['same_outcome']} of {agree['paired']}; same success: "
        f"{agree['same_success']} of {agree['paired']}",
        f"failure time |difference| over the {agree['failed_in_both']} failed in both: median "
        f"{f['median']:.3f} s, largest {f['max']:.3f} s",
        f"first landing |difference| over the {agree['landed_in_both']} landed in both: median "
        f"{d['median']:.2e} m, largest {d['max']:.2e} m",
    ]
    for name, ticks, dropped in zip(
        (name_a, name_b), agree["contact_ticks"], agree["contacts_dropped_at_cap"]
    ):
        if ticks is None or dropped is None:
            continue  # a run without contacts (the pendulum's)
        lines.append(
            f"{name}: {ticks} penetrating contact-ticks, {dropped} of them dropped by "
            f"the caps (fraction {dropped / max(ticks, 1):.2e})"
        )
    for row in agree["differing"]:
        cell = ", ".join(f"{k} {v}" for k, v in row.items() if not k.startswith("outcome_"))
        lines.append(f"differs: {cell}: {row['outcome_a']} against {row['outcome_b']}")
    return "\n".join(lines) + "\n"


def write(run_a, run_b) -> tuple[pathlib.Path | None, str]:
    """(A/figures/compare-<B>.txt, its text) with `describe`'s text, or (None, why) where the
    runs' seeds differ or they share no rollout (their cells may still compare)."""
    run_a, run_b = pathlib.Path(run_a), pathlib.Path(run_b)
    seeds = store.read_spec(run_a).seed, store.read_spec(run_b).seed
    if seeds[0] != seeds[1]:
        return None, (
            f"no rollout-by-rollout agreement: {run_a.name} ran seed {seeds[0]}, "
            f"{run_b.name} seed {seeds[1]} (their rollouts are not the same ones)\n"
        )
    a, b = store.read_rollouts(run_a), store.read_rollouts(run_b)
    agree = agreement(a, b)
    if agree["paired"] == 0:
        return None, (
            f"no rollout-by-rollout agreement: {run_a.name} and {run_b.name} share no "
            "rollout (same cell, replicate and rollout id)\n"
        )
    path = run_a / "figures" / f"compare-{run_b.name}.txt"
    path.parent.mkdir(exist_ok=True)
    text = describe(agree, run_a.name, run_b.name)
    path.write_text(text)
    return path, text
