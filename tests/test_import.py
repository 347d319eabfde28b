"""What importing costs, and that the package's layers import downwards only (no cycles)."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import toolsub

PACKAGE = Path(toolsub.__file__).parent

# Module (or folder of modules) -> toolsub modules it must never import, at the top or inside a
# function: each layer sees only the layers below it (the layers are drawn in the README:
# readers -> features -> scorers -> tool model -> model set -> release -> ranking).
FORBIDDEN = {
    "models": ("toolsub.published", "toolsub.modelset", "toolsub.toolmodel",
               "toolsub.substitution", "toolsub.cli", "toolsub.experiments"),
    "toolmodel.py": ("toolsub.published", "toolsub.modelset", "toolsub.substitution",
                     "toolsub.cli", "toolsub.experiments"),
    "modelset.py": ("toolsub.published", "toolsub.substitution", "toolsub.cli",
                    "toolsub.experiments"),
    "features": ("toolsub.published", "toolsub.modelset", "toolsub.toolmodel",
                 "toolsub.models"),
    "io": ("toolsub.published", "toolsub.modelset", "toolsub.toolmodel", "toolsub.models",
           "toolsub.features"),
}


HEAVY = ("tensorflow", "keras", "h5py", "matplotlib")


def heavy_modules_after(code: str) -> list[str]:
    """The modules of :data:`HEAVY` that a fresh interpreter has loaded after ``code``."""
    script = f"{code}\nimport sys\nprint(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout.split()


def test_import_is_light():
    """Importing the package and its readers must not pull in TensorFlow, Keras or h5py."""
    assert heavy_modules_after(
        "import toolsub, toolsub.datasets, toolsub.io, toolsub.actions, toolsub.published, "
        "toolsub.fetch, toolsub.cli, toolsub.models, toolsub.features.esf, "
        "toolsub.features.superquadrics, toolsub.models.superquadric") == []


def test_a_worker_of_another_backend_than_loky_imports_no_tensorflow_for_a_cell():
    """A worker runs a cell that needs no network without importing TensorFlow (8 s of CPU)
    unless its backend is loky (whose memory watch wants it first: tests/test_runner.py)."""
    assert heavy_modules_after(
        "from toolsub.experiments.runner import Cell, _call\n"
        "index, out = _call(lambda c: c.params['x'] ** 2, Cell('toy', 'square', {'x': 3}), 7)\n"
        "assert (index, out) == (7, 9)") == []


def imported_modules(path: Path) -> set[str]:
    """Every toolsub module that ``path`` imports, wherever the import statement sits (the
    cycle this guards against hid in function bodies)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path}: a relative import (the layer check reads names)"
            found.add(node.module)
            # "from toolsub import published" imports the module toolsub.published.
            found.update(f"{node.module}.{alias.name}" for alias in node.names)
    return {name for name in found if name.split(".")[0] == "toolsub"}


def layer_files(part: str) -> list[Path]:
    target = PACKAGE / part
    return sorted(target.rglob("*.py")) if target.is_dir() else [target]


@pytest.mark.parametrize("part", FORBIDDEN)
def test_layers_import_downwards_only(part):
    for path in layer_files(part):
        wrong = sorted(name for name in imported_modules(path)
                       if any(name == bad or name.startswith(bad + ".")
                              for bad in FORBIDDEN[part]))
        assert not wrong, f"{path.relative_to(PACKAGE)} imports {wrong}"


def test_the_layer_check_sees_imports_inside_functions():
    found = imported_modules(PACKAGE / "models" / "dual.py")
    assert "toolsub.models.networks" in found  # imported inside fit() only


@pytest.mark.parametrize("first", ["toolsub.models.dual", "toolsub.toolmodel",
                                   "toolsub.modelset", "toolsub.published",
                                   "toolsub.substitution", "toolsub.cli"])
def test_each_layer_imports_first_in_a_fresh_process(first):
    """A cycle fails only for some first module: import each layer before anything else, then
    use what the cycle used to hide (the release as a model set and as a scorer)."""
    code = (f"import {first}\n"
            "from toolsub import published\n"
            "assert callable(published.model_set) and callable(published.load)\n"
            "from toolsub.models import DualScorer\n"
            "assert not hasattr(DualScorer, 'from_published')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
