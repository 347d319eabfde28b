"""Which code made a result: a fingerprint of the source an experiment runs.

>>> code_fingerprint("toolsub.experiments.shape_cells")     # '3f1c...': 16 hex digits
>>> modules_used("toolsub.experiments.shape_cells")         # the toolsub modules it reaches

The fingerprint hashes every toolsub module that the given modules import, directly or through
others (every ``import`` statement counts, those inside functions too), and the package's data
files (the action table, the committed sets). A module is hashed as its syntax tree without
docstrings, so a comment, a docstring or a reformatting leaves the fingerprint alone while any
change of code, however small, changes it. Modules an experiment never reaches (the command
line, the report, the readers of other formats) do not count, so editing them serves the
cached cells still.

Cell keys include the fingerprint of the module holding the cell's work function, so a change
to training, pairing, features or scoring recomputes exactly the cells it can affect;
``run.json`` records the fingerprint of the whole driver, and ``make report`` refuses results
that the code beside them did not make.
"""

from __future__ import annotations

import ast
import hashlib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import toolsub

PACKAGE = "toolsub"


@dataclass(frozen=True)
class ExperimentCode:
    """The code of one experiment: the module of its cells' work functions, its driver, and a
    version constant bumped when a result's meaning changes without its code doing so.

    >>> CODE = ExperimentCode(cells_module="toolsub.experiments.shape_cells", driver_module=__name__, version=2)
    >>> CODE.cells()      # part of every cell's key
    >>> CODE.driver()     # recorded in run.json, checked by the report
    """

    #: The module of the cell functions, or several (a study's cells run the paper's cell
    #: functions on methods and features its own modules define).
    cells_module: str | tuple[str, ...]
    driver_module: str
    version: int

    def cells(self) -> str:
        modules = (self.cells_module,) if isinstance(self.cells_module, str) \
            else tuple(self.cells_module)
        return code_fingerprint(*modules, version=self.version)

    def driver(self) -> str:
        return code_fingerprint(self.driver_module, version=self.version)


def package_root() -> Path:
    """The folder holding the ``toolsub`` package's sources."""
    return Path(toolsub.__file__).resolve().parent


def code_fingerprint(*modules: str, root: Path | None = None, version: int | str = "") -> str:
    """16 hex digits identifying the code that ``modules`` run (and ``version``, a constant an
    experiment bumps when its meaning changes without its code doing so)."""
    root = Path(root) if root is not None else package_root()
    return _fingerprint(tuple(sorted(modules)), root, str(version), _stamp(root))


def _stamp(root: Path) -> tuple:
    """Size and modification time of every file under ``root``: a cached fingerprint is
    reused only while no file changed."""
    return tuple((str(p), p.stat().st_mtime_ns, p.stat().st_size)
                 for p in sorted(root.rglob("*")) if p.is_file() and "__pycache__" not in p.parts)


@lru_cache(maxsize=64)
def _fingerprint(modules: tuple[str, ...], root: Path, version: str, stamp: tuple) -> str:
    digest = hashlib.sha256(f"version {version}\n".encode())
    for name in sorted(_closure(modules, root)):
        digest.update(f"module {name}\n".encode())
        digest.update(_normalised_source(_module_file(name, root)).encode())
    for path in sorted((root / "resources").glob("*")):
        if path.is_file() and path.suffix != ".py":
            digest.update(f"resource {path.name}\n".encode())
            digest.update(path.read_bytes())
    native = root.parent / "src" / "esf"  # the C++ sources, in a checkout
    for path in sorted(native.glob("*")) if native.is_dir() else ():
        if path.is_file():
            digest.update(f"native {path.name}\n".encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def modules_used(*modules: str, root: Path | None = None) -> list[str]:
    """The toolsub modules ``modules`` reach through their imports, sorted."""
    return sorted(_closure(tuple(modules), Path(root) if root else package_root()))


def _closure(start: tuple[str, ...], root: Path) -> set[str]:
    seen: set[str] = set()
    todo = list(start)
    while todo:
        name = todo.pop()
        if name in seen or _module_file(name, root) is None:
            continue
        seen.add(name)
        parts = name.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts))]  # parent packages run too
        todo += _imports(name, root)
    return seen


def _module_file(name: str, root: Path) -> Path | None:
    if name != PACKAGE and not name.startswith(PACKAGE + "."):
        return None
    relative = Path(*name.split(".")[1:])
    for candidate in (root / relative.with_suffix(".py") if relative.parts else None,
                      root / relative / "__init__.py"):
        if candidate is not None and candidate.is_file():
            return candidate
    return None


def _imports(name: str, root: Path) -> list[str]:
    path = _module_file(name, root)
    return list(_imports_of(name, path, *_file_stamp(path)))


@lru_cache(maxsize=1024)
def _imports_of(name: str, path: Path, mtime_ns: int, size: int) -> tuple[str, ...]:
    """The modules ``name`` (its file ``path``) imports, walked once per version of the file:
    a driver fingerprints several module sets that share most of their modules."""
    tree = _parsed(path, mtime_ns, size)
    is_package = path.name == "__init__.py"
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _absolute(node, name, is_package)
            if base is None:
                continue
            found.append(base)
            # ``from toolsub import datasets`` imports a module; ``from x import func`` not:
            # a name that is no module resolves to nothing and is skipped.
            found += [f"{base}.{alias.name}" for alias in node.names]
    return tuple(found)


def _absolute(node: ast.ImportFrom, importer: str, is_package: bool) -> str | None:
    if node.level == 0:
        return node.module
    parts = importer.split(".")
    base = parts if is_package else parts[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else [])) or None


def _file_stamp(path: Path) -> tuple[int, int]:
    stat = path.stat()
    return stat.st_mtime_ns, stat.st_size


@lru_cache(maxsize=1024)
def _parsed(path: Path, mtime_ns: int, size: int) -> ast.Module:
    """A module's syntax tree, parsed once per version of the file."""
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def _normalised_source(path: Path) -> str:
    return _normalised(path, *_file_stamp(path))


@lru_cache(maxsize=1024)
def _normalised(path: Path, mtime_ns: int, size: int) -> str:
    """The module's syntax tree without docstrings (comments and layout are gone already)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and \
                    isinstance(body[0].value, ast.Constant) and \
                    isinstance(body[0].value.value, str):
                node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree, annotate_fields=False)
