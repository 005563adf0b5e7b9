"""A layout with its footholds, shrunk regions, convex pieces and the reachable rectangle of a
support foot (`gaitlab terrain`)."""

import tomllib
from pathlib import Path

import jax
import jax.numpy as jnp
import matplotlib
import numpy as np

from gaitlab import terrain
from gaitlab.errors import GaitlabError
from gaitlab.humanoid.robot import NOMINAL_FOOT_SPACING_M, SOLE_CORNERS_M
from gaitlab.sim import limits
from gaitlab.terrain import regions

K_STONES = 24
M_MAX, N_MAX = 24, 8
PIECE_COLORS = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#17becf",
)


def load_layout(
    spec_or_name: str, *, seed: int, k_stones: int = K_STONES, gap_width_m: float | None = None
) -> terrain.Layout:
    """A layout from a generator name (terrain.GENERATORS) or a TOML file's [terrain] table.

    GaitlabError (a ValueError) naming the input for a name that is neither, a file that is not
    TOML or has no [terrain] table, or a gap_width_m beyond gaitlab.sim.limits' bound; the
    terrain generators refuse the rest."""
    if spec_or_name in terrain.GENERATORS:
        config = {"kind": spec_or_name}
    else:
        path = Path(spec_or_name)
        if not path.is_file():
            raise GaitlabError(
                f"SPEC-OR-NAME: {spec_or_name!r} is neither a layout kind "
                f"{sorted(terrain.GENERATORS)} nor a TOML file"
            )
        try:
            with path.open("rb") as f:
                spec = tomllib.load(f)
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
            raise GaitlabError(f"{path}: not a TOML file ({err})") from None
        if not isinstance(spec.get("terrain"), dict):
            raise GaitlabError(f"{path}: has no [terrain] table")
        config = dict(spec["terrain"])
    if gap_width_m is not None:
        if not 0 <= gap_width_m <= limits.MAX_GAP_WIDTH_M:
            raise GaitlabError(
                f"gap_width_m: must be in [0, {limits.MAX_GAP_WIDTH_M:g}] m, got {gap_width_m:g}"
            )
        config["gap_width_m"] = gap_width_m
    return terrain.from_config(config, k_stones=k_stones, seed=seed)


def _fill(ax, xy, **kw):
    ax.fill(*np.asarray(xy).T, **kw)


def draw(
    ax,
    layout: terrain.Layout,
    *,
    support_xy_m=(0.0, -NOMINAL_FOOT_SPACING_M / 2),
    support_yaw_rad=0.0,
    swing_is_left=True,
    margin_m=regions.SHRINK_MARGIN_M,
    closing_m=regions.CLOSING_M,
    reach=regions.ReachableRect(),
):
    """Draw one layout's footholds, shrunk area, convex pieces and reachable regions on ax."""
    corners = terrain.footholds_m(layout)[np.asarray(layout.active)]
    for i, quad in enumerate(corners):
        _fill(
            ax,
            quad,
            facecolor="0.75",
            edgecolor="0.2",
            lw=0.8,
            label="footholds" if i == 0 else None,
        )
    area = regions.steppable_area(layout, margin_m=margin_m, closing_m=closing_m)
    for i, part in enumerate(area.geoms):
        _fill(
            ax,
            part.exterior.coords,
            facecolor="#9ecae1",
            edgecolor="none",
            alpha=0.8,
            label=f"shrunk by {margin_m:.2f} m" if i == 0 else None,
        )
        for hole in part.interiors:
            _fill(ax, hole.coords, facecolor="0.75", edgecolor="none")
    pieces = regions.convex_pieces(layout, margin_m=margin_m, closing_m=closing_m)
    for i, piece in enumerate(pieces):
        closed = np.vstack([piece, piece[:1]])
        ax.plot(
            *closed.T,
            color=PIECE_COLORS[i % len(PIECE_COLORS)],
            lw=1.2,
            label=f"{len(pieces)} convex pieces" if i == 0 else None,
        )
    rs = regions.region_set(
        layout, m_max=max(M_MAX, len(pieces)), n_max=N_MAX, margin_m=margin_m, closing_m=closing_m
    )
    xy = jnp.asarray(support_xy_m, jnp.float32)
    reachable = jax.jit(regions.reachable_regions)(rs, xy, support_yaw_rad, swing_is_left, reach)
    rect = regions.reachable_rect(xy, support_yaw_rad, swing_is_left, reach)
    ax.plot(
        *np.vstack([rect.vertices_m, rect.vertices_m[:1]]).T,
        "k--",
        lw=1.0,
        label="reachable rectangle",
    )
    first = True
    for verts, count in zip(np.asarray(reachable.vertices_m), np.asarray(reachable.count)):
        if count:
            _fill(
                ax,
                verts[:count],
                facecolor="none",
                edgecolor="#d62728",
                hatch="///",
                lw=1.5,
                label="steppable regions" if first else None,
            )
            first = False
    c, s = np.cos(support_yaw_rad), np.sin(support_yaw_rad)
    sole = SOLE_CORNERS_M @ np.array([[c, s], [-s, c]]) + np.asarray(support_xy_m)
    _fill(ax, sole, facecolor="#31a354", edgecolor="k", alpha=0.9, label="support sole")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def render(layout: terrain.Layout, out: Path, *, title: str, **kw) -> None:
    """Write the figure of one layout to out (PNG, PDF, ... by suffix)."""
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 5), layout="constrained")
    draw(ax, layout, **kw)
    ax.set_title(title)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=150)
    plt.close(fig)
