"""The package as a user meets it: the curated API, and a wheel that runs outside a checkout."""

import pathlib
import subprocess
import sys
import zipfile

import pytest

import gaitlab

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_every_curated_name_resolves():
    for name in gaitlab.__all__:
        assert getattr(gaitlab, name) is not None, name
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        gaitlab.nope  # noqa: B018


def test_the_checkout_links_are_the_package_data():
    """envs/ and sweeps/ show the files the package ships, not copies that could drift."""
    assert (ROOT / "envs/humanoid.xml").resolve() == (
        ROOT / "gaitlab/humanoid/assets/humanoid.xml"
    ).resolve()
    specs = sorted(p.name for p in (ROOT / "gaitlab/specs").glob("*.toml"))
    assert specs and specs == sorted(p.name for p in (ROOT / "sweeps").glob("*.toml"))
    for name in specs:
        assert (ROOT / "sweeps" / name).resolve() == (ROOT / "gaitlab/specs" / name).resolve()


@pytest.mark.slow
def test_the_wheel_holds_the_assets_and_runs_from_its_installed_location(tmp_path):
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "-q",
            "--no-deps",
            "--no-build-isolation",
            "-w",
            str(tmp_path),
            str(ROOT),
        ],
        check=True,
    )
    (wheel,) = tmp_path.glob("gaitlab-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "gaitlab/humanoid/assets/humanoid.xml" in names
    assert "gaitlab/specs/default.toml" in names and "gaitlab/specs/force-gap.toml" in names
    site = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "-q",
            "--no-deps",
            "--target",
            str(site),
            str(wheel),
        ],
        check=True,
    )
    code = (
        "import gaitlab, pathlib; from gaitlab.humanoid import robot; "
        "from gaitlab.sweep import spec; "
        "assert pathlib.Path(robot.MJCF_PATH).is_relative_to("
        "pathlib.Path(gaitlab.__file__).parent); "
        "print(robot.MASS_KG, spec.load(spec.SPECS_DIR / 'default.toml').sim)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env={"PYTHONPATH": str(site), "JAX_PLATFORMS": "cpu"},
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-1] == "lipm"
