"""The `gaitlab terrain` figure: names and TOML specs in, an image out, clear errors."""

import pytest

from gaitlab.analysis import terrain_figure
from gaitlab.cli import app as cli


@pytest.mark.slow
def test_figure_from_a_name_and_from_a_toml_spec(tmp_path):
    out = tmp_path / "merged.png"
    cli.main(["terrain", "merged", "--out", str(out)])
    assert out.stat().st_size > 10_000
    spec = tmp_path / "spec.toml"
    spec.write_text('[terrain]\nkind = "field"\ngap_width_m = 0.1\nn_rows = 2\n')
    out2 = tmp_path / "field.png"
    cli.main(
        [
            "terrain",
            str(spec),
            "--out",
            str(out2),
            "--seed",
            "3",
            "--swing",
            "right",
            "--support",
            "0",
            "0.1",
            "0",
        ]
    )
    assert out2.stat().st_size > 10_000


def test_unknown_name_and_missing_table_are_named(tmp_path):
    with pytest.raises(ValueError, match="neither a layout kind"):
        terrain_figure.load_layout("maze", seed=0)
    spec = tmp_path / "spec.toml"
    spec.write_text("[sweep]\nseed = 1\n")
    with pytest.raises(ValueError, match=r"has no \[terrain\] table"):
        terrain_figure.load_layout(str(spec), seed=0)
