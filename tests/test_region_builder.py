"""The region builder against the shapely pipeline (regions.region_set,
gaitlab.sim.mjx.inputs.footholds_for), closed-form offsets, and the backends' use of it."""

import importlib.util
import math
import pathlib
import re

import jax
import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from gaitlab import terrain
from gaitlab.errors import GaitlabError
from gaitlab.humanoid import robot
from gaitlab.sim import pendulum
from gaitlab.sim.mjx import inputs as mjx_inputs
from gaitlab.sim.mjx.scene import MjxConfig
from gaitlab.sweep import backend_lipm, backend_mjx, grid, spec
from gaitlab.terrain import budget as terrain_budget
from gaitlab.terrain import region_builder, regions

ROOT = pathlib.Path(__file__).resolve().parents[1]
K, M_MAX, N_MAX = 24, 24, 8
SOLE = robot.SOLE_HALF_M


def build(layouts, m_max=M_MAX, n_max=N_MAX):
    return region_builder.region_sets(
        terrain.stack_layouts(layouts), m_max=m_max, n_max=n_max, sole_half_m=SOLE
    )


def one_stone(top, half, rpy):
    return terrain.make_layout(
        [[-0.15, 0.0, 0.0], top], [[0.4, 0.4, 0.2], half], [[0.0, 0.0, 0.0], rpy], k_stones=K
    )


def offset_parallelogram(corners, inward_m):
    """Float64 reference: each edge line of a CCW parallelogram moved in by inward_m(normal)."""
    e = np.roll(corners, -1, axis=0) - corners
    n = np.stack([e[:, 1], -e[:, 0]], 1) / np.linalg.norm(e, axis=1, keepdims=True)
    d = np.sum(n * corners, axis=1) - np.array([inward_m(v) for v in n])
    out = []
    for i in range(4):
        a = np.stack([n[i - 1], n[i]])
        out.append(np.linalg.solve(a, [d[i - 1], d[i]]))
    return np.array(out)


@pytest.mark.slow
def test_compare_script_passes_on_a_sample(capsys):
    """The 1000-per-kind comparison (sweeps/studies/regions/compare.py) on 30 per kind."""
    path = ROOT / "sweeps" / "studies" / "regions" / "compare.py"
    mod_spec = importlib.util.spec_from_file_location("regions_compare", path)
    compare = importlib.util.module_from_spec(mod_spec)
    mod_spec.loader.exec_module(compare)
    assert compare.main(["--layouts", "30", "--points", "300"]) == 0
    out = capsys.readouterr().out
    assert "all checks pass" in out
    with pytest.raises(SystemExit):
        compare.main(["--help"])


@pytest.mark.slow
@settings(max_examples=40)
@given(
    roll=st.floats(-0.7, 0.7),
    pitch=st.floats(-0.7, 0.7),
    yaw=st.floats(-3.1, 3.1),
    hx=st.floats(0.08, 0.4),
    hy=st.floats(0.08, 0.4),
)
def test_separated_stone_is_its_foothold_offset_by_margin_and_sole_support(
    roll, pitch, yaw, hx, hy
):
    lay = one_stone([1.2, 0.1, 0.05], [hx, hy, 0.1], [roll, pitch, yaw])
    built = build([lay])
    assert not built.host_layouts[0]
    ref = regions.region_set(lay, m_max=M_MAX, n_max=N_MAX, sole_half_m=SOLE)
    np.testing.assert_array_equal(built.regions.count[0], ref.count)
    np.testing.assert_allclose(built.regions.vertices_m[0], ref.vertices_m, atol=1e-6)
    corners = terrain.footholds_m(lay)[1]
    want = offset_parallelogram(
        corners, lambda n: regions.SHRINK_MARGIN_M + SOLE[0] * abs(n[0]) + SOLE[1] * abs(n[1])
    )
    stone = [
        i
        for i in range(M_MAX)
        if built.regions.count[0, i] and built.regions.vertices_m[0, i, 0, 0] > 0.5
    ]
    if stone:  # the region is not eroded away
        got = built.regions.vertices_m[0, stone[0], :4].astype(np.float64)
        assert shapely.Polygon(got).symmetric_difference(shapely.Polygon(want)).area < 1e-7


def diamond(gap_m):
    """The start platform and a square yawed 45 deg whose corner points at the platform's front
    edge from gap_m away: their mitred dilations meet when gap_m <= (1 + sqrt(2)) CLOSING_M."""
    tip = 0.2 * math.sqrt(2.0)
    return terrain.make_layout(
        [[-0.15, 0.0, 0.0], [terrain.EDGE_X_M + gap_m + tip, 0.0, 0.0]],
        [[0.4, 0.4, 0.2], [0.2, 0.2, 0.2]],
        [[0.0, 0.0, 0.0], [0.0, 0.0, math.pi / 4]],
        k_stones=K,
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    "layout, host",
    [
        (terrain.ditch(0.2, k_stones=K), False),
        (terrain.ditch(0.061, k_stones=K), False),
        (terrain.ditch(2 * regions.CLOSING_M, k_stones=K), True),  # dilations touch
        (terrain.ditch(0.05, k_stones=K), True),
        (diamond(0.0720), True),
        (diamond(0.0729), False),
    ],
)
def test_stones_whose_dilated_footholds_meet_go_to_the_shapely_pipeline(layout, host):
    lay = layout
    built = build([lay])
    assert bool(built.host_layouts[0]) == host
    ref = regions.region_set(lay, m_max=M_MAX, n_max=N_MAX, sole_half_m=SOLE)
    np.testing.assert_array_equal(built.regions.vertices_m[0], ref.vertices_m)
    np.testing.assert_array_equal(built.regions.count[0], ref.count)


@pytest.mark.slow
def test_a_cluster_notches_a_separated_stone_so_its_layout_is_built_whole():
    """The mitred erosions of a merged pair leave spikes that cut a stone 0.23 m away: the
    region set is not the stones' sets taken apart, so the builder hands the layout over."""
    lay = terrain.stone_field(0.22265489941784755, 25, k_stones=K)
    alone = terrain.Layout(
        lay.top_center_m[4:5], lay.half_size_m[4:5], lay.rpy_rad[4:5], np.ones(1, bool)
    )
    whole = regions.steppable_area(lay, sole_half_m=SOLE)
    single = regions.steppable_area(alone, sole_half_m=SOLE)
    assert single.difference(whole).area > 1e-5  # the notch
    built = build([lay])
    assert built.host_layouts[0]
    ref = mjx_inputs.footholds_for(lay, MjxConfig(k_stones=K, m_max=M_MAX, n_max=N_MAX))
    np.testing.assert_array_equal(built.regions.vertices_m[0], ref.regions.vertices_m)


@pytest.mark.slow
def test_surfaces_equal_footholds_for_on_tilted_fields():
    lays = [
        terrain.stone_field(
            0.15, s, k_stones=K, max_tilt_rad=math.radians(20), height_range_m=(-0.1, 0.1)
        )
        for s in range(12)
    ]
    built = build(lays)
    cfg = MjxConfig(k_stones=K, m_max=M_MAX, n_max=N_MAX)
    for i, lay in enumerate(lays):
        ref = mjx_inputs.footholds_for(lay, cfg)
        np.testing.assert_allclose(built.top_z_m[i], ref.top_z_m, atol=1e-6)
        np.testing.assert_allclose(built.normal[i], ref.normal, atol=1e-6)
        assert built.regions.vertices_m.dtype == ref.regions.vertices_m.dtype == np.float32


def test_too_small_a_region_set_is_refused_as_regions_refuses_it():
    lay = terrain.stone_field(0.3, 3, k_stones=K, lateral_gap_range_m=(0.1, 0.2))
    n = int(np.sum(regions.region_set(lay, m_max=M_MAX, n_max=N_MAX, sole_half_m=SOLE).count > 0))
    with pytest.raises(ValueError) as want:
        regions.region_set(lay, m_max=n - 1, n_max=N_MAX, sole_half_m=SOLE)
    with pytest.raises(GaitlabError, match=re.escape(str(want.value))):
        region_builder.region_set(lay, m_max=n - 1, n_max=N_MAX, sole_half_m=SOLE)
    with pytest.raises(GaitlabError, match="n_max: convex piece 0 has 4 vertices"):
        region_builder.region_set(lay, m_max=M_MAX, n_max=3, sole_half_m=SOLE)


@pytest.mark.slow
def test_builder_in_float32_differs_from_float64_by_rounding_only():
    """stone_regions is dtype-generic: in float32 (a GPU's default) the regions move by float32
    rounding, not more."""
    lays = [
        terrain.stone_field(0.3, s, k_stones=K, lateral_gap_range_m=(0.1, 0.2)) for s in range(8)
    ]
    batch = terrain.stack_layouts(lays)
    fn = jax.jit(jax.vmap(lambda lay: region_builder.stone_regions(lay, sole_half_m=SOLE)))
    f32 = jax.device_get(
        fn(
            terrain.Layout(
                *(
                    np.asarray(getattr(batch, f), np.float32)
                    for f in ("top_center_m", "half_size_m", "rpy_rad")
                ),
                active=batch.active,
            )
        )
    )
    with jax.enable_x64(True):
        f64 = jax.device_get(fn(batch))
    np.testing.assert_array_equal(f32.pieces, f64.pieces)
    np.testing.assert_allclose(f32.vertices_m, f64.vertices_m, atol=2e-6)


@pytest.mark.slow
def test_lipm_region_sets_are_the_reference_sets():
    cfg = pendulum.LipmConfig()
    gaps = [0.05, 0.15, 0.25, 0.35, 0.45, 0.55, 0.15]
    got = backend_lipm.region_sets(cfg, {"kind": "ditch"}, gaps, [0] * len(gaps))
    for i, gap in enumerate(gaps):
        ref = regions.region_set(
            terrain.ditch(gap, k_stones=16), m_max=cfg.m_max, n_max=cfg.n_max, sole_half_m=SOLE
        )
        np.testing.assert_array_equal(got.vertices_m[i], ref.vertices_m)
        np.testing.assert_array_equal(got.count[i], ref.count)


@pytest.mark.slow
def test_default_field_layouts_fit_both_backends():
    """With the field's defaults, 9 stones give 9 regions for some seeds (more than the old fixed
    8), and 4 stones per row give 17 stones (more than the old pool of 16)."""

    data = dict(
        scenario="field",
        sim="lipm",
        strategies=["full"],
        replicates=1,
        episode_s=3.0,
        terrain={"kind": "field"},
        axes=dict(
            push_force_n=[0],
            gap_width_m=[0.1, 0.3],
            push_direction_deg=[0],
            push_onset_s=[1.0],
            push_duration_s=[0.1],
        ),
    )
    field = spec.from_dict(data)
    cfg, k = backend_lipm.spec_config(field)
    assert backend_lipm.compile_info(field)["m_max"] >= 9
    seeds = list(range(60))
    sets = backend_lipm.region_sets(cfg, field.terrain_config, [0.3] * 60, seeds, k_stones=k)
    assert np.max(np.sum(sets.count > 0, axis=1)) >= 9
    wide = spec.from_dict({**data, "sim": "mjx", "terrain": {"kind": "field", "stones_per_row": 4}})
    mcfg = backend_mjx.config_for(wide)
    assert (
        mcfg.k_stones == 17
        and mcfg.m_max == terrain_budget.budget(wide.terrain_config, wide.gap_width_m).m_max
    )
    layouts = grid.row_layouts(wide.terrain_config, [0.1, 0.3], [5, 6], k_stones=mcfg.k_stones)
    assert all(int(lay.active.sum()) == 17 for lay in layouts)


@pytest.mark.slow
def test_mjx_row_inputs_carry_the_reference_footholds():

    field = spec.from_dict(
        dict(
            scenario="field",
            sim="mjx",
            strategies=["full"],
            replicates=3,
            episode_s=3.0,
            terrain={"kind": "field", "n_rows": 2},
            axes=dict(
                push_force_n=[0],
                gap_width_m=[0.1, 0.3],
                push_direction_deg=[0],
                push_onset_s=[1.0],
                push_duration_s=[0.1],
            ),
        )
    )
    cfg = backend_mjx.config_for(field)
    layouts, env = backend_mjx.row_inputs(field, grid.cells(field, np.arange(field.n_rollouts)))
    assert len({id(lay) for lay in layouts}) == field.n_rollouts  # a layout per rollout
    for i, lay in enumerate(layouts):
        ref = mjx_inputs.footholds_for(lay, cfg)
        np.testing.assert_array_equal(env.footholds.regions.count[i], ref.regions.count)
        np.testing.assert_allclose(
            env.footholds.regions.vertices_m[i], ref.regions.vertices_m, atol=1e-6
        )
        np.testing.assert_allclose(env.footholds.top_z_m[i], ref.top_z_m, atol=1e-6)
        np.testing.assert_allclose(env.footholds.normal[i], ref.normal, atol=1e-6)
