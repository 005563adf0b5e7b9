"""Stone pool and region-set sizes that every layout of a [terrain] table fits (host side).

A sweep fixes, before it starts, the stone pool K of the MJX scene and the region set size
(M regions of N vertices) of both backends; a layout that needs more fails mid-run. `budget`
derives sizes from the terrain parameters:

* K: the generator's stone count, the same for every seed (a start platform and the stones).
* M, N for ditch, path and merged (one layout per gap width): the region sets of the spec's
  gap widths, built by the reference pipeline (`regions.convex_pieces`); exact.
* M, N for a random field: a separated stone (its foothold dilated by the closing distance
  meets no other's) gives at most one region of 4 vertices (`gaitlab.region_builder`), so a
  field in which no two stones can come that close needs M = K, N = 4 (proven). Where the
  generator's ranges let stones come closer, the closing joins them and the partition may
  give more pieces: M = K + the number of stone pairs that can come that close, N = 8. That
  bound is checked on random layouts (tests/test_terrain_budget.py), not proven.

`check` compares a spec's sizes with the budget and names the parameter that does not fit.
"""

import dataclasses
import functools
import inspect
import math

from gaitlab import terrain
from gaitlab.core import paper
from gaitlab.errors import GaitlabError
from gaitlab.terrain import regions

SEPARATED_N_MAX = 4  # vertices of a separated stone's region
MERGED_N_MAX = 8  # region vertices allowed where a field's stones can merge
CONTACT_SLACK_M = 1e-6  # added to the contact distance, beyond the region builder's tolerance


@dataclasses.dataclass(frozen=True)
class Budget:
    """Sizes that fit every layout of a terrain table at the given gap widths.

    k_stones: stones per layout. m_max: regions per region set. n_max: vertices per region.
    proven: False where m_max, n_max rest on the checked (not proven) bound for merging
    stones. reason: how m_max was found, for messages.
    """

    k_stones: int
    m_max: int
    n_max: int
    proven: bool
    reason: str


def _arguments(config) -> tuple[str, dict]:
    """(kind, the generator's keyword arguments with its defaults filled in)."""
    config = dict(config)
    kind = config.pop("kind", None)
    if kind not in terrain.GENERATORS:
        raise GaitlabError(f"kind: must be one of {sorted(terrain.GENERATORS)}, got {kind!r}")
    params = inspect.signature(terrain.GENERATORS[kind]).parameters
    defaults = {
        name: p.default for name, p in params.items() if p.default is not inspect.Parameter.empty
    }
    return kind, {**defaults, **config}


def stone_count(config) -> int:
    """Stones of every layout of a [terrain] table (`terrain.from_config`'s keys): the same for
    every seed and gap width."""
    kind, a = _arguments(config)
    if kind == "ditch":
        return 2
    if kind == "path":
        return 1 + a["n_stones"]
    if kind == "field":
        return 1 + a["n_rows"] * a["stones_per_row"]
    return 1 + a["n_blocks"]


def stone_count_reason(config) -> tuple[str, str]:
    """(the [terrain] parameter that sets the stone count, how the count is made up)."""
    kind, a = _arguments(config)
    if kind == "ditch":
        return "kind", "near and far ground"
    if kind == "path":
        return "n_stones", f"a start platform and {a['n_stones']} stones"
    if kind == "field":
        return (
            "stones_per_row",
            f"a start platform and {a['n_rows']} rows of {a['stones_per_row']}",
        )
    return "n_blocks", f"a start platform and {a['n_blocks']} blocks"


def mitre_ratio(max_tilt_rad: float) -> float:
    """Largest mitre ratio 1 / sin(theta / 2) of a foothold corner of angle theta, for a box
    top face of roll and pitch within max_tilt_rad (any yaw).

    The top face's edge directions u, v project to u_xy, v_xy with u_xy . v_xy = -u_z v_z,
    which gives |cos theta| <= sin^2 t / sqrt(1 - cos^2 t sin^2 t) at roll = pitch = t.
    """
    s2 = math.sin(max_tilt_rad) ** 2
    cos_theta = s2 / math.sqrt(1.0 - math.cos(max_tilt_rad) ** 2 * s2)
    theta = math.acos(min(cos_theta, 1.0))
    return 1.0 / math.sin(theta / 2.0)


def contact_distance_m(max_tilt_rad: float = 0.0, closing_m: float = regions.CLOSING_M) -> float:
    """Footholds whose bounding boxes are farther apart than this along x or y have disjoint
    mitred dilations by closing_m: each dilated corner moves at most closing_m times the mitre
    ratio."""
    return 2.0 * closing_m * mitre_ratio(max_tilt_rad) + CONTACT_SLACK_M


def field_close_pairs(config, gap_width_m: float) -> int:
    """Upper bound on the stone pairs of a random field (`terrain.stone_field`) whose mitred
    dilations can meet, from the generator's ranges: in a row, stones j apart are at least
    j lateral gaps plus j - 1 stone widths apart in y; rows d apart, d gaps plus d - 1 stone
    lengths in x. A stone's bounding box is at least min(length, width) cos^2(tilt) wide."""
    _, a = _arguments(config)
    reach = contact_distance_m(max(a["max_tilt_rad"], 0.0))
    n, rows = a["stones_per_row"], a["n_rows"]
    size = min(a["length_range_m"][0], a["width_range_m"][0]) * math.cos(a["max_tilt_rad"]) ** 2
    pairs = 0
    for j in range(1, n):
        if j * a["lateral_gap_range_m"][0] + (j - 1) * size <= reach:
            pairs += rows * (n - j)
    for d in range(1, rows + 1):
        if d * gap_width_m + (d - 1) * size <= reach:
            pairs += n + max(0, rows - d) * n * n  # from the platform, between rows
    return pairs


def _frozen(value):
    return tuple(_frozen(v) for v in value) if isinstance(value, (list, tuple)) else value


def budget(config, gap_widths_m) -> Budget:
    """Budget of a [terrain] table (`terrain.from_config`'s keys) at the given gap widths."""
    key = tuple(sorted((k, _frozen(v)) for k, v in dict(config).items()))
    return _budget(key, tuple(float(g) for g in gap_widths_m))


@functools.lru_cache(maxsize=64)
def _budget(key, gap_widths_m) -> Budget:
    config = dict(key)
    kind, a = _arguments(config)
    k = stone_count(config)
    if kind != "field":
        # the sole; imported here, as it loads the robot's model
        m, n = 1, 3
        for gap in gap_widths_m:
            layout = terrain.from_config({**config, "gap_width_m": float(gap)}, k_stones=k)
            pieces = regions.convex_pieces(layout, sole_half_m=paper.SOLE_HALF_M)
            m, n = max(m, len(pieces)), max([n] + [len(p) for p in pieces])
        return Budget(k, m, n, True, f"the layouts of these gap widths have up to {m}")
    pairs = max(field_close_pairs(config, float(gap)) for gap in gap_widths_m)
    if pairs == 0:
        return Budget(
            k, k, SEPARATED_N_MAX, True, f"{k} stones, no two closer than the closing joins"
        )
    return Budget(
        k,
        k + pairs,
        MERGED_N_MAX,
        False,
        f"{k} stones + {pairs} stone pairs that can come closer than "
        f"{contact_distance_m(a['max_tilt_rad']):.3f} m and merge",
    )


def check(
    config, gap_widths_m, *, k_stones=None, m_max=None, n_max=None, prefix: str = "mjx"
) -> Budget | None:
    """The budget after checking the given sizes (None: not set) against it; None where
    neither m_max nor n_max is given (only the stone count is checked then, which is cheap).

    Raises GaitlabError with one line naming the parameter, e.g. "terrain.stones_per_row:
    the layouts have 17 stones (...), more than mjx.stones = 16".
    """
    k = stone_count(config)
    if k_stones is not None and k > k_stones:
        param, how = stone_count_reason(config)
        raise GaitlabError(
            f"terrain.{param}: the layouts have {k} stones ({how}), "
            f"more than {prefix}.stones = {k_stones}"
        )
    if m_max is None and n_max is None:
        return None
    b = budget(config, gap_widths_m)
    if m_max is not None and b.m_max > m_max:
        raise GaitlabError(
            f"{prefix}.regions: the layouts can need {b.m_max} regions "
            f"({b.reason}), more than {prefix}.regions = {m_max}"
        )
    if n_max is not None and b.n_max > n_max:
        raise GaitlabError(
            f"{prefix}.region_vertices: the layouts' regions can have {b.n_max} "
            f"vertices, more than {prefix}.region_vertices = {n_max}"
        )
    return b


def sizes(
    config, gap_widths_m, *, k_stones=None, m_max=None, n_max=None, defaults=(16, 8, 8)
) -> tuple[int, int, int]:
    """(K, M, N) a backend should use: each given size, else the larger of the backend's
    default and the budget (so layouts that fit the defaults keep them)."""
    check(config, gap_widths_m, k_stones=k_stones, m_max=m_max, n_max=n_max)
    b = budget(config, gap_widths_m)
    given = (k_stones, m_max, n_max)
    derived = (b.k_stones, b.m_max, b.n_max)
    return tuple(
        int(g) if g is not None else max(int(d), int(v))
        for g, d, v in zip(given, defaults, derived)
    )
