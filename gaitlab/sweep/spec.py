"""Sweep specs: a TOML file validated into an immutable, resolved `SweepSpec`.

A spec names the scenario, the simulator backend, the stepping-stone layout family, the grid axes,
the strategies and the run's size:

    scenario = "ditch-push"          # a name for titles and the default results folder
    sim = "lipm"                     # a backend of gaitlab.sweep.backends.BACKENDS
    strategies = ["none", "full"]    # names of gaitlab.core.footstep.STRATEGY_NAMES
    replicates = 16                  # rollouts per cell (the seed makes them differ)
    episode_s = 4.0
    seed = 0                         # optional, 0
    batch_size = 256                 # optional, 256; rollouts per backend call

    [terrain]                        # gaitlab.terrain.from_config, without gap_width_m
    kind = "ditch"

    [axes]                           # each a list of numbers, strictly increasing,
    push_force_n = [0, 200, 400]     # or a table {start, stop, num} (inclusive linspace)
    gap_width_m = {start = 0.1, stop = 0.5, num = 5}
    push_direction_deg = [0]         # 0 = forward (+x), 90 = to the left (+y)
    push_onset_s = { uniform = [0.5, 1.5] }   # from the start of the episode; drawn (below)
    push_duration_s = [0.1]

    [mjx]                            # optional: the mjx backend's scene and solver
    stones = 16                      # stone pool size K (one compiled model per K)
    max_contact_points = 16          # MJX contact caps, -1 for none (gaitlab.sim.mjx.stones)
    max_geom_pairs = 16
    solver_iterations = 4            # Newton iterations and line-search iterations
    ls_iterations = 8
    regions = 8                      # region set size and vertices per region (default:
    region_vertices = 8              # what every layout needs, gaitlab.terrain_budget)
    plan = "in-place"                # the walk: "in-place" (step in place, the default) or
                                     # "regions": across a random field (terrain.kind = "field")
                                     # on each layout's own plan (gaitlab.scenarios.field)

    [controller]                     # optional, mjx only: gaitlab.humanoid.params
    preset = "map"                   # a named configuration (PRESETS; default "map")
    pelvis_reach_margin_m = 0.02     # then scalar fields of ControllerParams replaced

A push axis (push_force_n, push_direction_deg, push_onset_s, push_duration_s; not the gap width,
which sets the layouts) may instead be a distribution, `{ uniform = [low, high] }`: each rollout
then draws its own value, uniformly in [low, high] (rounded to 6 significant digits), from its
key (`gaitlab.sweep.grid.draw`), so a value depends on the seed and the rollout alone. The bounds
follow the rules of the axis's list values. A drawn axis is not a grid axis: it adds no cells,
rollouts.csv holds each rollout's drawn value, and grid.csv, which aggregates over it, holds the
distribution as text in its column (e.g. "uniform(-60, 60)"); `gaitlab plot` bins the drawn
values (gaitlab.analysis.sweep_figures).

Fields left out of [mjx] and [controller] take the backend's defaults (MjxConfig of
gaitlab.sim.mjx.scene; the "map" preset of gaitlab.humanoid.params); the manifest records the
values used. Both tables are for sim = "mjx" only. Every problem raises GaitlabError (a
ValueError) naming the field by its dotted path and what is allowed. The
resolved spec (axes expanded, defaults filled in) is written back with `to_toml`; loading that
text gives the same spec.
"""

import dataclasses
import inspect
import json
import math
import pathlib
import re
import tomllib
from collections.abc import Mapping
from typing import Any

import numpy as np

from gaitlab import terrain
from gaitlab.core import footstep
from gaitlab.errors import GaitlabError
from gaitlab.sim.limits import FLOAT32_MAX, MAX_GAP_WIDTH_M, MAX_PUSH_FORCE_N, MAX_SEED
from gaitlab.sweep import backends
from gaitlab.terrain import budget as terrain_budget

# The specs shipped with gaitlab (package data; sweeps/*.toml in a checkout link to them).
SPECS_DIR = pathlib.Path(__file__).resolve().parent.parent / "specs"
AXES = ("push_force_n", "gap_width_m", "push_direction_deg", "push_onset_s", "push_duration_s")
TOP_LEVEL = (
    "scenario",
    "sim",
    "strategies",
    "replicates",
    "episode_s",
    "seed",
    "batch_size",
    "terrain",
    "axes",
    "mjx",
    "controller",
)
MJX_FIELDS = {  # [mjx] field -> (lowest allowed value, whether -1 means "none")
    "stones": (1, False),
    "max_contact_points": (1, True),
    "max_geom_pairs": (1, True),
    "solver_iterations": (1, False),
    "ls_iterations": (1, False),
    "regions": (1, False),  # region set size M (default: gaitlab.terrain_budget)
    "region_vertices": (3, False),  # vertices per region N (default: gaitlab.terrain_budget)
}
# [controller] fields: the scalar fields of ControllerParams (gaitlab.humanoid.params, all >= 0);
# named here so that validating a spec does not import the humanoid (tests check the names).
CONTROLLER_FIELDS = (
    "com_height_m",
    "pelvis_height_m",
    "zmp_feedback_gain_per_s",
    "zmp_feedback_leak_per_s",
    "zmp_feedback_limit_m",
    "min_horizon_s",
    "sync_pos_per_s",
    "sync_vel_per_s",
    "min_step_time_s",
    "max_step_time_s",
    "min_remaining_s",
    "ground_filter_s",
    "liftoff_hold_max_s",
    "swing_speed_max_mps",
    "landing_tail_s",
    "swing_pelvis_feedback",
    "pelvis_reach_margin_m",
    "pelvis_drop_max_m",
    "pelvis_drop_rate_mps",
    "region_distance_weight",
    "region_cosine",
    "arm_momentum_drive",
    "torque_impulse_bound",
)
MJX_PLANS = ("in-place", "regions")  # [mjx] plan: the walk of the humanoid
OPTIONAL_TABLES = ("mjx", "controller")
DEFAULTS = {"seed": 0, "batch_size": 256}
MAX_ROLLOUTS = 2**31 - 1  # rollout ids fit int32 on the device
# Tick counts are int32 on the device: 1000 s is 1e6 ticks at 1 kHz, far inside 2**31, and
# float32 times stay exact to 1e-4 s over it.
MAX_EPISODE_S = 1000.0
MAX_TERRAIN_LENGTH_M = 1000.0  # bound on the lengths of [terrain] fields (float32 coordinates)
VALIDATION_POOL = 256  # stone slots used to check that the [terrain] table builds
PUSH_AXES = tuple(name for name in AXES if name != "gap_width_m")  # axes that may be drawn
DISTRIBUTIONS = ("uniform",)
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]*")
_AXIS_RULES = {  # (lowest allowed value, whether it is allowed itself)
    "push_force_n": (0.0, True),
    "gap_width_m": (0.0, True),
    "push_direction_deg": (-180.0, False),
    "push_onset_s": (0.0, True),
    "push_duration_s": (0.0, False),
}
# Physical bounds of the axes (gaitlab.sim.limits; onsets and durations are bounded by episode_s).
_AXIS_MAX = {"push_force_n": (MAX_PUSH_FORCE_N, "N"), "gap_width_m": (MAX_GAP_WIDTH_M, "m")}


@dataclasses.dataclass(frozen=True)
class Uniform:
    """A push axis drawn per rollout, uniformly in [low, high] (the axis's units), low < high."""

    low: float
    high: float

    @property
    def text(self) -> str:
        """The distribution as grid.csv and figure titles show it, e.g. "uniform(-60, 60)"."""
        return f"uniform({self.low:g}, {self.high:g})"

    def to_dict(self) -> dict:
        return {"uniform": [self.low, self.high]}


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A validated sweep spec; hashable, so backends may cache per spec.

    terrain: (key, value) pairs of the [terrain] table (lists as tuples); `terrain_config`
    gives them as the dict that `terrain.from_config` takes. Axis values are floats in the
    units of their names; push_direction_deg in (-180, 180]. A drawn push axis holds its
    `Uniform` instead of a tuple (`drawn` lists them). mjx: the (field, value) pairs
    given in the [mjx] table, in MJX_FIELDS order, then plan (empty: all backend defaults);
    controller: the (field, value) pairs of the [controller] table, in CONTROLLER_FIELDS order.
    """

    scenario: str
    sim: str
    strategies: tuple[str, ...]
    replicates: int
    episode_s: float
    seed: int
    batch_size: int
    terrain: tuple[tuple[str, Any], ...]
    push_force_n: tuple[float, ...] | Uniform
    gap_width_m: tuple[float, ...]
    push_direction_deg: tuple[float, ...] | Uniform
    push_onset_s: tuple[float, ...] | Uniform
    push_duration_s: tuple[float, ...] | Uniform
    mjx: tuple[tuple[str, int | str], ...] = ()
    controller: tuple[tuple[str, float], ...] = ()

    @property
    def terrain_config(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in self.terrain}

    @property
    def axes(self) -> dict[str, tuple[float, ...] | Uniform]:
        """Every axis, in AXES order: a tuple of grid values, or a drawn axis's Uniform."""
        return {name: getattr(self, name) for name in AXES}

    @property
    def drawn(self) -> dict[str, Uniform]:
        """The drawn axes and their distributions, in AXES order (empty: a plain grid)."""
        return {name: v for name, v in self.axes.items() if isinstance(v, Uniform)}

    @property
    def grid_axes(self) -> dict[str, tuple[float, ...]]:
        """The axes that span the grid (every axis but the drawn ones), in AXES order."""
        return {name: v for name, v in self.axes.items() if not isinstance(v, Uniform)}

    @property
    def n_rollouts(self) -> int:
        cells = math.prod(len(v) for v in self.grid_axes.values())
        return cells * len(self.strategies) * self.replicates

    def layout(self, gap_width_m: float, *, k_stones: int, seed: int | None = None):
        """The nominal layout of the terrain at one gap width (seed: the spec's by default)."""
        return terrain.from_config(
            {**self.terrain_config, "gap_width_m": float(gap_width_m)},
            k_stones=k_stones,
            seed=self.seed if seed is None else seed,
        )

    def with_batch_size(self, batch_size: int) -> "SweepSpec":
        """The same spec with another batch size (validated)."""
        return from_dict({**self.to_dict(), "batch_size": batch_size})

    def to_dict(self) -> dict:
        """The spec as a TOML-shaped dict: top-level fields, [terrain], [axes] and (when given)
        [mjx] and [controller] tables."""
        data = {
            "scenario": self.scenario,
            "sim": self.sim,
            "strategies": list(self.strategies),
            "replicates": self.replicates,
            "episode_s": self.episode_s,
            "seed": self.seed,
            "batch_size": self.batch_size,
            "terrain": self.terrain_config,
            "axes": {
                name: v.to_dict() if isinstance(v, Uniform) else list(v)
                for name, v in self.axes.items()
            },
        }
        for table in OPTIONAL_TABLES:
            if getattr(self, table):
                data[table] = dict(getattr(self, table))
        return data


def load(
    path: str | pathlib.Path, *, batch_size: int | None = None, sim: str | None = None
) -> SweepSpec:
    """Read and validate a spec file; batch_size and sim override the file's. Errors name the
    file."""
    path = pathlib.Path(path)
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
        if batch_size is not None:
            data["batch_size"] = batch_size
        if sim is not None:
            data["sim"] = sim
        return from_dict(data)
    except FileNotFoundError:
        raise GaitlabError(f"{path}: no such spec file") from None
    except IsADirectoryError:
        raise GaitlabError(
            f"{path}: a folder, expected a spec file (TOML, e.g. sweeps/default.toml)"
        ) from None
    except OSError as e:
        raise GaitlabError(f"{path}: cannot be read ({e.strerror or e})") from None
    except ValueError as e:  # tomllib.TOMLDecodeError is a ValueError
        raise GaitlabError(f"{path}: {e}") from None


def from_dict(data: Mapping) -> SweepSpec:
    """Validate a TOML-shaped dict (as `tomllib` returns it) into a resolved SweepSpec."""
    _check_keys(
        "spec", data, TOP_LEVEL, required=set(TOP_LEVEL) - set(DEFAULTS) - set(OPTIONAL_TABLES)
    )
    data = {**DEFAULTS, **data}
    scenario = _name("scenario", data["scenario"])
    sim = _choice("sim", data["sim"], backends.BACKENDS)
    strategies = _strategies(data["strategies"])
    replicates = _integer("replicates", data["replicates"], low=1)
    episode_s = _number("episode_s", data["episode_s"])
    if not 0 < episode_s <= MAX_EPISODE_S:
        raise GaitlabError(
            f"episode_s: must be > 0 and <= {MAX_EPISODE_S:g} s (tick counts are "
            f"int32), got {episode_s:g}"
        )
    seed = _integer("seed", data["seed"], low=0, high=MAX_SEED)
    batch_size = _integer("batch_size", data["batch_size"], low=1)
    axes = _axes(data["axes"], episode_s)
    spec = SweepSpec(
        scenario=scenario,
        sim=sim,
        strategies=strategies,
        replicates=replicates,
        episode_s=episode_s,
        seed=seed,
        batch_size=batch_size,
        terrain=_terrain(data["terrain"]),
        mjx=_mjx(data.get("mjx", {}), sim),
        controller=_controller(data.get("controller", {}), sim),
        **axes,
    )
    if spec.n_rollouts > MAX_ROLLOUTS:
        raise GaitlabError(f"axes: the grid has {spec.n_rollouts} rollouts; at most {MAX_ROLLOUTS}")
    _check_layouts(spec)
    _check_plan(spec)
    return spec


def _check_plan(spec: SweepSpec) -> None:
    """[mjx] plan = "regions" walks across a random field: it needs terrain.kind = "field"."""
    kind = dict(spec.terrain).get("kind")
    if dict(spec.mjx).get("plan") == "regions" and kind != "field":
        raise GaitlabError(
            f'mjx.plan: "regions" walks across a random field (terrain.kind = '
            f'"field"), got terrain.kind = {kind!r}; use plan = "in-place"'
        )


def to_toml(spec: SweepSpec) -> str:
    """TOML text of the resolved spec; `from_dict(tomllib.loads(text))` gives it back."""
    data = spec.to_dict()
    lines = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for table in ("terrain", "axes", *OPTIONAL_TABLES):
        if table not in data:
            continue
        lines += ["", f"[{table}]"] + [f"{k} = {_toml_value(v)}" for k, v in data[table].items()]
    return "\n".join(lines) + "\n"


def differences(a: SweepSpec, b: SweepSpec, *, ignore=("batch_size",)) -> list[str]:
    """Dotted paths of the fields in which two specs differ (ignoring execution-only fields)."""
    da, db = a.to_dict(), b.to_dict()
    out = []
    for key in TOP_LEVEL:
        if key in ignore:
            continue
        va, vb = da.get(key, {}), db.get(key, {})  # only the optional tables may be absent
        if isinstance(va, dict):
            out += [f"{key}.{k}" for k in sorted(set(va) | set(vb)) if va.get(k) != vb.get(k)]
        elif va != vb:
            out.append(key)
    return out


def _type_name(value) -> str:
    return type(value).__name__


def _check_keys(path, table, allowed, *, required=()):
    if not isinstance(table, Mapping):
        raise GaitlabError(f"{path}: expected a table, got {table!r} ({_type_name(table)})")
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        prefix = "" if path == "spec" else f"{path}."
        raise GaitlabError(f"{prefix}{unknown[0]}: unknown field; allowed: {', '.join(allowed)}")
    missing = [k for k in allowed if k in required and k not in table]
    if missing:
        prefix = "" if path == "spec" else f"{path}."
        raise GaitlabError(
            f"{prefix}{missing[0]}: missing; required: {', '.join(sorted(required))}"
        )


def _number(path, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise GaitlabError(f"{path}: expected a number, got {value!r} ({_type_name(value)})")
    if not math.isfinite(value):
        raise GaitlabError(f"{path}: must be finite, got {value}")
    if abs(value) > FLOAT32_MAX:
        raise GaitlabError(
            f"{path}: must fit float32 (|value| <= {FLOAT32_MAX:.3g}), got {value:g}"
        )
    return float(value)


def _integer(path, value, *, low, high=None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise GaitlabError(f"{path}: expected an integer, got {value!r} ({_type_name(value)})")
    if value < low or (high is not None and value > high):
        bounds = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise GaitlabError(f"{path}: must be an integer {bounds}, got {value}")
    return value


def _name(path, value) -> str:
    if not isinstance(value, str) or not _NAME.fullmatch(value):
        raise GaitlabError(
            f"{path}: expected a name of letters, digits and _.+- (starting with a "
            f"letter or digit), got {value!r}"
        )
    return value


def _choice(path, value, allowed) -> str:
    if value not in allowed:
        raise GaitlabError(f"{path}: unknown {value!r}; allowed: {', '.join(allowed)}")
    return value


def _strategies(value) -> tuple[str, ...]:
    if not isinstance(value, list) or not value:
        raise GaitlabError(
            f"strategies: expected a non-empty list of names from "
            f"{', '.join(footstep.STRATEGY_NAMES)}, got {value!r}"
        )
    for i, name in enumerate(value):
        _choice(f"strategies[{i}]", name, footstep.STRATEGY_NAMES)
    if len(set(value)) != len(value):
        raise GaitlabError(f"strategies: each name at most once, got {value}")
    return tuple(value)


def _axis_values(path, value) -> tuple[float, ...] | Uniform:
    name = path.split(".")[-1]
    if isinstance(value, Mapping) and set(value) & set(DISTRIBUTIONS):
        return _distribution(path, value)
    if isinstance(value, Mapping):
        try:
            _check_keys(path, value, ("start", "stop", "num"), required={"start", "stop", "num"})
        except GaitlabError as e:
            if name not in PUSH_AXES or "unknown field" not in str(e):
                raise
            raise GaitlabError(
                f"{e} (a linspace), or uniform (a distribution: {{ uniform = [low, high] }})"
            ) from None
        start = _number(f"{path}.start", value["start"])
        stop = _number(f"{path}.stop", value["stop"])
        num = _integer(f"{path}.num", value["num"], low=1)
        # Rounded to 12 significant digits so that 0.1 + 2 * 0.05 reads 0.2 in every table.
        values = [float(f"{v:.12g}") for v in np.linspace(start, stop, num)]
    elif isinstance(value, list) and value:
        values = [_number(f"{path}[{i}]", v) for i, v in enumerate(value)]
    else:
        also = ", or a distribution { uniform = [low, high] }" if name in PUSH_AXES else ""
        raise GaitlabError(
            f"{path}: expected a non-empty list of numbers or a table "
            f"{{start, stop, num}}{also}, got {value!r}"
        )
    if any(b <= a for a, b in zip(values, values[1:])):
        raise GaitlabError(f"{path}: values must be strictly increasing, got {values}")
    _check_range(path, values[0], values[-1])
    return tuple(values)


def _distribution(path, value) -> Uniform:
    """A drawn axis's table { uniform = [low, high] }: bounds under the rules of the axis's
    values, low < high."""
    name = path.split(".")[-1]
    if name not in PUSH_AXES:
        raise GaitlabError(
            f"{path}: a distribution is allowed for the push axes only "
            f"({', '.join(PUSH_AXES)}); the gap width sets the layouts: give a "
            "list or {start, stop, num}"
        )
    _check_keys(path, value, DISTRIBUTIONS)
    bounds = value["uniform"]
    where = f"{path}.uniform"
    if not (isinstance(bounds, list) and len(bounds) == 2):
        raise GaitlabError(f"{where}: expected [low, high], two numbers, got {bounds!r}")
    low, high = (_number(f"{where}[{i}]", v) for i, v in enumerate(bounds))
    if not low < high:
        raise GaitlabError(
            f"{where}: need low < high, got [{low:g}, {high:g}] (a fixed value "
            f"is a list of one, e.g. {name} = [{low:g}])"
        )
    _check_range(where, low, high)
    return Uniform(low, high)


def _check_range(path, lowest, highest) -> None:
    """An axis's smallest and largest value (or a distribution's bounds) against its rules."""
    name = path.split(".")[1]
    low, inclusive = _AXIS_RULES[name]
    if lowest < low or (lowest == low and not inclusive):
        relation = ">=" if inclusive else ">"
        raise GaitlabError(f"{path}: every value must be {relation} {low}, got {lowest}")
    high, unit = _AXIS_MAX.get(name, (math.inf, ""))
    if highest > high:
        raise GaitlabError(f"{path}: every value must be <= {high:g} {unit}, got {highest:g}")
    if name == "push_direction_deg" and highest > 180.0:
        raise GaitlabError(f"{path}: every value must be in (-180, 180], got {highest}")


def upper(axis: tuple[float, ...] | Uniform) -> float:
    """The largest value an axis takes: its last grid value, or a distribution's high bound."""
    return axis.high if isinstance(axis, Uniform) else axis[-1]


def _axes(value, episode_s) -> dict[str, tuple[float, ...] | Uniform]:
    _check_keys("axes", value, AXES, required=set(AXES))
    axes = {name: _axis_values(f"axes.{name}", value[name]) for name in AXES}
    push_end_s = upper(axes["push_onset_s"]) + upper(axes["push_duration_s"])
    if push_end_s > episode_s:
        raise GaitlabError(
            f"axes.push_onset_s: the latest push ends at {push_end_s:g} s, after "
            f"the episode (episode_s = {episode_s}); pushes must end within it"
        )
    return axes


def _terrain(value) -> tuple[tuple[str, Any], ...]:
    if not isinstance(value, Mapping):
        raise GaitlabError(f"terrain: expected a table, got {value!r} ({_type_name(value)})")
    for reserved, owner in (("gap_width_m", "axes.gap_width_m"), ("seed", "the spec's seed")):
        if reserved in value:
            raise GaitlabError(f"terrain.{reserved}: set by {owner}, not in [terrain]")
    generator = (
        terrain.GENERATORS.get(value.get("kind")) if isinstance(value.get("kind"), str) else None
    )
    if generator is not None:  # unknown kinds and keys: terrain.from_config names them
        parameters = inspect.signature(generator).parameters
        for name, v in value.items():
            if name in parameters and name not in ("k_stones", "seed"):
                _terrain_field(f"terrain.{name}", v, parameters[name].default)
    return tuple((k, tuple(v) if isinstance(v, list) else v) for k, v in value.items())


def _terrain_field(path, value, default) -> None:
    """One [terrain] field's type against its generator's default (gaitlab.terrain): an
    integer, a number (finite, float32), or a [low, high] pair of numbers."""
    if isinstance(default, bool) or default is inspect.Parameter.empty:
        return
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise GaitlabError(f"{path}: expected an integer, got {value!r} ({_type_name(value)})")
    elif isinstance(default, (tuple, list)):
        if not (isinstance(value, list) and len(value) == 2):
            raise GaitlabError(f"{path}: expected [low, high], two numbers, got {value!r}")
        low, high = (_number(f"{path}[{i}]", v) for i, v in enumerate(value))
        if low > high:
            raise GaitlabError(f"{path}: need low <= high, got {value}")
    elif isinstance(default, float):
        _number(path, value)


def _terrain_ranges(spec: "SweepSpec") -> None:
    """The [terrain] numbers' signs and sizes: >= 0 but for heights (the fields named *height*,
    of either sign), lengths (*_m) of at most MAX_TERRAIN_LENGTH_M."""
    for name, value in spec.terrain:
        if name == "kind" or isinstance(value, (bool, str)):
            continue
        numbers = list(value) if isinstance(value, tuple) else [value]
        if "height" not in name and min(numbers) < 0:
            raise GaitlabError(f"terrain.{name}: must be >= 0, got {_toml_value(value)}")
        if name.endswith("_m") and max(abs(v) for v in numbers) > MAX_TERRAIN_LENGTH_M:
            raise GaitlabError(
                f"terrain.{name}: must be at most {MAX_TERRAIN_LENGTH_M:g} m in "
                f"size, got {_toml_value(value)}"
            )


def _mjx(value, sim) -> tuple[tuple[str, int | str], ...]:
    _check_keys("mjx", value, tuple(MJX_FIELDS) + ("plan",))
    out = []
    for name, (low, none_allowed) in MJX_FIELDS.items():
        if name not in value:
            continue
        v = value[name]
        if none_allowed and v == -1 and not isinstance(v, bool):
            out.append((name, -1))
            continue
        try:
            out.append((name, _integer(f"mjx.{name}", v, low=low)))
        except ValueError as e:
            raise GaitlabError(f"{e}{' (or -1 for no cap)' if none_allowed else ''}") from None
    if "plan" in value:
        out.append(("plan", _choice("mjx.plan", value["plan"], MJX_PLANS)))
    if out and sim != "mjx":
        raise GaitlabError(
            f"mjx: only the mjx backend has a scene and solver to set (sim = "
            f'{sim!r}); remove the [mjx] table or set sim = "mjx"'
        )
    return tuple(out)


def _controller(value, sim) -> tuple[tuple[str, float | str], ...]:
    _check_keys("controller", value, ("preset",) + CONTROLLER_FIELDS)
    if value and sim != "mjx":
        raise GaitlabError(
            f"controller: only the mjx backend runs the humanoid's controller "
            f'(sim = {sim!r}); remove the [controller] table or set sim = "mjx"'
        )
    out = []
    if "preset" in value:
        from gaitlab.humanoid import params

        name = _choice("controller.preset", value["preset"], tuple(params.PRESETS))
        out.append(("preset", name))
    for name in CONTROLLER_FIELDS:
        if name in value:
            v = _number(f"controller.{name}", value[name])
            if v < 0:
                raise GaitlabError(f"controller.{name}: must be >= 0, got {v}")
            out.append((name, v))
    return tuple(out)


def _check_layouts(spec: SweepSpec) -> None:
    """Every gap width of the grid must give a valid layout of the [terrain] table, and every
    layout must fit the [mjx] table's stone pool and region set sizes where it sets them
    (gaitlab.terrain.budget)."""
    kind = dict(spec.terrain).get("kind")
    names = (
        (*inspect.signature(terrain.GENERATORS[kind]).parameters, kind)
        if (isinstance(kind, str) and kind in terrain.GENERATORS)
        else ("kind",)
    )
    for gap in spec.gap_width_m:
        try:
            spec.layout(gap, k_stones=VALIDATION_POOL)
        except (TypeError, ValueError) as e:
            if not str(e).startswith(tuple(f"{name}: " for name in names)):
                _terrain_ranges(spec)  # a field out of range that the generator did not name
            raise GaitlabError(f"terrain.{e} (at gap_width_m = {gap})") from None
    _terrain_ranges(spec)
    given = dict(spec.mjx)
    terrain_budget.check(
        spec.terrain_config,
        spec.gap_width_m,
        k_stones=given.get("stones"),
        m_max=given.get("regions"),
        n_max=given.get("region_vertices"),
    )


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, Mapping):  # an inline table (a drawn axis)
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"no TOML form for {value!r} ({_type_name(value)})")
