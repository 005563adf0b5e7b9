"""Walking across a random stepping-stone field (terrain.stone_field, Figs. 9, 11) on a nominal
footstep plan built from the field's steppable regions: `walk_plan`.

The plan follows `push.path_step_plan` row by row: the first (right) step goes front_margin_m
inside the front edge of the start platform's region, then on each row the left foot lands
back_margin_m inside the row's regions' back edge and the right foot front_margin_m inside
their front edge; a closing step (gait.is_last_step) brings the feet together on the last row.
The plan sets step lengths along x only: the feet keep the gait's lateral spacing, and the
footstep decision (Sec. V) moves each landing from the measured capture point onto a region.
Every field of one [terrain] table gives a plan of the same size, 1 + 2 n_rows steps, so a
batch of layouts shares one command shape.
"""

import numpy as np

from gaitlab import terrain
from gaitlab.humanoid import robot
from gaitlab.scenarios.push import PATH_BACK_MARGIN_M, PATH_FRONT_MARGIN_M
from gaitlab.terrain import regions


def plan_steps(n_rows: int) -> int:
    """Step lengths in the plan of a field of n_rows rows (the closing step not counted)."""
    return 1 + 2 * n_rows


def walk_plan(
    layout: terrain.Layout,
    region_vertices_m,
    region_count,
    *,
    n_rows: int,
    stones_per_row: int,
    back_margin_m: float = PATH_BACK_MARGIN_M,
    front_margin_m: float = PATH_FRONT_MARGIN_M,
    start_sole_x_m: float = float(robot.SOLE_CENTER_M[0]),
) -> tuple[np.ndarray, float]:
    """(step lengths (plan_steps(n_rows),) [m], goal x [m]) of a walk across one field.

    layout: a stone_field layout (slot 0 the start platform, then n_rows rows of stones_per_row
    stones, in order along x). region_vertices_m (M, N, 2), region_count (M,): its steppable
    regions (regions.region_set or the region builder; sole centres inside keep the sole on
    the stone). A region belongs to the row (or the platform) whose footholds' x range holds
    its centroid; a row's span is the x range of its regions, or, where none was built, its
    footholds' range less the sole and the shrink margin at both ends. A span shorter than
    both margins takes both footsteps at its middle. goal x: the back edge (smallest x) of the
    last row's footholds, which both soles must pass for the walk to count as arrived.
    start_sole_x_m: sole centre x of both feet at the start (ankles at x = 0).
    """
    footholds = terrain.footholds_m(layout)
    slots = [[0]] + [
        list(range(1 + r * stones_per_row, 1 + (r + 1) * stones_per_row)) for r in range(n_rows)
    ]
    extents = [
        (float(footholds[s][..., 0].min()), float(footholds[s][..., 0].max())) for s in slots
    ]
    vertices, count = np.asarray(region_vertices_m), np.asarray(region_count)
    spans = [[] for _ in slots]
    for v, c in zip(vertices, count):
        if c == 0:
            continue
        x = v[:c, 0]
        centroid = float(x.mean())
        for row, (lo, hi) in enumerate(extents):
            if lo <= centroid <= hi:
                spans[row].append((float(x.min()), float(x.max())))
                break
    inset = float(robot.SOLE_HALF_M[0]) + regions.SHRINK_MARGIN_M  # sole centre to stone edge
    row_spans = []
    for (lo, hi), found in zip(extents, spans):
        if found:
            row_spans.append((min(a for a, _ in found), max(b for _, b in found)))
        else:  # no region built: the footholds less the sole and the shrink
            a, b = lo + inset, hi - inset
            row_spans.append((a, b) if a <= b else ((lo + hi) / 2,) * 2)
    targets = [row_spans[0][1] - front_margin_m]
    for lo, hi in row_spans[1:]:
        if hi - lo < back_margin_m + front_margin_m:
            targets += [(lo + hi) / 2] * 2
        else:
            targets += [lo + back_margin_m, hi - front_margin_m]
    xs = np.array([start_sole_x_m, *targets])
    return np.round(np.diff(xs), 6), extents[-1][0]
