"""Sweep backend `mjx` (gaitlab.sweep.backends): batches of humanoid rollouts of
`gaitlab.sim.mjx.rollout`.

Per batch: one layout per row (the spec's terrain at the row's gap width; random fields seeded
from the rollout's key), one batched `mjx.Model` whose stone fields differ per env
(`stones.randomize`), and one jitted, vmapped rollout, compiled once per batch size and reused
for every batch, layout and strategy (the strategy is a traced input). With [mjx] plan =
"regions" each layout also gets its own walk (gaitlab.scenarios.field.walk_plan: step lengths,
a traced input of one size for the whole spec, and the goal a rollout must reach).
"""

import dataclasses
import functools
import inspect

import jax
import mujoco
import numpy as np
from mujoco import mjx

from gaitlab import terrain
from gaitlab.core import polygon
from gaitlab.humanoid import robot
from gaitlab.humanoid.footholds import Footholds
from gaitlab.humanoid.params import ControllerParams
from gaitlab.scenarios import field
from gaitlab.sim import sharding
from gaitlab.sim.mjx import inputs as mjx_inputs
from gaitlab.sim.mjx import rollout as mjx_rollout
from gaitlab.sim.mjx import stones
from gaitlab.sim.mjx.scene import MjxConfig
from gaitlab.sweep import grid, host_pool
from gaitlab.terrain import budget as terrain_budget
from gaitlab.terrain import region_builder

# [mjx] names that differ from MjxConfig's
_CONFIG_FIELDS = {"stones": "k_stones", "regions": "m_max", "region_vertices": "n_max"}
MIN_STAND_S = 0.5  # a planned walk's episode lasts this long at least after its last step


def plan(spec) -> str:
    """The spec's walk: "in-place" or "regions" ([mjx] plan, gaitlab.sweep.spec.MJX_PLANS)."""
    return dict(spec.mjx).get("plan", "in-place")


def field_rows(spec) -> tuple[int, int]:
    """(n_rows, stones_per_row) of the spec's random field, its generator's defaults filled in."""
    defaults = {
        name: p.default for name, p in inspect.signature(terrain.stone_field).parameters.items()
    }
    config = {**defaults, **spec.terrain_config}
    return int(config["n_rows"]), int(config["stones_per_row"])


def config_for(spec) -> MjxConfig:
    """The backend's configuration for a sweep spec: its episode length and [mjx] table; the
    stone pool and region set sizes not given there from gaitlab.terrain_budget (the defaults
    where the spec's layouts fit them); for plan = "regions" the walk's number of steps (its
    step lengths come with each rollout's inputs)."""
    given = {_CONFIG_FIELDS.get(k, k): v for k, v in spec.mjx if k != "plan"}
    if plan(spec) == "regions":  # the plan's steps and the closing step
        given["num_steps"] = field.plan_steps(field_rows(spec)[0]) + 1
    default = MjxConfig()
    sizes = terrain_budget.sizes(
        spec.terrain_config,
        spec.gap_width_m,
        k_stones=given.pop("k_stones", None),
        m_max=given.pop("m_max", None),
        n_max=given.pop("n_max", None),
        defaults=(default.k_stones, default.m_max, default.n_max),
    )
    return MjxConfig(
        episode_s=spec.episode_s, **given, **dict(zip(("k_stones", "m_max", "n_max"), sizes))
    )


def controller_params(controller_fields=(), strategy: str = "full") -> ControllerParams:
    """The controller's parameters for a spec's [controller] table ((field, value) pairs): its
    preset ("map" when none is named) with those fields replaced, and a named strategy (the
    sweep sets each rollout's own)."""
    fields = dict(controller_fields)
    return ControllerParams.make(strategy, preset=fields.pop("preset", "map"), **fields)


@functools.lru_cache(maxsize=8)
def _compiled(cfg: MjxConfig, controller_fields: tuple = (), record_every: int = 0):
    """(model, jitted f(batched_model, env) -> (results, trace)) for one config and
    [controller] table."""
    mc = cfg.model()
    m = mjx.put_model(mc)
    d_template = mjx.put_data(mc, mujoco.MjData(mc))
    params = controller_params(controller_fields)
    probe = terrain.stack_layouts([terrain.ditch(0.3, k_stones=cfg.k_stones)])
    _, in_axes = stones.randomize(m, probe)

    def one(m_env, env):
        return mjx_rollout.rollout(cfg, m_env, d_template, env, params, record_every)

    return m, jax.jit(jax.vmap(one, in_axes=(in_axes, 0)))


def row_inputs(spec, cells, workers: int | None = None):
    """Per-row layouts and stacked EnvInputs of a batch of cells (host side), built in
    `workers` processes (host_pool.workers_for the batch's rows by default; the same inputs
    whatever the number)."""
    workers = host_pool.workers_for(len(cells["rollout_id"])) if workers is None else workers
    parts = host_pool.map_parts(_row_inputs, cells, workers, spec)
    layouts = [layout for part_layouts, _ in parts for layout in part_layouts]
    env = jax.tree_util.tree_map(lambda *x: np.concatenate(x), *[e for _, e in parts])
    return layouts, env


def _row_inputs(cells, spec):
    cfg = config_for(spec)
    seeds = grid.layout_seeds(spec.seed, cells["rollout_id"])
    layouts = grid.row_layouts(
        spec.terrain_config, cells["gap_width_m"], seeds, k_stones=cfg.k_stones
    )
    shared = {}  # rows on one layout (row_layouts shares the object) share its inputs
    # Region builder: the footholds of the distinct layouts at once (gaitlab.region_builder,
    # their regions and surfaces; separated stones built in JAX on the CPU device).
    unique = list({id(layout): layout for layout in layouts}.values())
    built = region_builder.region_sets(
        terrain.stack_layouts(unique),
        m_max=cfg.m_max,
        n_max=cfg.n_max,
        sole_half_m=robot.SOLE_HALF_M,
    )
    footholds = {
        id(layout): Footholds(
            regions=polygon.Polygon(
                vertices_m=built.regions.vertices_m[j], count=built.regions.count[j]
            ),
            top_z_m=built.top_z_m[j],
            normal=built.normal[j],
        )
        for j, layout in enumerate(unique)
    }
    walks = {}  # layout -> (step lengths, goal x) of its planned walk
    if plan(spec) == "regions":
        n_rows, per_row = field_rows(spec)
        for j, layout in enumerate(unique):
            walks[id(layout)] = field.walk_plan(
                layout,
                built.regions.vertices_m[j],
                built.regions.count[j],
                n_rows=n_rows,
                stones_per_row=per_row,
            )
    envs = []
    for i, layout in enumerate(layouts):
        if id(layout) not in shared:
            shared[id(layout)] = mjx_inputs.layout_inputs(layout, cfg, footholds[id(layout)])
        step_plan_m, goal_x_m = walks.get(id(layout), (None, None))
        # The initial perturbation's seed: 1 + the rollout's layout seed (0 is unperturbed).
        envs.append(
            mjx_inputs.rollout_inputs(
                shared[id(layout)],
                cfg,
                int(cells["strategy"][i]),
                float(cells["push_force_n"][i]),
                float(cells["push_duration_s"][i]),
                np.deg2rad(float(cells["push_direction_deg"][i])),
                float(cells["push_onset_s"][i]),
                seed=1 + int(seeds[i]),
                step_plan_m=step_plan_m,
                goal_x_m=goal_x_m,
            )
        )
    return layouts, mjx_inputs.stack_inputs(envs)


def simulate(spec, cells, record_every: int = 0):
    """(results, trace) of a batch of cells; the trace is None unless record_every > 0."""
    cfg = config_for(spec)
    m, fn = _compiled(cfg, spec.controller, record_every)
    layouts, env = row_inputs(spec, cells)
    batched_m, _ = stones.randomize(m, terrain.stack_layouts(layouts))
    batched_fields = {
        name: sharding.shard_rows(getattr(batched_m, name))
        for name in ("geom_pos", "geom_quat", "geom_size", "geom_rbound", "geom_aabb")
    }
    return fn(batched_m.tree_replace(batched_fields), sharding.shard_rows(env))


def walk_s(spec) -> float:
    """When the nominal walk of a plan = "regions" spec ends: the initial shift and every step's
    single and double support (the closing step's too) [s]."""
    g = controller_params(spec.controller).gait
    steps = config_for(spec).num_steps
    return float(g.initial_shift_s) + steps * float(g.single_support_s + g.double_support_s)


def check_spec(spec) -> None:
    """Sweep backend interface: ValueError, naming the field, when the [controller] table's
    values do not fit together (controller.ControllerParams.check), or when a planned walk
    does not end MIN_STAND_S before the episode does."""
    try:
        controller_params(spec.controller)
    except ValueError as e:
        raise ValueError(f"controller.{e}") from None
    if plan(spec) == "regions" and spec.episode_s < walk_s(spec) + MIN_STAND_S:
        raise ValueError(
            f'episode_s: the walk across the field (mjx.plan = "regions", '
            f"{config_for(spec).num_steps} steps) ends at {walk_s(spec):g} s; "
            f"episode_s must be at least {walk_s(spec) + MIN_STAND_S:g} s, got "
            f"{spec.episode_s:g}"
        )


def gait_timing(spec) -> tuple[float, float, float]:
    """Sweep backend interface: the nominal step timing of the spec's controller
    (gait.GaitParams), (initial_shift_s, single_support_s, double_support_s)."""
    g = controller_params(spec.controller).gait
    return float(g.initial_shift_s), float(g.single_support_s), float(g.double_support_s)


def run_batch(spec, cells) -> dict:
    """Sweep backend interface: one batch of cells -> per-rollout results
    (gaitlab.sweep.backends)."""
    return simulate(spec, cells)[0]


def compile_info(spec) -> dict:
    cfg = config_for(spec)
    mc = cfg.model()
    return dict(
        dataclasses.asdict(cfg),
        n_ticks=cfg.n_ticks,
        timestep_s=float(mc.opt.timestep),
        solver_iterations=int(mc.opt.iterations),
        ls_iterations=int(mc.opt.ls_iterations),
        nbody=int(mc.nbody),
        ngeom=int(mc.ngeom),
        nu=int(mc.nu),
        controller=dict(spec.controller),
        plan=plan(spec),
    )
