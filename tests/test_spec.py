"""Sweep specs: the shipped files, the resolved form and its round trip, validation messages."""

import copy
import pathlib
import re
import tomllib

import pytest

from gaitlab.core import footstep
from gaitlab.humanoid.params import ControllerParams
from gaitlab.sweep import backend_mjx, engine, spec

SWEEPS = pathlib.Path(__file__).resolve().parents[1] / "sweeps"


def base() -> dict:
    return dict(
        scenario="ditch",
        sim="lipm",
        strategies=["none", "full"],
        replicates=2,
        episode_s=3.0,
        terrain={"kind": "ditch"},
        axes=dict(
            push_force_n=[0, 100],
            gap_width_m=[0.2, 0.4],
            push_direction_deg=[0],
            push_onset_s=[1.0],
            push_duration_s=[0.1],
        ),
    )


def test_shipped_specs_load_and_force_gap_is_gpu_sized():
    default = spec.load(SWEEPS / "default.toml")
    assert default.sim == "lipm" and default.n_rollouts <= 3000  # a few CPU minutes
    big = spec.load(SWEEPS / "force-gap.toml")
    assert len(big.push_force_n) >= 20 and len(big.gap_width_m) >= 15
    assert len(big.strategies) == 7 and big.replicates >= 64  # every strategy
    assert big.batch_size % 8 == 0  # 1, 2, 4 or 8 GPUs
    for name in ("fidelity", "fidelity-cpu"):  # same cells, other physics
        fast, ref = spec.load(SWEEPS / f"{name}.toml"), spec.load(SWEEPS / f"{name}-reference.toml")
        assert fast.mjx == () and dict(ref.mjx)["max_contact_points"] == -1
        assert {d.split(".")[0] for d in spec.differences(fast, ref)} == {"scenario", "mjx"}
        assert fast.controller == big.controller  # the map's controller
    assert spec.load(SWEEPS / "force-gap-cpu.toml").controller == big.controller
    methods = spec.load(SWEEPS / "methods-lipm.toml")  # the default's grid, 7 strategies
    assert list(methods.strategies) == list(footstep.STRATEGY_NAMES)
    assert (methods.push_force_n, methods.gap_width_m) == (
        default.push_force_n,
        default.gap_width_m,
    )


def test_resolved_spec_round_trips_through_toml():
    data = base()
    data["terrain"] = {"kind": "field", "n_rows": 3, "length_range_m": [0.25, 0.35]}
    data["axes"]["gap_width_m"] = {"start": 0.05, "stop": 0.75, "num": 15}
    resolved = spec.from_dict(data)
    again = spec.from_dict(tomllib.loads(spec.to_toml(resolved)))
    assert again == resolved and hash(again) == hash(resolved)
    assert resolved.seed == 0 and resolved.batch_size == 256  # defaults filled in
    assert resolved.terrain_config == data["terrain"]


def test_linspace_axis_is_inclusive_and_reads_cleanly():
    data = base()
    data["axes"]["gap_width_m"] = {"start": 0.05, "stop": 0.75, "num": 15}
    gaps = spec.from_dict(data).gap_width_m
    assert gaps[0] == 0.05 and gaps[2] == 0.15 and gaps[-1] == 0.75 and len(gaps) == 15


def test_grid_size_counts_every_axis():
    data = base()
    data["axes"]["push_onset_s"] = [0.5, 1.0, 1.5]
    assert spec.from_dict(data).n_rollouts == 2 * 2 * 1 * 3 * 1 * 2 * 2


def _with(path: str, value):
    """base() with the field at a dotted path set to value (or removed when value is ...)."""
    data = copy.deepcopy(base())
    *tables, key = path.split(".")
    target = data
    for table in tables:
        target = target[table]
    if value is ...:
        del target[key]
    else:
        target[key] = value
    return data


@pytest.mark.parametrize(
    "path, value, message",
    [
        ("colour", "red", "colour: unknown field; allowed: scenario, sim, strategies"),
        ("sim", ..., "sim: missing; required: axes, episode_s, replicates, scenario, sim"),
        ("sim", "bullet", "sim: unknown 'bullet'; allowed: lipm"),
        ("scenario", "a b", "scenario: expected a name of letters, digits"),
        (
            "strategies",
            ["full", "fast"],
            "strategies[1]: unknown 'fast'; allowed: none, position, "
            "position+region, position+time, full",
        ),
        ("strategies", ["full", "full"], "strategies: each name at most once"),
        ("strategies", [], "strategies: expected a non-empty list"),
        ("replicates", 0, "replicates: must be an integer >= 1, got 0"),
        ("replicates", 2.5, "replicates: expected an integer, got 2.5 (float)"),
        ("episode_s", "long", "episode_s: expected a number, got 'long' (str)"),
        ("episode_s", True, "episode_s: expected a number, got True (bool)"),
        ("episode_s", 0.0, "episode_s: must be > 0"),
        ("seed", -1, "seed: must be an integer in [0, 4294967295], got -1"),
        ("batch_size", 0, "batch_size: must be an integer >= 1"),
        ("terrain", "ditch", "terrain: expected a table"),
        (
            "terrain.kind",
            "lava",
            "terrain.kind: must be one of ['ditch', 'field', 'merged', 'path']",
        ),
        (
            "terrain.gap_width_m",
            0.3,
            "terrain.gap_width_m: set by axes.gap_width_m, not in [terrain]",
        ),
        ("terrain.seed", 3, "terrain.seed: set by the spec's seed"),
        ("terrain.depth_m", 1.0, "terrain.ditch: unknown keys ['depth_m']"),
        ("terrain.width_m", -1.0, "terrain.width_m: must be a finite number > 0"),
        (
            "axes.push_speed",
            [1.0],
            "axes.push_speed: unknown field; allowed: push_force_n, "
            "gap_width_m, push_direction_deg, push_onset_s, push_duration_s",
        ),
        ("axes.push_onset_s", ..., "axes.push_onset_s: missing"),
        (
            "axes.push_force_n",
            [],
            "axes.push_force_n: expected a non-empty list of numbers or a table",
        ),
        ("axes.push_force_n", [0, "x"], "axes.push_force_n[1]: expected a number, got 'x' (str)"),
        ("axes.push_force_n", [-10, 0], "axes.push_force_n: every value must be >= 0.0, got -10.0"),
        ("axes.push_force_n", {"start": 0, "stop": 9}, "axes.push_force_n.num: missing"),
        (
            "axes.push_force_n",
            {"start": 0, "stop": 9, "num": 0},
            "axes.push_force_n.num: must be an integer >= 1",
        ),
        ("axes.gap_width_m", [0.4, 0.2], "axes.gap_width_m: values must be strictly increasing"),
        ("axes.gap_width_m", [0.2, 0.2], "axes.gap_width_m: values must be strictly increasing"),
        ("axes.push_duration_s", [0.0], "axes.push_duration_s: every value must be > 0.0"),
        (
            "axes.push_direction_deg",
            [-180],
            "axes.push_direction_deg: every value must be > -180.0",
        ),
        (
            "axes.push_direction_deg",
            [0, 270],
            "axes.push_direction_deg: every value must be in (-180, 180]",
        ),
        (
            "axes.push_onset_s",
            [2.95],
            "axes.push_onset_s: the latest push ends at 3.05 s, after the "
            "episode (episode_s = 3.0)",
        ),
        ("mjx", [], "mjx: expected a table"),
        ("mjx", {"stone": 8}, "mjx.stone: unknown field; allowed: stones, max_contact_points"),
        ("mjx", {"stones": 0}, "mjx.stones: must be an integer >= 1, got 0"),
        ("mjx", {"max_geom_pairs": 0}, "mjx.max_geom_pairs: must be an integer >= 1, got 0 (or -1"),
        ("mjx", {"solver_iterations": -1}, "mjx.solver_iterations: must be an integer >= 1"),
        ("mjx", {"ls_iterations": 2.0}, "mjx.ls_iterations: expected an integer, got 2.0 (float)"),
    ],
)
def test_validation_names_the_field_and_what_is_allowed(path, value, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        spec.from_dict(_with(path, value))


def test_terrain_parameters_are_checked_at_every_gap_width():
    data = _with("terrain", {"kind": "path", "n_stones": 0})
    with pytest.raises(ValueError, match=re.escape("terrain.n_stones: must be an integer >= 1")):
        spec.from_dict(data)


def test_load_names_the_file_and_applies_the_batch_size_override(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(spec.to_toml(spec.from_dict(base())))
    assert spec.load(path, batch_size=64).batch_size == 64
    with pytest.raises(ValueError, match=re.escape(f"{path}: batch_size: must be an integer >= 1")):
        spec.load(path, batch_size=0)
    path.write_text("scenario = [")
    with pytest.raises(ValueError, match=re.escape(f"{path}: ")):
        spec.load(path)
    with pytest.raises(ValueError, match="no such spec file"):
        spec.load(tmp_path / "missing.toml")


def test_differences_name_dotted_fields_and_ignore_the_batch_size():
    a = spec.from_dict(base())
    changed = base()
    changed["seed"] = 7
    changed["axes"]["gap_width_m"] = [0.2, 0.5]
    b = spec.from_dict(changed)
    assert spec.differences(a, b) == ["seed", "axes.gap_width_m"]
    assert spec.differences(a, a.with_batch_size(8)) == []
    assert a.with_batch_size(8).batch_size == 8


def test_mjx_table_is_optional_round_trips_and_counts_as_a_difference():
    plain = spec.from_dict({**base(), "sim": "mjx"})
    assert plain.mjx == () and "[mjx]" not in spec.to_toml(plain)
    tuned = spec.from_dict({**base(), "sim": "mjx", "mjx": {"max_contact_points": -1, "stones": 8}})
    assert tuned.mjx == (("stones", 8), ("max_contact_points", -1))  # MJX_FIELDS order
    assert spec.from_dict(tomllib.loads(spec.to_toml(tuned))) == tuned
    assert spec.differences(plain, tuned) == ["mjx.max_contact_points", "mjx.stones"]


def test_controller_table_is_for_mjx_round_trips_and_counts_as_a_difference():
    mjx = {**base(), "sim": "mjx"}
    plain = spec.from_dict(mjx)
    assert plain.controller == () and "controller" not in spec.to_toml(plain)
    held = spec.from_dict({**mjx, "controller": {"liftoff_hold_max_s": 1, "com_height_m": 0.93}})
    assert held.controller == (("com_height_m", 0.93), ("liftoff_hold_max_s", 1.0))
    assert spec.from_dict(tomllib.loads(spec.to_toml(held))) == held
    assert spec.differences(plain, held) == [
        "controller.com_height_m",
        "controller.liftoff_hold_max_s",
    ]
    for table, message in [
        (
            {"liftoff_hold": 1.0},
            "controller.liftoff_hold: unknown field; allowed: preset, com_height_m",
        ),
        ({"preset": "fast"}, "controller.preset: unknown 'fast'; allowed: map, paper-ditch, plain"),
        ({"min_step_time_s": -0.1}, "controller.min_step_time_s: must be >= 0, got -0.1"),
        ({"min_step_time_s": "fast"}, "controller.min_step_time_s: expected a number"),
    ]:
        with pytest.raises(ValueError, match=re.escape(message)):
            spec.from_dict({**mjx, "controller": table})
    with pytest.raises(ValueError, match=re.escape("controller: only the mjx backend runs")):
        spec.from_dict({**base(), "controller": {"liftoff_hold_max_s": 1.0}})


def test_controller_fields_are_the_scalar_parameters_of_the_controller():
    import dataclasses

    from gaitlab.humanoid.arm_drive import ArmDrive

    params = ControllerParams.make("full")
    scalars = [
        f.name
        for f in dataclasses.fields(params)  # a spec gives the drive's number
        if isinstance(getattr(params, f.name), (float, ArmDrive))
    ]
    assert sorted(spec.CONTROLLER_FIELDS) == sorted(scalars)
    held = spec.from_dict({**base(), "sim": "mjx", "controller": {"liftoff_hold_max_s": 1.0}})
    assert backend_mjx.controller_params(held.controller).liftoff_hold_max_s == 1.0
    assert backend_mjx.controller_params().liftoff_hold_max_s == params.liftoff_hold_max_s


def test_controller_step_times_that_do_not_fit_are_refused_before_the_folder_is_made(tmp_path):

    for overrides, message in [
        (
            {"landing_tail_s": 0.4},
            "landing_tail_s: must be < the shortest swing, min_step_time_s"
            " - gait.double_support_s = 0.4 s, got 0.4",
        ),
        ({"min_step_time_s": 0.1}, "min_step_time_s: must be > gait.double_support_s = 0.1 s"),
        ({"max_step_time_s": 0.3}, "max_step_time_s: must be >= min_step_time_s = 0.5 s, got 0.3"),
        ({"swing_pelvis_feedback": 1.5}, "swing_pelvis_feedback: must be in [0, 1], got 1.5"),
    ]:
        with pytest.raises(ValueError, match=re.escape(message)):
            ControllerParams.make("full", **overrides)
    ControllerParams.make("full", landing_tail_s=0.39)
    bad = spec.from_dict({**base(), "sim": "mjx", "controller": {"landing_tail_s": 0.45}})
    with pytest.raises(
        ValueError, match=re.escape("controller.landing_tail_s: must be < the shortest swing")
    ):
        engine.run(bad, tmp_path / "run", progress=False)
    assert not (tmp_path / "run").exists()
