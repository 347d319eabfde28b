"""Read a data folder as the experiments would and list every problem at once (``toolsub data
check DIR``).

>>> report = check_data_folder("data")        # or a data set of one's own
>>> report.ok, report.problems                # each problem a DataFormatError (file, line, field)
>>> print(report.text())

What is read, per experiment (a part the folder does not hold at all is *not available*, not a
problem: a data set of clouds alone runs experiment 1 only):

- **Actions**: the data set's own ``actions.csv`` where it has one (else the paper's table).
- **Experiment 1, shape**: the authors' ESF tables (``shape_synthetic_test.csv`` and
  ``shape_data/<action>/``), each read whole; or, for a data set of one's own clouds,
  ``shape_labels.csv`` (every line checked: columns, names, actions, splits, labels, repeats,
  test objects labelled for every action) and every cloud it names (found under
  ``point_clouds/<FOLDER>/``, readable as PLY, at least 3 finite points).
- **Experiment 2, material**: the 58 test readings and the training readings; or a data
  set's own ``spectra.csv`` and ``material_labels.csv`` (every row checked: wavelengths,
  finite numbers, lengths, names, materials of the action table, splits by object).
- **Experiment 3, real objects**: the ground-truth readings and the real clouds' ESF table; or
  a data set's own ``real_objects.csv`` (every row: its cloud a readable PLY in the folder,
  its reading in the spectra table and not a training reading, its actions known) and
  whether each action has objects enough for the sets (``SETS``, ``SET_SIZE``).

A problem names its file, and its line and field where it has them, and says what to fix. The
check computes no feature (no ESF), so it takes seconds where an experiment takes minutes.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from toolsub import datasets
from toolsub.metrics import PAPER_SET_PLAN, set_shortfalls
from toolsub.errors import CloudError, DataFormatError, DataProblems, MissingDataError

#: The experiments the check reads for, in order, with what each reads.
PARTS = (("exp1", "experiment 1 (shape)"), ("exp2", "experiment 2 (material)"),
         ("exp3", "experiment 3 (real objects)"))


@dataclass
class PartReport:
    """What the check found for one experiment: ``found`` (lines saying what was read),
    ``problems`` (each a DataFormatError), ``missing`` (why the part is not available)."""

    name: str
    label: str
    found: list[str] = field(default_factory=list)
    problems: list[DataFormatError] = field(default_factory=list)
    missing: str | None = None
    #: ``actions.csv`` is there but could not be read at all (the shared part's only) ...
    unread_actions: bool = False
    #: ... so this part's actions and materials were not checked.
    unchecked_actions: bool = False

    @property
    def status(self) -> str:
        if self.problems:
            return f"{len(self.problems)} problem{'s' if len(self.problems) > 1 else ''}"
        if self.unchecked_actions:
            return "not checked whole"
        return "not available" if self.missing else "ready"


@dataclass
class CheckReport:
    """The check of a data folder: the files every experiment reads (``actions.csv``, the
    folder itself) first, then one :class:`PartReport` per experiment."""

    root: Path
    parts: list[PartReport]

    @property
    def problems(self) -> list[DataFormatError]:
        """Every problem once (a file that two experiments read is listed under both)."""
        unique = {str(p): p for part in self.parts for p in part.problems}
        return list(unique.values())

    @property
    def ok(self) -> bool:
        """No problem in any file the folder holds (a part it does not hold is no problem)."""
        return not self.problems

    def text(self) -> str:
        """The report as the command line prints it: per experiment, its status, what was
        read, and every problem on a line of its own."""
        lines = [f"data folder {self.root}:"]
        for part in self.parts:
            lines.append(f"  {part.label}: {part.status}")
            lines += [f"    {line}" for line in part.found]
            if part.missing and not part.problems:
                lines.append(f"    {part.missing}")
            lines += [f"    {problem}" for problem in part.problems]
        count = len(self.problems)
        lines.append("no problems found" if not count else
                     f"{count} problem{'s' if count > 1 else ''} found: fix each and run "
                     f"`toolsub data check` again")
        return "\n".join(lines)


def check_data_folder(root: str | os.PathLike, set_plan: tuple[int, int] = PAPER_SET_PLAN
                      ) -> CheckReport:
    """Check the data folder ``root`` (see the module text); ``set_plan``: experiment 3's
    ``(sets per action, objects per set)`` its real objects must allow."""
    root = Path(root)
    if not root.is_dir():
        raise MissingDataError(f"{root}: no such folder; give the data folder to check "
                               f"(default: $TOOLSUB_DATA_DIR or data/)")
    with datasets.using_data_root(root):
        shared = PartReport("shared", "read by every experiment")
        table = _check_actions(shared)
        parts = [PartReport(name, label) for name, label in PARTS]
        with datasets.using_action_table(table):
            for part in parts:
                CHECKS[part.name](part, set_plan)
                _unless_actions_unread(part, shared)
        if all(part.missing and not part.problems for part in parts) and not shared.problems:
            shared.problems.append(DataFormatError(
                root, "holds no data set: none of the files an experiment reads is here "
                      "(run `make data` for the authors' data, or `toolsub data example DIR` "
                      "for a small one to copy; docs/own-data.md)"))
        for part in [shared, *parts]:
            # In file order: a file's problems together, by line.
            part.problems.sort(key=lambda e: (e.path or "", e.line or 0))
    return CheckReport(root, [shared, *parts] if shared.found or shared.problems else parts)


def require(*experiments: str, set_plan: tuple[int, int] = PAPER_SET_PLAN) -> None:
    """Check what ``experiments`` (``exp1``, ``exp2``, ``exp3``) read from the data folder, and
    ``actions.csv``, and raise a :class:`~toolsub.errors.DataProblems` listing every problem
    found (the experiments and ``toolsub train --data`` call this first, so that a data set is
    fixed in one pass, not one error per run); ``set_plan`` as :func:`check_data_folder`'s."""
    shared = PartReport("shared", "read by every experiment")
    problems = shared.problems
    with datasets.using_action_table(_check_actions(shared)):
        for experiment in experiments:
            part = PartReport(experiment, dict(PARTS)[experiment])
            CHECKS[experiment](part, set_plan)
            _unless_actions_unread(part, shared)
            problems += part.problems
    if problems:
        unique = {str(p): p for p in problems}.values()
        raise DataProblems(sorted(unique, key=lambda e: (e.path or "", e.line or 0)))


def _check_actions(part: PartReport):
    """The data set's ``actions.csv``, every problem recorded in ``part``; returns the table
    the rest is checked against: what its readable lines name (the paper's without the file,
    or when not even its header can be read)."""
    from toolsub.actions import default_table, read_action_table

    path = datasets.data_root() / datasets.ACTIONS_FILE
    if not datasets.present(path):
        return default_table()
    table, problems = read_action_table(path)
    part.problems += problems
    if table is None:
        part.unread_actions = True
        return default_table()
    part.found.append(f"{datasets.ACTIONS_FILE}: actions {', '.join(table.actions) or 'none'}; "
                      f"materials {', '.join(table.materials)}")
    return table


#: The columns whose every cell is checked against the action table.
_ACTION_FIELDS = ("action", "actions", "material")


def _unless_actions_unread(part: PartReport, shared: PartReport) -> None:
    """Where ``actions.csv`` could not be read at all (``shared.unread_actions``), the other
    tables' actions and materials cannot be checked: their problems against the paper's table
    in its place would all be false, so they are left out, with one line saying so."""
    if not shared.unread_actions:
        return
    kept = [p for p in part.problems if p.field not in _ACTION_FIELDS]
    part.unchecked_actions = len(kept) < len(part.problems)
    if part.unchecked_actions:
        part.found.append(f"actions and materials not checked: {datasets.ACTIONS_FILE} could "
                          f"not be read (its problem is listed first)")
    part.problems[:] = kept


def _check_shape(part: PartReport, set_plan=None) -> None:
    root = datasets.data_root()
    if datasets.present(root / "shape_synthetic_test.csv"):
        _check_shape_tables(part)
    elif datasets.present(root / datasets.SHAPE_LABELS):
        _check_labels_and_clouds(part)
    else:
        part.missing = (f"neither the authors' ESF tables (shape_synthetic_test.csv, "
                        f"shape_data/) nor {datasets.SHAPE_LABELS}: run `make data` for the "
                        f"authors' data, or write {datasets.SHAPE_LABELS} beside point_clouds/ "
                        f"(data/README.md)")


def _check_shape_tables(part: PartReport) -> None:
    """The authors' layout: every table of every action, each read whole."""
    actions = datasets.action_table().actions
    read = 0
    for action in actions:
        for reader in (datasets.shape_train, datasets.shape_test):
            if _collect(part, lambda: reader(action)) is not None:
                read += 1
    objects = _collect(part, datasets.shape_test_objects)
    if objects is not None:
        part.found.append(f"the authors' ESF tables: {read} of {2 * len(actions)} read, "
                          f"{len(objects.objects)} test objects")


def _check_labels_and_clouds(part: PartReport) -> None:
    """A data set of one's own clouds: the labels table line by line, then each cloud."""
    path = datasets.data_root() / datasets.SHAPE_LABELS
    labels, problems = datasets.read_shape_labels(path)
    part.problems += problems
    first_line: dict[str, int] = {}
    for row in labels:
        first_line.setdefault(row.name, row.line)
    ok = 0
    for name, line in first_line.items():
        try:
            found = datasets.find_cloud(name)
        except DataFormatError as exc:
            part.problems.append(exc)
            continue
        if found is None:
            part.problems.append(DataFormatError(
                path, f"{name}: no such cloud in any folder of point_clouds/: add it, or "
                      f"remove its rows", line=line, field="name"))
            continue
        ok += _cloud_fits(part, found)
    actions = sorted({r.action for r in labels})
    splits = {s: len({r.name for r in labels if r.split == s}) for s in datasets.SPLITS}
    part.found.append(f"{datasets.SHAPE_LABELS}: {len(labels)} rows read, actions "
                      f"{', '.join(actions) or 'none'}; objects: "
                      + ", ".join(f"{n} {s}" for s, n in splits.items() if n))
    part.found.append(f"clouds: {ok} of {len(first_line)} read and fit for ESF")


def _check_materials(part: PartReport, set_plan=None) -> None:
    if datasets.has_own_readings():
        return _check_own_readings(part)
    test = _collect(part, datasets.material_test, missing_ok=True)
    train = _collect(part, _training_readings, missing_ok=True)
    if test is None and train is None and not part.problems:
        part.missing = (f"no readings (material_synthetic_test.csv, material_data/, or "
                        f"{datasets.MATERIAL_LABELS} and {datasets.SPECTRA_TABLE}): run `make "
                        f"data` for the authors' readings, or write the two tables "
                        f"(docs/own-data.md)")
        return
    for readings, what in ((test, "test readings"), (train, "training readings")):
        if readings is not None:
            part.found.append(f"{what}: {len(readings.objects)} readings of "
                              f"{len(set(readings.materials))} materials")


def _check_own_readings(part: PartReport) -> None:
    """A data set's own readings: the spectra table and the labels table, line by line."""
    _spectra(part)
    labels = _rows_and_problems(part, datasets.read_own_material_labels)
    if not labels:       # unreadable, or no row right: its problems say why
        return
    for split in ("train", "test"):
        rows = [r for r in labels if r.split == split]
        part.found.append(f"{datasets.MATERIAL_LABELS}: {len(rows)} {split} readings of "
                          f"{len({r.object for r in rows})} objects, materials "
                          f"{', '.join(sorted({r.material for r in rows})) or 'none'}")


def _spectra(part: PartReport):
    """The spectra table, its problems recorded and a line saying what it holds."""
    table = _collect(part, datasets.own_spectra)
    if table is not None:
        w = table.wavelengths
        part.found.append(f"{datasets.SPECTRA_TABLE}: {len(table.names)} readings, "
                          f"{len(w)} bands, {w[0]:g}-{w[-1]:g} nm")
    return table


def _training_readings():
    # What experiment 2 trains on (SMM50's recipe, or the readings here pooled), without the
    # warning that says which: the check reads the files, it does not choose.
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", datasets.MaterialDataWarning)
        return datasets.material_training_set().readings


def _check_real_objects(part: PartReport, set_plan: tuple[int, int]) -> None:
    if datasets.has_own_real_objects():
        return _check_own_real_objects(part, set_plan)
    real = _collect(part, datasets.real_objects, missing_ok=True)
    if real is not None:
        part.found.append(f"real objects: {len(real.names)} with readings and ESF rows")
    elif not part.problems:
        part.missing = (f"no real objects (real_world_point_clouds/, shape_real_world_test.csv,"
                        f" or {datasets.REAL_OBJECTS}): run `make data` for the authors' 30 "
                        f"objects, or write {datasets.REAL_OBJECTS} (docs/own-data.md)")


def _check_own_real_objects(part: PartReport, set_plan: tuple[int, int]) -> None:
    """A data set's own real objects: the table line by line, each cloud, and whether every
    action has objects enough for experiment 3's sets (``set_plan``)."""
    path = datasets.data_root() / datasets.REAL_OBJECTS
    spectra = _spectra(part)
    if spectra is not None and not datasets.has_own_readings():
        # Scored by material networks trained on the authors' SCiO readings: on their grid.
        from toolsub.features.steps import DerivativeStep, FeatureKindError

        try:
            DerivativeStep(datasets.material_grid()).check_grid(
                spectra.wavelengths, "the readings of spectra.csv")
        except FeatureKindError as exc:
            part.problems.append(DataFormatError(
                datasets.data_root() / datasets.SPECTRA_TABLE,
                f"{exc}: without readings of its own (material_labels.csv) the material "
                f"networks are trained on the authors' SCiO readings"))
    rows = _rows_and_problems(part, datasets.read_own_real_objects)
    if not rows:        # unreadable, or no row right: its problems say why
        return
    ok = sum(_cloud_fits(part, row.cloud) for row in rows)
    n_sets, size = set_plan
    actions = datasets.action_table().actions
    for line in set_shortfalls([r.name for r in rows], [r.actions for r in rows], actions,
                               n_sets, size):
        part.problems.append(DataFormatError(path, line, field="actions"))
    counts = ", ".join(f"{a} {sum(a in r.actions for r in rows)}" for a in actions)
    part.found.append(f"{datasets.REAL_OBJECTS}: {len(rows)} objects; correct substitutes per "
                      f"action: {counts}; sets: {n_sets} of {size} per action")
    part.found.append(f"clouds: {ok} of {len(rows)} read and fit for features")


def _rows_and_problems(part: PartReport, read):
    """The rows ``read()`` found right, its problems recorded (None if the file could not be
    read at all): what follows checks the rows that are right, so every problem shows."""
    result = _collect(part, read)
    if result is None:
        return None
    rows, problems = result
    part.problems += problems
    return rows


def _cloud_fits(part: PartReport, path: Path) -> bool:
    """Whether the cloud at ``path`` reads as a PLY with at least 3 finite points (else its
    problem is recorded)."""
    from toolsub.features.esf import validate_cloud
    from toolsub.io.ply import read_points

    try:
        validate_cloud(read_points(path), str(path))
    except CloudError as exc:
        part.problems.append(DataFormatError(path, _without_prefix(str(exc), path)))
        return False
    except DataFormatError as exc:
        part.problems.append(exc)
        return False
    return True


def _collect(part: PartReport, read, missing_ok: bool = False):
    """``read()``, or None with its problem recorded (a missing file, when ``missing_ok``, only
    makes the part unavailable)."""
    try:
        return read()
    except DataProblems as exc:
        part.problems += exc.errors
    except DataFormatError as exc:
        part.problems.append(exc)
    except MissingDataError as exc:
        if not missing_ok:
            part.problems.append(DataFormatError(None, str(exc)))
    return None


def _without_prefix(message: str, path: Path) -> str:
    """A CloudError's text without the file name it starts with (the problem names it)."""
    prefix = f"{path}: "
    return message[len(prefix):] if message.startswith(prefix) else message


#: The check of each experiment's part.
CHECKS = {"exp1": _check_shape, "exp2": _check_materials, "exp3": _check_real_objects}
