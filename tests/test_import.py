"""What importing costs, and that the package's layers import downwards only, with no circle."""

import subprocess
import sys
from pathlib import Path

import pytest

import toolsub

PACKAGE = Path(toolsub.__file__).parent
ROOT = PACKAGE.parent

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


def test_the_layers_hold():
    """The contracts of pyproject.toml's [tool.importlinter] (import-linter reads every import,
    at module level and inside functions): the library imports neither the experiments, nor
    the studies, nor what runs them; the paper's experiments import no study; each study
    stands alone; the library's own layers point down."""
    out = subprocess.run([str(Path(sys.executable).parent / "lint-imports"), "--config",
                          str(ROOT / "pyproject.toml")], capture_output=True, text=True,
                         cwd=ROOT, timeout=300)
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]
    assert "0 broken" in out.stdout


def package_graph():
    import grimp

    return grimp.build_graph("toolsub", cache_dir=None)


def test_no_two_modules_import_each_other_directly_or_through_others():
    """No circle in the package (imports inside functions count: the cycles that were broken
    hid there)."""
    graph = package_graph()
    modules = sorted(graph.modules)
    index, low, stack, on_stack, circles = {}, {}, [], set(), []

    def visit(module):  # Tarjan's strongly connected components, over grimp's graph
        index[module] = low[module] = len(index)
        stack.append(module)
        on_stack.add(module)
        for imported in graph.find_modules_directly_imported_by(module):
            if imported not in index:
                visit(imported)
                low[module] = min(low[module], low[imported])
            elif imported in on_stack:
                low[module] = min(low[module], index[imported])
        if low[module] == index[module]:
            component = set()
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.add(member)
                if member == module:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for module in modules:
        if module not in index:
            visit(module)
    assert circles == []


def test_the_graph_sees_imports_inside_functions():
    graph = package_graph()
    assert "toolsub.models.networks" in graph.find_modules_directly_imported_by(
        "toolsub.models.dual")  # imported inside fit() only


def test_every_module_is_under_a_contract():
    """A new module of the library must join the contract that keeps it from importing the
    experiments (a module left out of it would be free to)."""
    import tomllib

    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    library = next(c for c in config["contracts"] if c["type"] == "forbidden")["source_modules"]
    covered = tuple(library) + ("toolsub.experiments", "toolsub.studies", "toolsub.runs")
    top = {m for m in package_graph().modules if m.count(".") == 1}
    loose = sorted(m for m in top if not m.startswith(covered) and m != "toolsub._esf"
                   and m != "toolsub.resources")
    assert loose == []


def test_no_module_is_loaded_by_a_name_the_contracts_cannot_see():
    """Every import of a toolsub module is a statement the contracts read; the one exception is
    a user's own modules named in TOOLSUB_METHODS (toolsub.experiments.methods.load_modules).
    machine.py asks third-party packages their version by name."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
            if "import_module(" in line or "__import__(" in line:
                found.append(f"{path.relative_to(PACKAGE)}:{number}")
    assert [f for f in found if not f.startswith(("experiments/methods.py:", "machine.py:"))] \
        == []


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
            "assert callable(DualScorer.fit)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
