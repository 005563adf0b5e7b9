"""Every study script under sweeps/studies runs as it stands: `--help` exits 0 with its usage
(a smoke test of its imports and arguments against the current package)."""

import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
SCRIPTS = sorted((ROOT / "sweeps" / "studies").glob("*/*.py"))


def test_there_are_studies():
    assert len(SCRIPTS) >= 4


@pytest.mark.slow
@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_study_script_answers_help(script):
    out = subprocess.run(
        [sys.executable, str(script), "--help"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "MUJOCO_GL": "disable"},
    )
    assert out.returncode == 0, out.stderr[-2000:]
    # mujoco.mjx prints a note on stdout when the optional warp package is missing
    assert any(line.startswith("usage:") for line in out.stdout.splitlines()), out.stdout[-2000:]
