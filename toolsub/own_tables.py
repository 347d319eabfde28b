"""A data set's own tables for experiments 2 and 3: which reading is which material, and the
real objects. :mod:`toolsub.datasets` finds the files; this module reads and checks them.

>>> spectra, _ = read_spectra_table(root / "spectra.csv")
>>> rows, problems = read_material_labels(root / "material_labels.csv", spectra, table)
>>> objects, problems = read_real_objects(root / "real_objects.csv", spectra, table, root)

``material_labels.csv`` (experiment 2): one row per reading, columns ``reading`` (a row of
``spectra.csv``), ``material`` (one of the action table's materials), ``split`` (``train`` or
``test``) and optionally ``object`` (the object the reading was taken of; default: the reading
itself). Splits are by object: an object's readings are all train or all test.

``real_objects.csv`` (experiment 3): one row per object, columns ``name``, ``cloud`` (the
object's point cloud, a path inside the data folder), ``reading`` (its reading, a row of
``spectra.csv``), ``actions`` (those it is a correct substitute for, separated by spaces or
``;``, none for an object that suits no action) and optionally ``material``. A real object is
held out: its reading may not be a training reading.

Each reader returns the rows that are right and every problem of the others, as
:class:`~toolsub.errors.DataFormatError` s naming file, line and column.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from toolsub.actions import ActionTable
from toolsub.errors import DataFormatError, UnknownActionError
from toolsub.io.names import name_problem
from toolsub.io.records import read_records
from toolsub.io.spectra_table import SpectraTable

READING_SPLITS = ("train", "test")
#: Training readings a material network of an action needs: of a suitable material, and of
#: others (``toolsub train`` asks the same).
MIN_SUITABLE_READINGS, MIN_OTHER_READINGS = 2, 1


@dataclass(frozen=True)
class MaterialLabel:
    """One row of ``material_labels.csv``."""

    reading: str
    object: str
    material: str
    split: str
    line: int


@dataclass(frozen=True)
class RealObjectRow:
    """One row of ``real_objects.csv``: ``cloud`` resolved inside the data folder."""

    name: str
    cloud: Path
    reading: str
    actions: tuple[str, ...]
    material: str
    line: int


def read_material_labels(path: Path, spectra: SpectraTable | None, table: ActionTable
                         ) -> tuple[list[MaterialLabel], list[DataFormatError]]:
    """``(rows, problems)`` of a ``material_labels.csv`` (see the module text); readings are
    looked up in ``spectra`` (None: the spectra table could not be read, so not checked)."""
    records, problems = read_records(path, ("reading", "material", "split"), ("object",))
    known = set(spectra.names) if spectra is not None else None
    unread = spectra.unread if spectra is not None else frozenset()
    rows, first_line = [], {}
    for record in records:
        line, found = record.line, []
        reading, material = record["reading"], record["material"].lower()
        split, obj = record["split"].lower(), record.get("object") or record["reading"]
        problem = name_problem(reading, "reading")
        if problem:
            found.append(DataFormatError(path, problem, line=line, field="reading"))
        elif reading in unread:     # its row of spectra.csv has a problem, listed there
            pass
        elif known is not None and reading not in known:
            found.append(DataFormatError(path, f"reading {reading} is not in spectra.csv: add "
                                               f"its spectrum there, or remove the row",
                                         line=line, field="reading"))
        elif reading in first_line:
            found.append(DataFormatError(path, f"reading {reading} is labelled twice (also "
                                               f"line {first_line[reading]})", line=line,
                                         field="reading"))
        problem = name_problem(obj, "object") if record.get("object") else None
        if problem:
            found.append(DataFormatError(path, problem, line=line, field="object"))
        if not material:
            found.append(DataFormatError(path, "the row names no material", line=line,
                                         field="material"))
        elif material not in table.materials:
            found.append(DataFormatError(
                path, f"material {material!r} is not in the action table "
                      f"({', '.join(table.materials)}): add it as a column of actions.csv, or "
                      f"fix the name", line=line, field="material"))
        if split not in READING_SPLITS:
            found.append(DataFormatError(path, f"split must be train or test, not {split!r}",
                                         line=line, field="split"))
        if found:
            problems += found
            continue
        if reading in unread:       # right but for its spectrum: not a row to use
            continue
        first_line[reading] = line
        rows.append(MaterialLabel(reading, obj, material, split, line))
    splits_of: dict[str, dict[str, int]] = {}
    for row in rows:
        splits_of.setdefault(row.object, {}).setdefault(row.split, row.line)
    for obj, where in splits_of.items():
        if len(where) > 1:
            problems.append(DataFormatError(
                path, f"object {obj} has train readings (line {where['train']}) and test "
                      f"readings (line {where['test']}): splits are by object, give all its "
                      f"readings one split", line=max(where.values()), field="split"))
    for split in READING_SPLITS:
        if rows and not any(r.split == split for r in rows):
            problems.append(DataFormatError(path, f"no {split} readings: experiment 2 trains "
                                                  f"on the train readings and tests on the "
                                                  f"test readings"))
    train = [r for r in rows if r.split == "train"]
    if train:
        problems += [DataFormatError(path, line, field="material") for line in
                     reading_shortfalls([r.material for r in train], table)]
    if spectra is not None:
        problems += _copied_readings(path, rows, spectra)
    return rows, problems


def reading_shortfalls(materials, table: ActionTable) -> list[str]:
    """Per action whose training readings (of ``materials``) are too few for its material
    network, a line saying what it has and needs."""
    out = []
    for action in table.actions:
        if action in table.uncertain:      # its row's own problem comes first
            continue
        suitable = sum(m in table.suits[action] for m in materials)
        other = len(materials) - suitable
        if suitable < MIN_SUITABLE_READINGS or other < MIN_OTHER_READINGS:
            out.append(f"action {action}: {suitable} train readings of a suitable material "
                       f"({', '.join(sorted(table.suits[action])) or 'none'}) and {other} of "
                       f"others; its material network needs {MIN_SUITABLE_READINGS} and "
                       f"{MIN_OTHER_READINGS}")
    return out


def _copied_readings(path: Path, rows: list[MaterialLabel], spectra: SpectraTable
                     ) -> list[DataFormatError]:
    """A test reading whose spectrum is byte for byte a training reading's (a copy under
    another name would test on what was trained on)."""
    where = spectra.index()
    trained = {}
    for r in rows:
        if r.split == "train":
            trained.setdefault(spectra.spectra[where[r.reading]].tobytes(), r)
    out = []
    for r in rows:
        twin = trained.get(spectra.spectra[where[r.reading]].tobytes()) \
            if r.split == "test" else None
        if twin is not None:
            out.append(DataFormatError(path, f"test reading {r.reading} has the spectrum of "
                                             f"training reading {twin.reading} (line "
                                             f"{twin.line}) byte for byte: a copy would test on "
                                             f"what was trained on", line=r.line,
                                       field="reading"))
    return out


def action_list(text: str) -> list[str]:
    """The actions of a cell such as ``"scoop hit"``, ``"scoop;hit"`` or ``"[scoop, hit]"``."""
    return [a for a in re.split(r"[\s;,|\[\]]+", text) if a]


def read_real_objects(path: Path, spectra: SpectraTable | None, table: ActionTable,
                      root: Path, training_readings=frozenset(), training_clouds=()
                      ) -> tuple[list[RealObjectRow], list[DataFormatError]]:
    """``(rows, problems)`` of a ``real_objects.csv`` (see the module text): each cloud must be
    a file inside ``root``; ``training_readings`` and ``training_clouds`` (the paths of the
    shape training clouds) are refused, by name and by content (a real object is held out);
    two objects may not share a reading or a cloud."""
    from toolsub.io.files import file_digest

    trained_clouds = {file_digest(p): p for p in training_clouds}
    trained = set()
    if spectra is not None:
        where = spectra.index()
        trained = {spectra.spectra[where[r]].tobytes() for r in training_readings if r in where}
    used: dict[tuple[str, object], tuple[str, int]] = {}
    records, problems = read_records(path, ("name", "cloud", "reading", "actions"),
                                     ("material",))
    known = set(spectra.names) if spectra is not None else None
    unread = spectra.unread if spectra is not None else frozenset()
    rows, first_line = [], {}
    for record in records:
        line, found = record.line, []
        name, reading = record["name"], record["reading"]
        problem = name_problem(name, "object")
        if problem:
            found.append(DataFormatError(path, problem, line=line, field="name"))
        elif name in first_line:
            found.append(DataFormatError(path, f"object {name} is here twice (also line "
                                               f"{first_line[name]})", line=line, field="name"))
        cloud, problem = _cloud_inside(record["cloud"], root)
        twin = trained_clouds.get(file_digest(cloud)) if cloud is not None else None
        if twin is not None:
            problem = (f"{record['cloud']}: the cloud (or a copy) of the shape training "
                       f"object {twin.name} (shape_labels.csv): a real object is held out, "
                       f"give it a cloud of its own")
        if problem:
            found.append(DataFormatError(path, problem, line=line, field="cloud"))
        material = record.get("material").lower()
        problem = name_problem(material, "material") if material else None
        if problem:
            found.append(DataFormatError(path, problem, line=line, field="material"))
        if reading in unread:       # its row of spectra.csv has a problem, listed there
            pass
        elif known is not None and reading not in known:
            found.append(DataFormatError(path, f"reading {reading!r} is not in spectra.csv: add "
                                               f"the object's spectrum there", line=line,
                                         field="reading"))
        elif reading in training_readings or (
                spectra is not None and spectra.spectra[where[reading]].tobytes() in trained):
            found.append(DataFormatError(
                path, f"reading {reading} is (or has the spectrum of) a training reading of "
                      f"material_labels.csv: a real object is held out, give it a reading of "
                      f"its own", line=line, field="reading"))
        for kind, value in (("reading", reading), ("cloud", cloud)):
            other = used.get((kind, value)) if value else None
            if other is not None:
                found.append(DataFormatError(path, f"the {kind} of object {other[0]} (line "
                                                   f"{other[1]}) too: each object needs its "
                                                   f"own", line=line, field=kind))
        actions = []
        for action in action_list(record["actions"]):
            try:
                actions.append(table.check(action))
            except UnknownActionError as exc:
                found.append(DataFormatError(path, str(exc), line=line, field="actions"))
        if found:
            problems += found
            continue
        if reading in unread:       # right but for its spectrum: not a row to use
            continue
        first_line[name] = line
        used["reading", reading] = used["cloud", cloud] = (name, line)
        rows.append(RealObjectRow(name, cloud, reading, tuple(dict.fromkeys(actions)),
                                  material, line))
    return rows, problems


def _cloud_inside(text: str, root: Path) -> tuple[Path | None, str | None]:
    """The cloud path of a row inside the data folder, or why it is not one."""
    if not text:
        return None, "the row names no cloud (a .ply file inside the data folder)"
    relative = PurePosixPath(text.replace("\\", "/"))
    if relative.is_absolute() or ".." in relative.parts:
        return None, (f"{text!r}: give the cloud's path inside the data folder (like "
                      f"real_clouds/bowl.ply), not an absolute path or one that leaves it")
    path = Path(root, *relative.parts)
    if not path.is_file():
        return None, f"{text}: no such file in the data folder ({path})"
    if not path.resolve().is_relative_to(Path(root).resolve()):
        return None, (f"{text}: a link to a file outside the data folder "
                      f"({path.resolve()}); put the cloud itself in the folder")
    return path, None
