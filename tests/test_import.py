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


def test_import_is_light():
    """Importing the package and its readers must not pull in TensorFlow, Keras or h5py."""
    code = ("import sys, toolsub, toolsub.datasets, toolsub.io, toolsub.actions, "
            "toolsub.published, toolsub.fetch, toolsub.cli, toolsub.models, toolsub.features.esf, "
            "toolsub.features.superquadrics, toolsub.models.superquadric; "
            "print(sorted(m for m in ('tensorflow', 'keras', 'h5py', 'matplotlib') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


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
