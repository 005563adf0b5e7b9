"""Per-rollout inputs of the MJX rollout, built on the host (MjxInputs): a layout's regions,
surfaces and stone boxes, the strategy, the push, the perturbed initial state and, for a walk
planned per layout, its nominal step lengths and goal."""

from typing import NamedTuple

import flax.struct
import jax
import numpy as np

from gaitlab import terrain
from gaitlab.humanoid import robot, start_state
from gaitlab.humanoid.footholds import Footholds
from gaitlab.sim.mjx import scene as mjx_scene
from gaitlab.sim.mjx.scene import MjxConfig
from gaitlab.terrain import Layout, regions


@flax.struct.dataclass
class MjxInputs:
    """Per-rollout inputs (world frame).

    footholds: controller.Footholds (regions (M, N, 2), their heights (M,) and normals (M, 3)).
    stone_center_m (K, 3), stone_rot (K, 3, 3), stone_half_m (K, 3), stone_active (K,): the
      stone boxes, for the non-foot contact test. top_min_z_m: the lowest stone top.
    strategy: () int32. push_force_n, push_duration_s, push_direction_rad (0 = +x), push_onset_s.
    qpos0 (NQ,), qvel0 (NV,): initial state.
    step_plan_m (P,): this rollout's nominal step lengths (gait.Command.step_length_m), or None
      for MjxConfig's; one size P for every rollout of a batch (the command's shape is static).
    goal_x_m (): where a walk ends: a rollout upright at the end with a sole centre short of it
      (x below) is INCOMPLETE (gaitlab.sim.outcomes); None: no goal.
    """

    footholds: Footholds
    stone_center_m: jax.Array
    stone_rot: jax.Array
    stone_half_m: jax.Array
    stone_active: jax.Array
    top_min_z_m: jax.Array
    strategy: jax.Array
    push_force_n: jax.Array
    push_duration_s: jax.Array
    push_direction_rad: jax.Array
    push_onset_s: jax.Array
    qpos0: jax.Array
    qvel0: jax.Array
    step_plan_m: jax.Array | None = None
    goal_x_m: jax.Array | None = None


def footholds_for(layout: Layout, cfg: MjxConfig) -> Footholds:
    """Region set of a layout and each region's surface, host side: the height and upward unit
    normal of the highest stone top under the region's centroid (level at 0 where none is)."""
    rs = regions.region_set(layout, m_max=cfg.m_max, n_max=cfg.n_max, sole_half_m=robot.SOLE_HALF_M)
    tops = np.zeros(cfg.m_max, np.float32)
    normals = np.tile(np.float32([0.0, 0.0, 1.0]), (cfg.m_max, 1))
    rot = terrain.rotation_matrix(np.asarray(layout.rpy_rad))
    for i in range(cfg.m_max):
        c = int(rs.count[i])
        if c == 0:
            continue
        centroid = np.asarray(rs.vertices_m[i, :c]).mean(axis=0)
        best = -np.inf
        for k in np.nonzero(np.asarray(layout.active))[0]:
            n = rot[k][:, 2]
            d = centroid - layout.top_center_m[k][:2]
            z = layout.top_center_m[k][2] - (n[0] * d[0] + n[1] * d[1]) / n[2]
            inside = np.all(
                np.abs((rot[k].T @ (np.r_[centroid, z] - layout.top_center_m[k]))[:2])
                <= layout.half_size_m[k][:2] + 1e-9
            )
            if inside and z > best:
                best, normals[i] = z, n
        tops[i] = best if np.isfinite(best) else 0.0
    return Footholds(regions=rs, top_z_m=tops, normal=normals)


def env_inputs(
    layout: Layout,
    cfg: MjxConfig,
    strategy: int,
    push_force_n: float,
    push_duration_s: float,
    push_direction_rad: float,
    push_onset_s: float,
    seed: int,
) -> MjxInputs:
    """Inputs of one rollout (host side): regions, stone boxes, push, perturbed initial state."""
    return rollout_inputs(
        layout_inputs(layout, cfg),
        cfg,
        strategy,
        push_force_n,
        push_duration_s,
        push_direction_rad,
        push_onset_s,
        seed,
    )


class LayoutInputs(NamedTuple):
    """A layout's share of its rollouts' EnvInputs (host side; built once per layout):
    `fields`, the EnvInputs fields that depend on the layout alone, and `start_top_m`, the
    height of the stone top under the robot's start."""

    fields: dict
    start_top_m: float


def layout_inputs(
    layout: Layout, cfg: MjxConfig, footholds: Footholds | None = None
) -> LayoutInputs:
    """The layout's share of EnvInputs: its footholds, stone boxes and lowest stone top, and
    the start's stone height (validated: a layout without a stone at the start is refused).
    footholds: the layout's `footholds_for`, where the caller built them already."""
    terrain.validate(layout)
    if layout.k_stones != cfg.k_stones:
        raise ValueError(f"layout: has {layout.k_stones} stone slots, cfg.k_stones={cfg.k_stones}")
    start_top = start_top_z_m(layout)
    if start_top is None:
        raise ValueError("layout: no stone under the robot's start at the origin")
    active = np.asarray(layout.active, bool)
    rot = terrain.rotation_matrix(np.asarray(layout.rpy_rad))
    half = np.asarray(layout.half_size_m)
    center = np.asarray(layout.top_center_m) - rot[..., :, 2] * half[..., 2:3]
    tops = np.asarray(layout.top_center_m)[active, 2]
    if footholds is None:
        footholds = footholds_for(layout, cfg)
    fields = dict(
        footholds=footholds,
        stone_center_m=f32(center),
        stone_rot=f32(rot),
        stone_half_m=f32(half),
        stone_active=active,
        top_min_z_m=f32(tops.min()),
    )
    return LayoutInputs(fields=fields, start_top_m=start_top)


def rollout_inputs(
    shared: LayoutInputs,
    cfg: MjxConfig,
    strategy: int,
    push_force_n: float,
    push_duration_s: float,
    push_direction_rad: float,
    push_onset_s: float,
    seed: int,
    step_plan_m=None,
    goal_x_m=None,
) -> MjxInputs:
    """EnvInputs of one rollout from its layout's `layout_inputs`: the strategy, the push and
    the initial state of `seed` (scenarios.initial_state), settled onto the start's stone;
    step_plan_m (P,) [m] and goal_x_m [m]: a walk planned for this rollout (None: cfg's
    command, no goal)."""
    qpos, qvel = start_state.initial_state(seed)
    model, scratch = mjx_scene.kinematics(cfg.k_stones)
    qpos = start_state.settle_height(model, qpos, scratch)
    qpos[2] += shared.start_top_m
    return MjxInputs(
        **shared.fields,
        strategy=np.int32(strategy),
        push_force_n=f32(push_force_n),
        push_duration_s=f32(push_duration_s),
        push_direction_rad=f32(push_direction_rad),
        push_onset_s=f32(push_onset_s),
        qpos0=f32(qpos),
        qvel0=f32(qvel),
        step_plan_m=None if step_plan_m is None else f32(step_plan_m),
        goal_x_m=None if goal_x_m is None else f32(goal_x_m),
    )


def f32(x) -> np.ndarray:
    return np.asarray(x, np.float32)


def start_top_z_m(layout: Layout):
    """Top height of the stone under the world origin (the robot's start), or None."""
    for k in np.nonzero(np.asarray(layout.active))[0]:
        poly = terrain.footholds_m(layout)[k]
        x, y = poly[:, 0], poly[:, 1]
        if x.min() <= 0.0 <= x.max() and y.min() <= 0.0 <= y.max():
            return float(layout.top_center_m[k][2])
    return None


def stack_inputs(items) -> MjxInputs:
    """Stack EnvInputs of several rollouts along a new leading axis (host side)."""
    return jax.tree_util.tree_map(lambda *x: np.stack(x), *items)
