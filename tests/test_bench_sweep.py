"""`gaitlab bench sweep`: a spec and its twin on a fixed terrain run on the same cells and
batch, each into a folder of its own, timed per rollout (toy backend, no physics)."""

import json

import pytest
from toy_backend import tiny_spec, toy_registered  # noqa: F401 (a fixture)

from gaitlab.bench import sweep as bench_sweep
from gaitlab.cli import app
from gaitlab.sweep import spec, store

pytestmark = pytest.mark.usefixtures("toy_registered")

FIELD = {"kind": "field", "n_rows": 2, "stones_per_row": 1}


def test_the_twin_changes_the_terrain_and_the_name_alone():
    s = spec.from_dict(
        tiny_spec(
            terrain=FIELD,
            axes={**tiny_spec()["axes"], "push_direction_deg": {"uniform": [-60, 60]}},
        )
    )
    twin = bench_sweep.twin_spec(s, "ditch")
    assert twin.terrain_config == {"kind": "ditch"} and twin.scenario == "tiny-ditch"
    same = {k: v for k, v in s.to_dict().items() if k not in ("terrain", "scenario")}
    assert {k: v for k, v in twin.to_dict().items() if k not in ("terrain", "scenario")} == same


def test_bench_sweep_runs_both_folders_and_writes_the_ratio(tmp_path):
    spec_path = tmp_path / "tiny.toml"
    spec_path.write_text(spec.to_toml(spec.from_dict(tiny_spec(terrain=FIELD))))
    out = tmp_path / "bench.json"
    app.main(["bench", "sweep", "--spec", str(spec_path), "--out", str(out)])
    doc = json.loads(out.read_text())
    first, twin = doc["rows"]
    assert (first["scenario"], twin["scenario"]) == ("tiny", "tiny-ditch")
    assert first["rollouts"] == twin["rollouts"] == 72 and first["batches"] == 5
    assert first["time_per_rollout_vs_twin"] == pytest.approx(
        first["s_per_rollout"] / twin["s_per_rollout"]
    )
    assert "commit" in doc["git"]
    runs = tmp_path / "bench-runs"
    for name in ("tiny", "tiny-ditch"):
        assert (runs / name / store.ROLLOUTS_FILE).exists()
    # Finished folders are read, not run again.
    app.main(["bench", "sweep", "--spec", str(spec_path), "--out", str(out)])
    again = json.loads(out.read_text())["rows"]
    assert [r["read_from_folder"] for r in doc["rows"]] == [False, False]
    assert [r["read_from_folder"] for r in again] == [True, True]


def test_bench_sweep_without_a_spec_is_one_line(capsys):
    with pytest.raises(SystemExit) as e:
        app.main(["bench", "sweep"])
    assert e.value.code == 2
    assert "--spec: bench sweep needs the spec" in capsys.readouterr().err
