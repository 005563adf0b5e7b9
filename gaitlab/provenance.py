"""Where a result came from: the git commit and whether the code differs from it, the package
versions, and the host; written into every manifest."""

from __future__ import annotations

import importlib.metadata
import os
import pathlib
import platform
import subprocess


def cpu_name() -> str:
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.machine()


PACKAGES = (
    "gaitlab",
    "jax",
    "jaxlib",
    "numpy",
    "mujoco",
    "mujoco-mjx",
    "brax",
    "flax",
    "shapely",
    "matplotlib",
    "tqdm",
)  # what manifests and `gaitlab info` report


def package_versions(names=PACKAGES) -> dict:
    """{name: installed version, or None where it is not installed}, for manifests; gaitlab
    run from a source tree on PYTHONPATH (not installed, as on the GPU machine) reports its
    own __version__."""
    from gaitlab import __version__

    out = {}
    for name in names:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = __version__ if name == "gaitlab" else None
    return out


def git_state(package: pathlib.Path | None = None) -> dict:
    """{"commit", "dirty"} of the checkout gaitlab runs from (or of package's), for manifests:
    HEAD, and whether its code (gaitlab/, envs/, pyproject.toml) differs from HEAD or has
    untracked files (results and specs do not count: a results folder is rewritten before its
    manifest). The environment variable GAITLAB_COMMIT, where set, names the commit instead
    (dirty None: not known), for a copy of a checkout without its git history; both None
    outside a git checkout without it (e.g. an installed package)."""
    if os.environ.get("GAITLAB_COMMIT"):
        return {"commit": os.environ["GAITLAB_COMMIT"], "dirty": None}
    package = pathlib.Path(__file__).resolve().parent if package is None else package
    root = package.parent

    def git(*args):
        return subprocess.run(
            ["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10, check=True
        ).stdout.strip()

    try:
        code = [str(p) for p in (package, root / "envs", root / "pyproject.toml") if p.exists()]
        return {
            "commit": git("rev-parse", "HEAD"),
            "dirty": bool(git("status", "--porcelain", "--", *code)),
        }
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}
