"""The package's layers import one way: each subpackage imports only gaitlab modules of its own
or a lower layer, and the paper's math imports neither MuJoCo nor matplotlib."""

import ast
import pathlib
import subprocess
import sys

import pytest

import gaitlab

PACKAGE = pathlib.Path(gaitlab.__file__).parent
# Lowest first; a module may import its own layer and those before it.
LAYERS = (
    "errors",
    "provenance",
    "core",
    "terrain",
    "humanoid",
    "sim",
    "scenarios",
    "sweep",
    "analysis",
    "bench",
    "cli",
)


def _layer(module: str) -> int:
    parts = module.split(".")
    if len(parts) == 2 and parts[1] == "__version__":
        return 0
    if parts[0] != "gaitlab" or len(parts) == 1:
        return len(LAYERS)  # the package root (its curated API) sits above every layer
    return LAYERS.index(parts[1])


def _module_name(path: pathlib.Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def _gaitlab_imports(path: pathlib.Path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "gaitlab":
                yield from (f"gaitlab.{a.name}" for a in node.names)
            elif node.module.startswith("gaitlab."):
                yield node.module
        elif isinstance(node, ast.Import):
            yield from (a.name for a in node.names if a.name.startswith("gaitlab"))


def test_every_module_belongs_to_a_layer():
    for path in PACKAGE.rglob("*.py"):
        name = _module_name(path)
        if name != "gaitlab":
            assert name.split(".")[1] in LAYERS, f"{name}: not in a layer of {LAYERS}"


def test_imports_point_down_the_layers():
    wrong = []
    for path in sorted(PACKAGE.rglob("*.py")):
        name = _module_name(path)
        if name == "gaitlab":
            continue
        for imported in _gaitlab_imports(path):
            if _layer(imported) > _layer(name):
                wrong.append(f"{name} imports {imported}")
    assert not wrong, "\n".join(wrong)


@pytest.mark.slow
def test_the_paper_math_imports_neither_mujoco_nor_matplotlib():
    code = (
        "import sys\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('mujoco', 'matplotlib', 'shapely', 'brax'):\n"
        "            raise ImportError(f'blocked: {name}')\n"
        "sys.meta_path.insert(0, Block())\n"
        "import pkgutil, importlib, gaitlab.core\n"
        "for m in pkgutil.walk_packages(gaitlab.core.__path__, 'gaitlab.core.'):\n"
        "    importlib.import_module(m.name)\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
