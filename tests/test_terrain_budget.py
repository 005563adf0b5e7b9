"""Stone pool and region set budgets of terrain tables: counts, the contact distance, the bound
on a field's regions against the shapely pipeline, and the spec's one-line refusals."""

import math
import re

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from gaitlab import terrain
from gaitlab.errors import GaitlabError
from gaitlab.humanoid import robot
from gaitlab.sweep import spec
from gaitlab.terrain import budget as terrain_budget
from gaitlab.terrain import regions

SOLE = robot.SOLE_HALF_M


def field_spec(terrain_table, gaps=(0.1, 0.3), mjx=None) -> dict:
    data = dict(
        scenario="field",
        sim="mjx",
        strategies=["full"],
        replicates=1,
        episode_s=3.0,
        terrain=terrain_table,
        axes=dict(
            push_force_n=[0],
            gap_width_m=list(gaps),
            push_direction_deg=[0],
            push_onset_s=[1.0],
            push_duration_s=[0.1],
        ),
    )
    if mjx:
        data["mjx"] = mjx
    return data


@pytest.mark.parametrize(
    "config",
    [
        {"kind": "ditch"},
        {"kind": "path"},
        {"kind": "path", "n_stones": 3},
        {"kind": "field"},
        {"kind": "field", "n_rows": 2, "stones_per_row": 4},
        {"kind": "merged"},
        {"kind": "merged", "n_blocks": 6},
    ],
)
def test_stone_count_is_the_generators(config):
    for seed in (0, 7):
        lay = terrain.from_config({**config, "gap_width_m": 0.2}, k_stones=64, seed=seed)
        assert int(np.sum(lay.active)) == terrain_budget.stone_count(config)


def _corner_ratio(rpy) -> float:
    """Mitre ratio 1 / sin(theta / 2) of the acute corner of a box top's foothold."""
    lay = terrain.Layout(
        np.zeros((1, 3)), np.array([[0.3, 0.2, 0.1]]), np.array([rpy]), np.ones(1, bool)
    )
    c = terrain.footholds_m(lay)[0]
    a, b = c[1] - c[0], c[3] - c[0]
    cos = abs(a @ b) / np.linalg.norm(a) / np.linalg.norm(b)
    return 1.0 / math.sin(math.acos(cos) / 2.0)


def test_mitre_ratio_bounds_the_sampled_corners_and_is_reached():
    rng = np.random.default_rng(0)
    for tilt in (0.0, math.radians(10), math.radians(30), terrain.MAX_TILT_RAD):
        bound = terrain_budget.mitre_ratio(tilt)
        worst = max(
            _corner_ratio(
                [rng.uniform(-tilt, tilt), rng.uniform(-tilt, tilt), rng.uniform(-math.pi, math.pi)]
            )
            for _ in range(2000)
        )
        assert worst <= bound + 1e-12
        assert _corner_ratio([tilt, tilt, 0.7]) == pytest.approx(bound, rel=1e-9)


@settings(max_examples=60)
@given(
    dx=st.floats(0.0, 0.3),
    dy=st.floats(-0.6, 0.6),
    yaw_a=st.floats(-0.4, 0.4),
    yaw_b=st.floats(-0.4, 0.4),
    roll=st.floats(-0.17, 0.17),
    pitch=st.floats(-0.17, 0.17),
)
def test_boxes_farther_than_the_contact_distance_have_disjoint_dilations(
    dx, dy, yaw_a, yaw_b, roll, pitch
):
    """Shapely's mitred buffers (the closing's first half) are the independent reference."""
    rpy = np.array([[roll, pitch, yaw_a], [-pitch, roll, yaw_b]])
    half = np.array([[0.15, 0.12, 0.1], [0.18, 0.14, 0.1]])
    base = terrain.footholds_m(terrain.Layout(np.zeros((2, 3)), half, rpy, np.ones(2, bool)))
    # Place stone b so that its bounding box starts dx after stone a's ends (along x).
    shift = np.array([base[0, :, 0].max() - base[1, :, 0].min() + dx, dy])
    polys = [shapely.Polygon(base[0]), shapely.Polygon(base[1] + shift)]
    reach = terrain_budget.contact_distance_m(max(abs(roll), abs(pitch)))
    dilated = [
        p.buffer(regions.CLOSING_M, join_style="mitre", mitre_limit=regions.MITRE_LIMIT)
        for p in polys
    ]
    if dx > reach:
        assert not dilated[0].intersects(dilated[1])


def test_separated_field_budget_is_one_parallelogram_per_stone():
    table = {"kind": "field", "lateral_gap_range_m": [0.1, 0.2]}
    b = terrain_budget.budget(table, [0.1, 0.3])
    assert (b.k_stones, b.m_max, b.n_max, b.proven) == (9, 9, 4, True)
    for seed in range(20):
        for gap in (0.1, 0.3):
            lay = terrain.from_config({**table, "gap_width_m": gap}, k_stones=9, seed=seed)
            pieces = regions.convex_pieces(lay, sole_half_m=SOLE)
            assert len(pieces) <= b.m_max and max(len(p) for p in pieces) <= b.n_max


@pytest.mark.parametrize(
    "table, gaps",
    [
        ({"kind": "field"}, (0.05, 0.1)),  # rows and neighbours merge
        ({"kind": "field", "stones_per_row": 4, "n_rows": 3}, (0.0, 0.2)),
        ({"kind": "field", "stones_per_row": 1, "n_rows": 5}, (0.0, 0.03)),
    ],
)
def test_merging_field_budget_holds_on_random_seeds(table, gaps):
    b = terrain_budget.budget(table, gaps)
    assert not b.proven and b.m_max > b.k_stones
    for seed in range(25):
        for gap in gaps:
            lay = terrain.from_config({**table, "gap_width_m": gap}, k_stones=b.k_stones, seed=seed)
            pieces = regions.convex_pieces(lay, sole_half_m=SOLE)
            assert len(pieces) <= b.m_max and max(len(p) for p in pieces) <= b.n_max


@pytest.mark.parametrize("table", [{"kind": "ditch"}, {"kind": "path"}, {"kind": "merged"}])
def test_fixed_layout_budget_is_exact(table):
    gaps = (0.0, 0.05, 0.2, 0.5)
    b = terrain_budget.budget(table, gaps)
    pieces = [
        regions.convex_pieces(
            terrain.from_config({**table, "gap_width_m": g}, k_stones=b.k_stones), sole_half_m=SOLE
        )
        for g in gaps
    ]
    assert b.proven and b.m_max == max(map(len, pieces))
    assert b.n_max == max(len(p) for ps in pieces for p in ps)


def test_backend_sizes_keep_the_defaults_where_layouts_fit():
    assert terrain_budget.sizes({"kind": "ditch"}, (0.15, 0.55)) == (16, 8, 8)
    assert terrain_budget.sizes({"kind": "field", "stones_per_row": 4}, (0.1,))[0] == 17
    assert terrain_budget.sizes({"kind": "field"}, (0.1,), m_max=20) == (16, 20, 8)


def test_spec_refuses_a_stone_pool_too_small_for_its_layouts_in_one_line():
    with pytest.raises(GaitlabError) as e:
        spec.from_dict(field_spec({"kind": "field", "stones_per_row": 4}, mjx={"stones": 16}))
    assert str(e.value) == (
        "terrain.stones_per_row: the layouts have 17 stones (a start "
        "platform and 4 rows of 4), more than mjx.stones = 16"
    )
    assert "\n" not in str(e.value)
    spec.from_dict(field_spec({"kind": "field", "stones_per_row": 4}, mjx={"stones": 17}))


def test_spec_refuses_too_few_regions_and_names_the_bound():
    with pytest.raises(
        GaitlabError,
        match=re.escape("mjx.regions: the layouts can need 13 regions (9 stones + 4 stone pairs"),
    ):
        spec.from_dict(field_spec({"kind": "field"}, mjx={"regions": 8}))
    with pytest.raises(
        GaitlabError,
        match=re.escape(
            "mjx.region_vertices: the layouts' regions can have 8 vertices, more than "
            "mjx.region_vertices = 6"
        ),
    ):
        spec.from_dict(field_spec({"kind": "field"}, mjx={"region_vertices": 6}))
    with pytest.raises(GaitlabError, match=re.escape("mjx.regions: the layouts can need 3")):
        spec.from_dict(field_spec({"kind": "ditch"}, gaps=(0.05, 0.3), mjx={"regions": 2}))
    ok = spec.from_dict(field_spec({"kind": "field"}, mjx={"regions": 13, "region_vertices": 8}))
    assert dict(ok.mjx) == {"regions": 13, "region_vertices": 8}
