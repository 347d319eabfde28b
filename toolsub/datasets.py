"""The paper's data sets by name, read from ``data/`` (filled by ``make data``).

>>> from toolsub import datasets
>>> train = datasets.shape_train("cut")           # EsfTable: objects, features (121, 640), labels
>>> test = datasets.shape_test("cut")             # the 30 experiment-1 objects, labelled for cut
>>> scans = datasets.material_test()              # the 58 SCiO readings of experiment 2
>>> real = datasets.real_objects()                # the 30 real objects of experiment 3

This is the only module that knows where files live. The data folder is ``$TOOLSUB_DATA_DIR``
if set, else ``data/`` of the source checkout the package runs from, else ``./data``. Functions
raise :class:`~toolsub.errors.MissingDataError` (saying to run ``make data``) when a file is
absent, and :class:`~toolsub.errors.UnknownActionError` for an unknown action.

A data set of one's own clouds needs no ESF tables: with ``point_clouds/<FOLDER>/*.ply`` and a
labels table ``shape_labels.csv`` (``name,action,split,label``; data/README.md), the shape
tables whose files are absent are computed from the clouds (:func:`shape_table_from_clouds`,
ESF cached by cloud content); tables that are there are read as they are.
"""

from __future__ import annotations

import os
import sys
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

from toolsub.actions import ActionTable, default_table, load_action_table
from toolsub.errors import DataFormatError, DataProblems, MissingDataError, UnknownActionError
from toolsub.features.steps import RELEASED_ESF
from toolsub.io.esf_csv import EsfTable, read_esf_csv
from toolsub.io.files import file_version
from toolsub.io.names import name_problem
from toolsub.io.scio import ScioReadings, read_scio
from toolsub.io.records import read_records
from toolsub.io.text import read_commented_csv

from toolsub.actions import MODALITIES  # defined once, in the ground layer


@lru_cache(maxsize=1)
def project_root() -> Path | None:
    """The source checkout this package runs from, or None for an installed copy (looked up
    once: :func:`data_root` asks on every read, thousands of times a run)."""
    root = Path(__file__).resolve().parent.parent
    return root if (root / "pyproject.toml").is_file() else None


_root_override: Path | None = None


@contextmanager
def using_data_root(path: str | os.PathLike):
    """Within the ``with`` block, read (and convert) data under ``path`` instead."""
    global _root_override
    previous, _root_override = _root_override, Path(path)
    try:
        yield _root_override
    finally:
        _root_override = previous


def data_root() -> Path:
    """Where the data lives: ``$TOOLSUB_DATA_DIR``, else ``<checkout>/data``, else ``./data``
    (or the folder of an enclosing :func:`using_data_root`)."""
    if _root_override is not None:
        return _root_override
    if os.environ.get("TOOLSUB_DATA_DIR"):
        return Path(os.environ["TOOLSUB_DATA_DIR"])
    root = project_root()
    return (root if root is not None else Path.cwd()) / "data"


def present(path: str | os.PathLike) -> bool:
    """Whether the data set holds ``path`` at all: a file, a folder, or a link, even one to
    nothing (which its reader then names as such, rather than taking the file for absent)."""
    return os.path.lexists(path)


def data_file(relative: str | os.PathLike) -> Path:
    """``data_root() / relative``, checked to exist."""
    path = data_root() / relative
    if not present(path):
        raise MissingDataError(f"{path} is missing: run `make data` (or `toolsub data`) to "
                               f"fetch the released data into {data_root()}")
    return path


# --- actions ----------------------------------------------------------------------------------

#: A data set's own actions and materials (optional; the format of the package's
#: ``action_materials.csv``): where present it replaces the paper's table for everything run
#: on the folder.
ACTIONS_FILE = "actions.csv"


def action_table() -> ActionTable:
    """The action x material table of the data set: its ``actions.csv`` when it has one, else
    the paper's (:func:`toolsub.actions.default_table`). Experiments, their statistics and
    tables iterate over its actions, in its order."""
    if _PINNED_TABLE:
        return _PINNED_TABLE[-1]
    path = data_root() / ACTIONS_FILE
    if not present(path):
        return default_table()
    try:
        stamp = path.stat().st_mtime_ns
    except OSError:         # a link to nothing, say: the reader names the problem
        stamp = -1
    return _action_table(str(path), stamp)


#: Tables pinned by :func:`using_action_table` (innermost last).
_PINNED_TABLE: list[ActionTable] = []


@contextmanager
def using_action_table(table: ActionTable):
    """Within the block, :func:`action_table` is ``table``: the data check reads every other
    file against the actions that ``actions.csv``'s readable lines name, even where some of
    its lines are wrong (each of those is a problem of its own)."""
    _PINNED_TABLE.append(table)
    try:
        yield table
    finally:
        _PINNED_TABLE.pop()


@lru_cache(maxsize=8)
def _action_table(path: str, stamp: int) -> ActionTable:
    # Cached per file and modification time: read once, read again when edited.
    return load_action_table(path)


def check_action(action: str) -> str:
    """``action`` normalised, or an UnknownActionError naming the data set's actions."""
    return action_table().check(action)


# --- shapes (experiment 1) ---------------------------------------------------------------------
#
# A data set holds the shape tables either as the authors' ESF CSV files (shape_data/, the test
# tables) or as clouds and one labels table, ``shape_labels.csv``: where a table's file is absent
# and the labels table is there, the same table is computed from the clouds
# (:func:`shape_table_from_clouds`). The tables returned are the same in both cases.

#: The labels table of a data set made of clouds (columns ``name,action,split,label``; see
#: ``data/README.md``).
SHAPE_LABELS = "shape_labels.csv"
#: Rows of the labels table: training objects, test objects, optional anchor examples.
SPLITS = ("train", "test", "anchor")
#: The ESF of the tables computed from clouds: the authors' (cached by cloud content,
#: :func:`~toolsub.features.cache.cached_esf`).
CLOUD_ESF = RELEASED_ESF


def shape_train(action: str, *, clean: bool = False) -> EsfTable:
    """The authors' labelled ESF training table for ``action`` (Label 1 = the shape suits it).

    ``clean=True`` drops the experiment-1 test objects that the released table contains (for
    ``hit``: rake_16, scoop_25, scoop_65): the leakage-free protocol.
    """
    action = check_action(action)
    table = _shape_table(f"shape_data/{action}/esf_{action}_train.csv", "train", action)
    return _without_test_objects(table) if clean else table


def shape_test(action: str) -> EsfTable:
    """The 30 experiment-1 test objects, labelled for ``action`` (same rows for every action)."""
    action = check_action(action)
    return _shape_table(f"shape_data/{action}/esf_{action}_test.csv", "test", action)


def shape_anchor_examples(action: str, *, suitable: bool = True, clean: bool = False
                          ) -> EsfTable:
    """The examples the authors embedded for ``action``'s anchor (``suitable=False``: the
    unsuitable ones). ``clean=True`` drops experiment-1 test objects (poke and scoop hold some)."""
    action = check_action(action)
    suffix = "" if suitable else "_bad"
    table = _shape_table(f"shape_data/{action}/esf_{action}_embeddings{suffix}.csv",
                         "anchor" if suitable else "anchor_bad", action)
    return _without_test_objects(table) if clean else table


def test_object_names() -> frozenset[str]:
    """File names (``flip_30.ply``, ...) of the 30 experiment-1 test objects."""
    return _test_object_names(data_root())


@lru_cache(maxsize=4)
def _test_object_names(root: Path) -> frozenset[str]:
    # Cached per data folder: the clean-protocol filters ask for it on every call.
    if not present(root / "shape_synthetic_test.csv") and present(root / SHAPE_LABELS):
        return frozenset(r.name for r in shape_labels() if r.split == "test")
    return frozenset(read_esf_csv(data_file("shape_synthetic_test.csv")).objects)


def shape_test_objects() -> EsfTable:
    """The 30 experiment-1 test objects, unlabelled (``shape_synthetic_test.csv``)."""
    return _shape_table("shape_synthetic_test.csv", "test", None)


def _without_test_objects(table: EsfTable) -> EsfTable:
    keep = [i for i, name in enumerate(table.objects) if name not in test_object_names()]
    return table.subset(keep)


def read_esf_table(path: Path) -> EsfTable:
    """The ESF table file at ``path``, parsed once per version of the file
    (:func:`~toolsub.io.files.file_version`) and handed out as a copy: a study reads each action's
    training table once per method and fold (over a hundred parses of the same files,
    seconds each run)."""
    table = _parsed_esf_table(file_version(path))
    return EsfTable(objects=list(table.objects), features=table.features.copy(),
                    labels=None if table.labels is None else table.labels.copy())


@lru_cache(maxsize=64)
def _parsed_esf_table(version: tuple) -> EsfTable:
    return read_esf_csv(version[0])


def _shape_table(relative: str, split: str, action: str | None) -> EsfTable:
    """The ESF table file ``relative`` when the data set has it; else, when it has a labels
    table, the same table computed from the clouds; else a MissingDataError saying both ways."""
    root = data_root()
    if present(root / relative):
        return read_esf_table(root / relative)
    if present(root / SHAPE_LABELS):
        return shape_table_from_clouds(split, action)
    raise MissingDataError(
        f"{root / relative} is missing: run `make data` (or `toolsub data`) to fetch the "
        f"released data into {root}, or, for a data set of your own clouds, write "
        f"{root / SHAPE_LABELS} (columns name,action,split,label) next to point_clouds/ and "
        f"the ESF tables are computed from the clouds (data/README.md, \"Your own clouds\")")


@dataclass(frozen=True)
class ShapeLabel:
    """One row of ``shape_labels.csv``: cloud ``name`` is a ``split`` object for ``action``
    with ``label`` (1 = suitable); ``line`` is its line in the file."""

    name: str
    action: str
    split: str
    label: int
    line: int


def shape_labels() -> list[ShapeLabel]:
    """The rows of the data set's ``shape_labels.csv``, checked: a :class:`~toolsub.errors.
    DataProblems` lists every problem of the table at once (see :func:`read_shape_labels`)."""
    labels, problems = read_shape_labels(data_file(SHAPE_LABELS))
    if problems:
        raise DataProblems(problems)
    return labels


def read_shape_labels(path: Path) -> tuple[list[ShapeLabel], list[DataFormatError]]:
    """``(rows, problems)`` of a ``shape_labels.csv``: the rows that are right and every
    problem of the others, each a DataFormatError naming its line and column (none for a
    table that is right; no rows when the file itself cannot be read as a table).

    Columns (any order, more allowed): ``name`` (a cloud's file name, ``cut_1.ply``),
    ``action``, ``split`` (``train``, ``test`` or ``anchor``) and ``label`` (0 or 1). Every
    test object must be labelled for every action that has test rows.
    """
    needed = ("name", "action", "split", "label")
    records, problems = read_records(path, needed)
    labels, seen = [], {}
    for record in records:
        lineno = record.line
        row_problems = []
        name, action, split, label = (record[c] for c in needed)
        problem = name_problem(name, "cloud")
        if problem is None and not name.lower().endswith(".ply"):
            problem = (f"{name!r} is not a cloud's file name (like cut_1.ply, in "
                       f"point_clouds/<FOLDER>/)")
        if problem:
            row_problems.append(DataFormatError(path, problem, line=lineno, field="name"))
        try:
            action = check_action(action)
        except UnknownActionError as exc:
            row_problems.append(DataFormatError(path, str(exc), line=lineno, field="action"))
        split = split.lower()
        if split not in SPLITS:
            row_problems.append(DataFormatError(
                path, f"split must be one of {', '.join(SPLITS)}, not {split!r}", line=lineno,
                field="split"))
        if label not in ("0", "1"):
            row_problems.append(DataFormatError(path, f"label must be 0 or 1, not {label!r}",
                                                line=lineno, field="label"))
        if row_problems:
            problems += row_problems
            continue
        key = (name, action, split)
        if key in seen:
            problems.append(DataFormatError(path, f"{name} is a {split} object for {action} "
                                                  f"twice (also line {seen[key]})",
                                            line=lineno))
            continue
        seen[key] = lineno
        labels.append(ShapeLabel(name, action, split, int(label), lineno))
    if labels:      # else the file's own problems say why no row could be read
        problems += _label_shortfalls(path, labels)
    tests = {}
    for r in labels:
        if r.split == "test":
            tests.setdefault(r.action, set()).add(r.name)
    every = set().union(*tests.values())
    for action, names in tests.items():
        if names != every:
            problems.append(DataFormatError(
                path, f"test objects {', '.join(sorted(every - names))} have no row for "
                      f"action {action}: every test object needs a label for every action (the "
                      f"actions are tested on the same objects)"))
    return labels, problems


def _label_shortfalls(path: Path, labels: list[ShapeLabel]) -> list[DataFormatError]:
    """Per action of the action table whose train rows lack a label (none at all, or only
    suitable or only unsuitable shapes): experiment 1 cannot train its scorer."""
    out = []
    for action in action_table().actions:
        have = {r.label for r in labels if r.action == action and r.split == "train"}
        if have != {0, 1}:
            what = "no train rows" if not have else \
                f"train rows labelled {have.pop()} only"
            out.append(DataFormatError(path, f"action {action}: {what}; experiment 1 trains "
                                             f"each action on train rows of both labels (1: "
                                             f"suits, 0: does not): add them, or remove the "
                                             f"action from actions.csv", field="action"))
    return out


def shape_table_from_clouds(split: str, action: str | None = None) -> EsfTable:
    """A shape table computed from the clouds that ``shape_labels.csv`` names.

    ``split`` is ``"train"`` or ``"test"`` (labelled for ``action``; ``action=None``: the test
    objects unlabelled, as ``shape_synthetic_test.csv``), ``"anchor"`` or ``"anchor_bad"``
    (the action's ``anchor`` rows labelled 1, resp. 0; without anchor rows, its training rows
    labelled 1, resp. 0). Rows keep the labels table's order; each cloud's ESF is
    :data:`CLOUD_ESF`, computed once and cached by the cloud's content.
    """
    labels = shape_labels()
    path = data_root() / SHAPE_LABELS
    if split in ("anchor", "anchor_bad"):
        wanted = int(split == "anchor")
        rows = [r for r in labels if r.action == action and r.split == "anchor"] or \
            [r for r in labels if r.action == action and r.split == "train"]
        rows = [r for r in rows if r.label == wanted]
    elif split == "test":
        # One order for every action's test table: the test objects' first appearance.
        order = {}
        for r in labels:
            if r.split == "test":
                order.setdefault(r.name, r)
        position = {name: i for i, name in enumerate(order)}
        rows = list(order.values()) if action is None else sorted(
            (r for r in labels if r.action == action and r.split == "test"),
            key=lambda r: position[r.name])
    elif split == "train":
        rows = [r for r in labels if r.action == action and r.split == "train"]
    else:
        raise ValueError(f"split must be train, test, anchor or anchor_bad, not {split!r}")
    if not rows:
        kind = {"anchor_bad": "anchor"}.get(split, split)
        what = f"{kind} rows" + (f" for action {action}" if action else "") + \
            (" labelled 0" if split == "anchor_bad" else "")
        raise MissingDataError(f"{path} has no {what}: add rows name,{action or '<action>'},"
                               f"{kind},<label> (data/README.md)")
    names = [r.name for r in rows]
    features = _esf_of_clouds(names, {r.name: r.line for r in rows})
    return EsfTable(objects=names, features=features,
                    labels=None if action is None else np.array([r.label for r in rows],
                                                                dtype=np.int64))


def _esf_of_clouds(names: list[str], lines: dict[str, int]) -> np.ndarray:
    """(n, 640) :data:`CLOUD_ESF` rows of the named clouds, from the ESF cache where it can."""
    from toolsub.features.cache import cached_esf

    paths, missing = [], []
    for name in names:
        found = find_cloud(name)
        paths.append(found)
        if found is None:
            missing.append(name)
    if missing:
        shown = "; ".join(f"{data_root() / expected_cloud_path(n)} (line {lines[n]})"
                          for n in missing[:5])
        more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        count = f"{len(missing)} clouds" if len(missing) > 1 else "a cloud"
        raise MissingDataError(
            f"{count} named in {data_root() / SHAPE_LABELS} missing: "
            f"{shown}{more}. Put each under point_clouds/<FOLDER>/ (any folder; the name's "
            f"prefix before '_' in capitals is looked in first), or remove its rows from "
            f"{SHAPE_LABELS}")
    return cached_esf(paths, CLOUD_ESF, progress=sys.stderr.isatty())


def expected_cloud_path(name: str) -> str:
    """Where the authors' layout puts cloud ``name``: ``point_clouds/<PREFIX>/<name>``."""
    return f"point_clouds/{name.split('_')[0].upper()}/{name}"


def find_cloud(name: str) -> Path | None:
    """``point_clouds/<PREFIX>/<name>`` (the authors' rule), else the one folder of
    ``point_clouds/`` that holds ``name``; None when none does (a DataFormatError when two
    folders do)."""
    root = data_root()
    first = root / expected_cloud_path(name)
    folders = root / "point_clouds"
    found = sorted((p / name for p in folders.iterdir()
                    if p.is_dir() and present(p / name)), key=lambda p: p != first) \
        if folders.is_dir() else []
    if len(found) > 1:
        raise DataFormatError(found[1], f"two clouds are named {name} ({found[0]} too): "
                                        f"rename one, cloud names must be unique")
    return found[0] if found else None


def cloud_path(name: str) -> Path:
    """Path of a synthetic tool's cloud by file name, e.g. ``cut_1.ply`` (training or test):
    ``point_clouds/<PREFIX>/<name>`` (the prefix before ``_``, in capitals), else the one
    folder of ``point_clouds/`` that holds it."""
    found = find_cloud(name)
    return found if found is not None else data_file(expected_cloud_path(name))


def training_cloud_paths(action: str | None = None) -> list[Path]:
    """Clouds under ``point_clouds/<ACTION>/`` (all actions when None), sorted by name."""
    folders = [check_action(action)] if action is not None else list(_cloud_folders())
    files = (p for a in folders for p in data_file(f"point_clouds/{a.upper()}").glob("*.ply"))
    return sorted(files, key=lambda p: (p.parent.name, p.name))


def _cloud_folders() -> list[str]:
    return sorted(p.name.lower() for p in data_file("point_clouds").iterdir() if p.is_dir())


# --- materials (experiment 2) ------------------------------------------------------------------

# A data set holds its readings either as the authors' SCiO exports or as two plain tables of
# its own: ``spectra.csv`` (a row per reading, a column per wavelength) and
# ``material_labels.csv`` (each reading's material and split). Where the labels table is there,
# experiment 2 trains on its train readings and tests on its test readings.

#: The data set's own spectra (``reading,<nm>,<nm>,...``; :mod:`toolsub.io.spectra_table`):
#: the readings of ``material_labels.csv`` and ``real_objects.csv``.
SPECTRA_TABLE = "spectra.csv"
#: The data set's own material labels (``reading,material,split[,object]``;
#: :mod:`toolsub.own_tables`).
MATERIAL_LABELS = "material_labels.csv"
#: The data set's own real objects (``name,cloud,reading,actions[,material]``).
REAL_OBJECTS = "real_objects.csv"


def has_own_readings() -> bool:
    """Whether the data set labels readings of its own (``material_labels.csv``)."""
    return present(data_root() / MATERIAL_LABELS)


def has_own_real_objects() -> bool:
    """Whether the data set brings real objects of its own (``real_objects.csv``)."""
    return present(data_root() / REAL_OBJECTS)


def own_spectra():
    """The data set's ``spectra.csv`` as a :class:`~toolsub.io.spectra_table.SpectraTable`
    (every problem of the file at once in a :class:`~toolsub.errors.DataProblems`)."""
    table, problems = read_own_spectra()
    if problems:
        raise DataProblems(problems)
    return table


def read_own_spectra():
    """``(table, problems)`` of the data set's ``spectra.csv`` (read once per modification;
    no table, and the problem that says so, when the file is missing)."""
    path = data_root() / SPECTRA_TABLE
    if not present(path):
        return None, [DataFormatError(path, f"missing: {MATERIAL_LABELS} and {REAL_OBJECTS} "
                                            f"name readings of it; write it (a row per reading: "
                                            f"reading,<nm>,<nm>,...; docs/own-data.md)")]
    try:
        stamp = path.stat().st_mtime_ns
    except OSError:         # a link to nothing, say: the reader names the problem
        stamp = -1
    return _spectra_table(str(path), stamp)


def _with_spectra(rows, problems):
    """``rows``, or a DataProblems of the spectra table's problems and ``problems``."""
    spectra_problems = read_own_spectra()[1]
    if spectra_problems or problems:
        raise DataProblems(spectra_problems + problems)
    return rows


@lru_cache(maxsize=4)
def _spectra_table(path: str, stamp: int):
    from toolsub.io.spectra_table import read_spectra_table

    return read_spectra_table(path)


def material_labels():
    """The rows of the data set's ``material_labels.csv``, checked against ``spectra.csv`` and
    the action table (a DataProblems lists every problem of both files)."""
    return _with_spectra(*read_own_material_labels())


def read_own_material_labels():
    """``(rows, problems)`` of ``material_labels.csv`` alone (the spectra table's own problems
    are :func:`read_own_spectra`'s)."""
    from toolsub.own_tables import read_material_labels

    spectra = read_own_spectra()[0]
    return read_material_labels(data_file(MATERIAL_LABELS), spectra, action_table())


def own_readings(split: str) -> ScioReadings:
    """The data set's own ``split`` readings (``train`` or ``test``), in the labels table's
    order. ``objects`` names what a split must keep whole: the object of each training reading
    (grouped in fits), the reading itself for a test reading (one scored item each)."""
    rows = [r for r in material_labels() if r.split == split]
    spectra = own_spectra()
    return ScioReadings(objects=[r.object if split == "train" else r.reading for r in rows],
                        materials=[r.material for r in rows],
                        spectra=spectra.rows([r.reading for r in rows]),
                        wavelengths=spectra.wavelengths)


def material_grid() -> np.ndarray:
    """The wavelength grid experiment 2's material scorers train on, so the grid the readings
    they score must have: the data set's own spectra table's, else the SCiO's (the authors'
    readings and SMM50)."""
    from toolsub.features.steps import SCIO_WAVELENGTHS

    return own_spectra().wavelengths if has_own_readings() else SCIO_WAVELENGTHS


def material_test() -> ScioReadings:
    """The test readings of experiment 2: the data set's own (``material_labels.csv``), else
    the authors' 58 SCiO readings of unseen objects."""
    if has_own_readings():
        return own_readings("test")
    return read_scio(data_file("material_synthetic_test.csv"))


def everyday_materials() -> ScioReadings:
    """The 360 readings of everyday objects (foam, plastic, ceramic, skin) the authors released;
    the paper added its 14 foam objects to SMM50 for training."""
    return read_scio(data_file("material_data/scio_everyday_objects_expanded.csv"))


class MaterialDataWarning(UserWarning):
    """The paper's material training data (SMM50) is not here; something else is used."""


SMM50_MISSING = (
    "SMM50, the paper's material training set, is not in data/smm50/ (it is not part of the "
    "authors' release and cannot be fetched here). Material scorers are trained on the "
    "readings that are here instead (the everyday objects' foam and plastic and the 58 "
    "experiment-2 readings), split by object; results are not comparable to the paper's. Put "
    "SMM50's smm50_*.pkl or SCiO CSV files in data/smm50/ to train as the paper did.")


@dataclass(frozen=True)
class MaterialTrainingSet:
    readings: ScioReadings
    #: "smm50" (the paper's recipe), "own" (a data set's train readings) or
    #: "released-readings" (the fallback: the readings released here, pooled)
    source: str
    note: str


def smm50() -> ScioReadings | None:
    """SMM50 from ``data/smm50/`` if the user put it there, else None."""
    from toolsub.io.smm50 import read_smm50_folder

    return read_smm50_folder(data_root() / "smm50")


def material_training_set() -> MaterialTrainingSet:
    """The readings to train material scorers on.

    With ``material_labels.csv``: the data set's own train readings. With SMM50 in
    ``data/smm50/``: the paper's recipe (SMM50 without fabric, plus the 14 foam
    objects of the everyday-objects export, at most 50 readings per object). Without it: a
    :class:`MaterialDataWarning` says so, and the readings released here are pooled (foam and
    plastic of the everyday objects, the 58 experiment-2 readings) for an object-level split
    that the caller makes (the experiments define it).
    """
    import warnings

    from toolsub.io.smm50 import paper_material_recipe

    if has_own_readings():
        return MaterialTrainingSet(own_readings("train"), "own",
                                   f"the data set's train readings ({MATERIAL_LABELS})")
    everyday = everyday_materials()
    found = smm50()
    if found is not None:
        return MaterialTrainingSet(paper_material_recipe(found, everyday), "smm50",
                                   "SMM50 without fabric, plus the everyday objects' foam")
    warnings.warn(SMM50_MISSING, MaterialDataWarning, stacklevel=2)
    from toolsub.actions import MATERIALS

    known = everyday.select([i for i, m in enumerate(everyday.materials) if m in MATERIALS])
    return MaterialTrainingSet(ScioReadings.concatenate([known, material_test()]),
                               "released-readings", SMM50_MISSING)


# --- real objects (experiment 3) ---------------------------------------------------------------

@dataclass(frozen=True)
class RealObjects:
    """The 30 real objects, row-aligned: ``names[i]`` is made of ``materials[i]``, is a correct
    substitute for each action in ``actions[i]``, was scanned as ``spectra[i]``, and its partial
    cloud is ``cloud_paths[i]`` with the authors' ESF ``esf[i]``."""

    names: list[str]
    materials: list[str]       # "" where a data set's own table gives none
    actions: list[tuple[str, ...]]
    spectra: np.ndarray        # (30, 331)
    wavelengths: np.ndarray    # (331,)
    esf: np.ndarray | None     # (30, 640), the authors' ESF of the clouds; None for one's own
    cloud_paths: list[Path]

    def correct_for(self, action: str) -> list[str]:
        """Names of the objects that are correct substitutes for ``action``."""
        action = check_action(action)
        return [n for n, acts in zip(self.names, self.actions) if action in acts]


def real_objects() -> RealObjects:
    """The real objects of experiment 3: the data set's own (``real_objects.csv``; no ESF
    rows, toolsub computes the clouds' features), else the authors' 30 with their ground
    truth, spectra, ESF rows and cloud paths."""
    if has_own_real_objects():
        return own_real_objects()
    truth = read_scio(
        data_file("real_world_point_clouds/ICRA_2020_materials_test_ground_truth.csv"))
    shapes = read_esf_csv(data_file("shape_real_world_test.csv"))
    by_name = {Path(n).stem: i for i, n in enumerate(shapes.objects)}
    missing = [n for n in truth.objects if n not in by_name]
    if missing or len(by_name) != len(truth.objects):
        raise MissingDataError(f"the real-object ESF table and ground truth disagree: "
                               f"{missing or 'different object counts'}")
    for acts in truth.actions:
        for a in acts:
            check_action(a)
    return RealObjects(
        names=list(truth.objects),
        materials=list(truth.materials),
        actions=list(truth.actions),
        spectra=truth.spectra,
        wavelengths=truth.wavelengths,
        esf=shapes.features[[by_name[n] for n in truth.objects]],
        cloud_paths=[data_file(f"real_world_point_clouds/ICRA_2020_dataset/{n}.ply")
                     for n in truth.objects],
    )


def read_own_real_objects():
    """``(rows, problems)`` of the data set's ``real_objects.csv`` alone, checked against
    ``spectra.csv``, the action table and the training readings (a real object is held out;
    the spectra table's own problems are :func:`read_own_spectra`'s)."""
    from toolsub.own_tables import read_real_objects

    spectra = read_own_spectra()[0]
    training = frozenset(r.reading for r in read_own_material_labels()[0]
                         if r.split == "train") if has_own_readings() else frozenset()
    return read_real_objects(data_file(REAL_OBJECTS), spectra, action_table(), data_root(),
                             training, _training_clouds())


def _training_clouds() -> list[Path]:
    """The clouds of the shape labels' train rows that can be found (a name in two folders,
    or in none, is the labels' problem, listed by their check)."""
    if not present(data_root() / SHAPE_LABELS):
        return []
    found = set()
    for row in read_shape_labels(data_root() / SHAPE_LABELS)[0]:
        if row.split == "train":
            try:
                path = find_cloud(row.name)
            except DataFormatError:
                continue
            if path is not None:
                found.add(path)
    return sorted(found)


def own_real_objects() -> RealObjects:
    """The data set's own real objects (``real_objects.csv``, readings in ``spectra.csv``)."""
    rows = _with_spectra(*read_own_real_objects())
    spectra = own_spectra()
    return RealObjects(names=[r.name for r in rows], materials=[r.material for r in rows],
                       actions=[r.actions for r in rows],
                       spectra=spectra.rows([r.reading for r in rows]),
                       wavelengths=spectra.wavelengths, esf=None,
                       cloud_paths=[r.cloud for r in rows])


# --- the authors' released models --------------------------------------------------------------

@dataclass(frozen=True)
class ReleasedModelFiles:
    weights: Path   # Keras-2 HDF5 weights of the dual network
    scaler: Path    # Python-2 pickle of the StandardScaler
    anchors: Path   # .npy embeddings of the positive training examples


@lru_cache(maxsize=1)
def _released_table() -> dict[tuple[str, str], dict[str, str]]:
    text = resources.files("toolsub.resources").joinpath("released_models.csv").read_text()
    return {(r["modality"], r["action"]): r for r in read_commented_csv(text)}


def released_model_files(modality: str, action: str) -> ReleasedModelFiles:
    """The released files of the ``modality`` ("shape" or "material") model for ``action``."""
    # The release holds networks for the paper's actions, whatever the data set's are.
    row = _released_table()[(check_modality(modality), default_table().check(action))]
    return ReleasedModelFiles(*(data_file(row[k]) for k in ("weights", "scaler", "anchors")))


def published_dir() -> Path:
    """The model set of the released networks that ``make data`` writes (pickle-free)."""
    return data_root() / "published"


def has_release(readings: bool = False) -> bool:
    """Whether the released networks apply to this data set: ``published/`` is there (``make
    data``) and every action of the data set is one of the paper's (the networks it holds);
    with ``readings`` (experiments 2 and 3), also that its readings are the SCiO's of the
    authors' layout, not readings of its own on another grid."""
    if readings and (has_own_readings() or has_own_real_objects()):
        return False
    return (published_dir() / "manifest.json").is_file() and \
        set(action_table().actions) <= set(default_table().actions)


def toolsub_models_dir() -> Path:
    """The model set of the variant selected for real objects that ``make models`` writes
    (``toolsub rank --models toolsub``)."""
    return data_root() / "toolsub-models"


def check_modality(modality: str) -> str:
    if modality not in MODALITIES:
        raise ValueError(f"modality must be one of {MODALITIES}, not {modality!r}")
    return modality
