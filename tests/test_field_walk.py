"""Walks across random fields: each layout's footstep plan (scenarios.field.walk_plan), the
[mjx] plan field of a spec, the shipped field specs, and each rollout's own plan and goal."""

import pathlib
import tomllib

import jax
import numpy as np
import pytest

from gaitlab import terrain
from gaitlab.humanoid import robot
from gaitlab.scenarios import field, push
from gaitlab.sim import outcomes
from gaitlab.sweep import backend_lipm, backend_mjx, grid, spec
from gaitlab.terrain import budget, regions

SWEEPS = pathlib.Path(__file__).resolve().parents[1] / "sweeps"
FIELD_SPECS = ("field-push", "field-push-cpu", "field-walk", "field-walk-cpu")


def region_set(layout):
    rs = regions.region_set(
        layout, m_max=layout.k_stones + 4, n_max=8, sole_half_m=robot.SOLE_HALF_M
    )
    return np.asarray(rs.vertices_m), np.asarray(rs.count)


def test_on_a_regular_field_the_plan_is_the_paths():
    # A field without randomness is a straight path of equal stones: the plan of
    # push.path_step_plan, which finds its regions itself.
    layout = terrain.stone_field(
        0.25,
        0,
        k_stones=5,
        n_rows=4,
        stones_per_row=1,
        length_range_m=(0.45, 0.45),
        width_range_m=(0.6, 0.6),
        lateral_jitter_m=0.0,
        height_range_m=(0.0, 0.0),
        max_tilt_rad=0.0,
        max_yaw_rad=0.0,
    )
    plan, goal = field.walk_plan(layout, *region_set(layout), n_rows=4, stones_per_row=1)
    assert plan.tolist() == list(push.path_step_plan(layout))
    assert goal == pytest.approx(terrain.EDGE_X_M + 4 * 0.25 + 3 * 0.45)  # the last row's back


def test_every_footstep_of_the_plan_lies_in_its_rows_region():
    cfg = dict(
        n_rows=3,
        stones_per_row=1,
        length_range_m=(0.45, 0.55),
        width_range_m=(0.5, 0.6),
        lateral_jitter_m=0.05,
    )
    for seed in range(20):
        layout = terrain.stone_field(0.15, seed, k_stones=4, **cfg)
        vertices, count = region_set(layout)
        plan, goal = field.walk_plan(layout, vertices, count, n_rows=3, stones_per_row=1)
        assert plan.shape == (field.plan_steps(3),)
        xs = float(robot.SOLE_CENTER_M[0]) + np.cumsum(plan)  # sole centre x of each step
        spans = sorted((v[:c, 0].min(), v[:c, 0].max()) for v, c in zip(vertices, count) if c)
        assert len(spans) == 4
        rows = [0] + [1 + i // 2 for i in range(6)]  # platform, then two per row
        for x, row in zip(xs, rows):
            lo, hi = spans[row]
            assert lo < x < hi
        foothold_x = terrain.footholds_m(layout)[3][:, 0]
        assert goal == pytest.approx(foothold_x.min()) and xs[-1] > goal


def test_a_row_without_region_steps_inside_its_footholds():
    layout = terrain.stone_field(
        0.2,
        3,
        k_stones=4,
        n_rows=3,
        stones_per_row=1,
        length_range_m=(0.45, 0.55),
        width_range_m=(0.5, 0.6),
    )
    vertices, count = region_set(layout)
    plan, _ = field.walk_plan(layout, vertices, count, n_rows=3, stones_per_row=1)
    row2 = terrain.footholds_m(layout)[2][:, 0]
    keep = np.array(
        [
            not (row2.min() <= v[:c, 0].mean() <= row2.max()) if c else True
            for v, c in zip(vertices, count)
        ]
    )
    fallback, _ = field.walk_plan(
        layout, vertices, np.where(keep, count, 0), n_rows=3, stones_per_row=1
    )
    xs = float(robot.SOLE_CENTER_M[0]) + np.cumsum(fallback)
    inset = robot.SOLE_HALF_M[0] + regions.SHRINK_MARGIN_M
    assert xs[3] == pytest.approx(row2.min() + inset + push.PATH_BACK_MARGIN_M)
    assert xs[4] == pytest.approx(row2.max() - inset - push.PATH_FRONT_MARGIN_M)
    assert np.array_equal(fallback[:3], plan[:3])


def base(**mjx) -> dict:
    return dict(
        scenario="walk",
        sim="mjx",
        strategies=["full"],
        replicates=2,
        episode_s=11.0,
        terrain={"kind": "field", "n_rows": 3, "stones_per_row": 1},
        axes=dict(
            push_force_n=[0],
            gap_width_m=[0.15],
            push_direction_deg=[0],
            push_onset_s=[1.0],
            push_duration_s=[0.1],
        ),
        mjx=mjx,
    )


def test_the_plan_field_round_trips_and_needs_a_field():
    walk = spec.from_dict(base(plan="regions"))
    assert dict(walk.mjx)["plan"] == "regions"
    assert spec.from_dict(tomllib.loads(spec.to_toml(walk))) == walk
    assert spec.differences(walk, spec.from_dict(base())) == ["mjx.plan"]
    data = base(plan="regions")
    data["terrain"] = {"kind": "ditch"}
    with pytest.raises(
        ValueError,
        match=r'mjx.plan: "regions" walks across a random field '
        r'\(terrain.kind = "field"\), got terrain.kind = '
        "'ditch'",
    ):
        spec.from_dict(data)
    with pytest.raises(ValueError, match="mjx.plan: unknown 'walk'; allowed: in-place, regions"):
        spec.from_dict(base(plan="walk"))


def test_a_planned_walk_must_end_before_the_episode():
    walk = spec.from_dict(base(plan="regions"))
    assert backend_mjx.config_for(walk).num_steps == field.plan_steps(3) + 1
    backend_mjx.check_spec(walk)
    # 8 steps of the "map" preset's 0.7 s after its 0.5 s shift end at 6.1 s.
    assert backend_mjx.walk_s(walk) == pytest.approx(6.1)
    short = spec.from_dict({**base(plan="regions"), "episode_s": 6.5})
    with pytest.raises(
        ValueError,
        match="episode_s: the walk across the field .* ends at 6.1 s; "
        "episode_s must be at least 6.6 s, got 6.5",
    ):
        backend_mjx.check_spec(short)


@pytest.mark.parametrize("name", FIELD_SPECS)
def test_the_field_specs_load_and_fit_their_budgets(name):
    s = spec.load(SWEEPS / f"{name}.toml")
    assert dict(s.terrain)["kind"] == "field" and set(s.drawn) == {
        "push_direction_deg",
        "push_onset_s",
    }
    backend_mjx.check_spec(s)
    b = budget.budget(s.terrain_config, s.gap_width_m)
    assert b.proven and b.n_max == budget.SEPARATED_N_MAX  # no stones merge
    cfg = backend_mjx.config_for(s)
    assert cfg.m_max >= b.m_max and cfg.k_stones >= b.k_stones
    if name.startswith("field-walk"):
        assert backend_mjx.plan(s) == "regions"
        assert s.push_onset_s.high <= backend_mjx.walk_s(s)  # pushed during the walk
    else:
        assert backend_mjx.plan(s) == "in-place"


def test_the_cpu_previews_are_small_versions_of_the_maps():
    for name in ("field-push", "field-walk"):
        big, small = spec.load(SWEEPS / f"{name}.toml"), spec.load(SWEEPS / f"{name}-cpu.toml")
        assert small.n_rollouts <= 100
        assert set(spec.differences(big, small)) <= {
            "scenario",
            "replicates",
            "axes.push_force_n",
            "axes.gap_width_m",
        }


@pytest.mark.slow
def test_each_rollout_gets_its_own_fields_plan_and_goal():
    s = spec.load(SWEEPS / "field-walk-cpu.toml")
    ids = np.arange(0, s.n_rollouts, 7)
    cells = grid.cells(s, ids)
    layouts, batch = backend_mjx.row_inputs(s, cells)
    assert len({id(lay) for lay in layouts}) == len(ids)  # a field per rollout
    assert batch.step_plan_m.shape == (len(ids), field.plan_steps(3))
    cfg = backend_mjx.config_for(s)
    for i, layout in enumerate(layouts):
        row = jax.tree_util.tree_map(lambda x, i=i: x[i], batch)
        rs = regions.region_set(
            layout, m_max=cfg.m_max, n_max=cfg.n_max, sole_half_m=robot.SOLE_HALF_M
        )
        plan, goal = field.walk_plan(layout, rs.vertices_m, rs.count, n_rows=3, stones_per_row=1)
        np.testing.assert_allclose(row.step_plan_m, plan, atol=1e-6)
        assert row.goal_x_m == pytest.approx(goal, abs=1e-6)


def test_a_walk_short_of_its_goal_is_incomplete():
    assert outcomes.NAMES[outcomes.INCOMPLETE] == "incomplete"


@pytest.mark.slow
def test_a_default_field_builds_for_both_backends():
    s = spec.from_dict(
        dict(
            scenario="field",
            sim="lipm",
            strategies=["none", "full"],
            replicates=2,
            episode_s=3.0,
            terrain={"kind": "field"},
            axes=dict(
                push_force_n=[0, 300],
                gap_width_m=[0.05, 0.3],
                push_direction_deg={"uniform": [-60, 60]},
                push_onset_s={"uniform": [0.3, 1.5]},
                push_duration_s=[0.1],
            ),
        )
    )
    mjx = spec.from_dict({**s.to_dict(), "sim": "mjx"})
    cfg, k = backend_lipm.spec_config(s)
    b = budget.budget(s.terrain_config, s.gap_width_m)
    assert (k, cfg.m_max, cfg.n_max) == (max(16, b.k_stones), max(8, b.m_max), max(8, b.n_max))
    assert backend_mjx.config_for(mjx).m_max == cfg.m_max
    cells = grid.cells(mjx, np.arange(mjx.n_rollouts))
    layouts, batch = backend_mjx.row_inputs(mjx, cells)
    assert batch.step_plan_m is None and batch.goal_x_m is None
    assert batch.footholds.regions.count.shape == (mjx.n_rollouts, cfg.m_max)
