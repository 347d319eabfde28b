"""Train the tool model of a new (or existing) action from folders of clouds: ``toolsub train``.

>>> from toolsub.train import train_action
>>> train_action("ladle", suitable=["clouds/good"], unsuitable=["clouds/bad"],
...              models="my_models")               # adds "ladle" to the model set my_models/
>>> train_action("ladle", ..., spectra="scans.csv", materials=["metal", "wood"])
>>> with datasets.using_data_root("mine"):             # a data set of one's own (--data)
...     train_action("turn", *data_set_inputs("turn"), models="my_models")

Shape: by default :data:`DEFAULT_METHOD`, the shape method of the variant ``make models``
ships (the real-object study's selection: gradient-boosted trees over descriptor blocks and the
functional cues of each cloud and of its simulated views from above), so that an action
trained here is scored as the shipped ones are; ``method=PAPER_METHOD`` (``--method paper``)
trains the paper's dual network (SHAPE_DUAL) on the ESF of every cloud (cached on disk)
instead. One object per cloud, labelled by its folder. Material, when a SCiO export is given: a dual
network (MATERIAL_DUAL) on the authors' derivative of its readings, a reading suitable when
its material is one of ``materials`` (or the action table's row for a known action). The
result joins the model set at ``models`` (created if absent; an earlier model of the same
action is replaced), which ``toolsub rank --models`` reads.

``method="NAME"`` (``toolsub train --method``) names a shape method of
:data:`toolsub.shape_methods.SHAPE_METHODS` to train: its scorer, hyperparameters and feature
step (:func:`method_rows`), with each cloud's simulated views where the method trains on them.

After the shape model's final fit, unless ``estimate=False``, a grouped cross-validated
estimate of how it ranks unseen clouds (:mod:`toolsub.estimate`: up to 5 more fits on the same
rows), also against a pool of other shapes (``pool``: by default the data set's training
clouds that were not given, :func:`default_pool`), is stored in its
``training_data["estimate"]``, so in the manifest. The material
network, trained on an export's labelled readings rather than on the action's few example
clouds, gets none.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from toolsub.actions import suitability_labels
from toolsub.errors import ToolsubError
from toolsub.features.cache import cached_esf
from toolsub.io.files import ply_files, sha256_file
from toolsub.io.limits import check_draws, check_seed
from toolsub.io.names import name_problem
from toolsub.io.text import printable
from toolsub.features.steps import (SCIO_WAVELENGTHS, STABLE_ESF_DRAWS, DerivativeStep, EsfStep,
                                    Features)
from toolsub.environment import quick_requested
from toolsub.models.config import quick_config
from toolsub.modelset import MANIFEST, ModelSet
from toolsub.shape_methods import DEFAULT_SHAPE_METHOD, SHAPE_METHODS, cloud_and_views
from toolsub.toolmodel import ModalityModel, ToolModel, fingerprint


def suitable_materials_for(action: str, materials: Sequence[str] | None) -> frozenset[str]:
    """``--materials`` checked against the data set's action table (its ``actions.csv``, else
    the paper's), or, without them, the materials the table says suit ``action``."""
    from toolsub.datasets import action_table

    table = action_table()
    if materials:
        chosen = frozenset(m.strip().lower() for m in materials if m.strip())
        unknown = sorted(chosen - set(table.materials))
        if unknown:
            raise ToolsubError(f"--materials: unknown {', '.join(unknown)}; the materials are "
                               f"{', '.join(table.materials)}")
        return chosen
    if action in table.suits:
        return table.suits[action]
    raise ToolsubError(f"{action!r} is not in the action table: say which materials suit it "
                       f"with --materials (from {', '.join(table.materials)})")


#: ``method=PAPER_METHOD`` (``--method paper``): the paper's dual network on ESF averaged over
#: ``esf_draws`` draws (what ``toolsub train`` trained before it trained the shipped method).
PAPER_METHOD = "paper"
#: The shape method ``toolsub train`` trains unless told otherwise: of the methods it can train
#: (:data:`~toolsub.shape_methods.SHAPE_METHODS`), the one with the highest selection criterion
#: of the real-object study (``results/real_objects/variants.csv``): the selected variant's
#: where ``toolsub train`` can train that (the study may select a method trained on objects
#: made in code, which it does not make). tests/test_train_estimate.py checks the rule, so a
#: study that orders the methods otherwise fails the test until this follows it.
DEFAULT_METHOD = DEFAULT_SHAPE_METHOD


#: ``pool=DATA_SET_POOL`` (the default): the estimate's pool of other shapes is the data set's
#: training clouds (:func:`default_pool`).
DATA_SET_POOL = "data set"
#: At most this many pool clouds (every k-th of the sorted list): enough for the chance of
#: coming first among nine of them, and a few seconds of features on a fresh machine.
MAX_POOL = 100


#: ESF draws averaged per cloud by models that ``toolsub train --method paper`` makes, in
#: training and when they score: a ranking that depends far less on the ESF seed (docs/benchmarks.md, block
#: esf-stability), for 8 times one ESF's time. ``esf_draws=1`` is the paper's single ESF.
DEFAULT_ESF_DRAWS = STABLE_ESF_DRAWS


class TrainingInputError(ToolsubError):
    """Inputs of ``toolsub train`` that cannot be used, all of them: ``problems`` lists
    ``(file, problem)``, the message counts them."""

    def __init__(self, problems: list[tuple[str, str]], message: str):
        super().__init__(message)
        self.problems = problems


def data_set_inputs(action: str) -> tuple[list[Path], list[Path], dict]:
    """``(suitable clouds, unsuitable clouds, {"readings": ...})`` of ``action`` in the data
    folder (``toolsub train --data DIR``): its training rows of ``shape_labels.csv`` (label 1,
    label 0) and, where the data set labels readings of its own, its train readings
    (``material_labels.csv``). Call it within :func:`toolsub.datasets.using_data_root`."""
    from toolsub import datacheck, datasets

    if not datasets.present(datasets.data_root() / datasets.SHAPE_LABELS):
        raise ToolsubError(f"--data {datasets.data_root()}: no {datasets.SHAPE_LABELS}; "
                           f"--data trains from a data set of one's own clouds "
                           f"(docs/own-data.md), else give --suitable and --unsuitable")
    # The data check's rules, every problem of every file it reads at once, before any work.
    datacheck.require("exp1", *(["exp2"] if datasets.has_own_readings() else []))
    action = datasets.check_action(action)
    rows = [r for r in datasets.shape_labels() if r.action == action and r.split == "train"]
    suitable = [datasets.cloud_path(r.name) for r in rows if r.label == 1]
    unsuitable = [datasets.cloud_path(r.name) for r in rows if r.label == 0]
    readings = datasets.own_readings("train") if datasets.has_own_readings() else None
    return suitable, unsuitable, {"readings": readings}


def check_esf_draws_for(method: str, esf_draws: int | None) -> None:
    """``esf_draws`` sets the ESF of :data:`PAPER_METHOD` only (every other method has its own
    features): refused, with the fix, when given with another ``method``."""
    if esf_draws is not None and method != PAPER_METHOD:
        raise ToolsubError(f"--esf-draws sets the ESF of --method {PAPER_METHOD} (the paper's "
                           f"dual network); {method} computes its own features: add --method "
                           f"{PAPER_METHOD}, or leave --esf-draws out")


def check_training_arguments(action: str, models: str | os.PathLike, schedule: str, seed: int,
                             esf_draws: int, spectra, materials) -> tuple[str, Path]:
    """The action name (normalised) and the model-set folder, or a ToolsubError for the first
    argument that cannot be used; nothing expensive has run yet."""
    action = str(action).strip().lower()
    problem = name_problem(action, "action")
    if problem:     # the data check's rule of names, so that every table can spell it
        raise ToolsubError(problem)
    if schedule not in training_schedules():
        raise ToolsubError(f"--schedule {printable(str(schedule))!r}: give "
                           f"{' or '.join(training_schedules())}")
    try:
        check_seed(seed, "--seed")
        check_draws(esf_draws, "--esf-draws")
    except ValueError as exc:
        raise ToolsubError(str(exc)) from None
    if materials is not None and spectra is None:
        raise ToolsubError("--materials needs readings whose materials it names: --spectra, "
                           "or --data with a material_labels.csv; give both, or neither")
    text = os.fspath(models)
    if not str(text).strip():
        raise ToolsubError("the model-set folder name is empty; give one with -o")
    models = Path(text)
    if models.exists() and not models.is_dir():
        raise ToolsubError(f"{printable(str(models))}: exists and is not a folder; give a "
                           f"model-set folder")
    _check_not_foreign(models)
    _check_writable_folder(models)
    return action, models


#: ``--schedule quick``: a few epochs, to check in seconds that a data set goes through
#: training, saving and ranking (the experiments' QUICK schedule); not a model to rank with,
#: which ``toolsub rank`` says beside its ranking.
QUICK = "quick"


def default_schedule() -> str:
    """``toolsub train``'s schedule when none is given: ``fast``, or :data:`QUICK` where the
    environment sets ``QUICK`` (as the experiments read it: every code path in seconds)."""
    return QUICK if quick_requested() else "fast"


def training_schedules() -> tuple[str, ...]:
    """The schedules ``toolsub train`` accepts: the networks' own, and ``quick``."""
    from toolsub.models import SHAPE_DUAL

    return (*SHAPE_DUAL.schedules, QUICK)


def with_schedule(config, schedule: str):
    """``config`` able to train under ``schedule`` (for ``quick``, the quick schedule's)."""
    return quick_config(config) if schedule == QUICK else config


def _check_not_foreign(folder: Path) -> None:
    """A folder that holds files but no model set is refused: training adds to a model set or
    writes a new one, and never mixes its files with others (nor removes any of them)."""
    if not folder.is_dir() or os.path.lexists(folder / MANIFEST):
        return
    try:
        held = sorted(entry.name for entry in os.scandir(folder))
    except OSError as exc:
        raise ToolsubError(f"{printable(str(folder))}: cannot read the folder "
                           f"({exc.strerror or exc})") from None
    if held:
        shown = ", ".join(printable(n) for n in held[:3]) + (" ..." if len(held) > 3 else "")
        raise ToolsubError(f"{printable(str(folder))}: holds {len(held)} files ({shown}) and no "
                           f"model set ({MANIFEST}); give a new folder, or a model set to add "
                           f"the action to")


def _check_writable_folder(folder: Path) -> None:
    """``folder`` (or, when it does not exist yet, the nearest folder above it) must take new
    files: tried, so that a long training does not end in a refusal to save."""
    probe_in = folder
    while not probe_in.exists():
        if probe_in.is_symlink():
            raise ToolsubError(f"{printable(str(probe_in))}: a link to nothing; give a "
                               f"model-set folder")
        probe_in = probe_in.parent
    try:
        name_max = os.pathconf(probe_in, "PC_NAME_MAX")
    except (OSError, ValueError):
        name_max = 255
    for part in folder.parts:
        if len(os.fsencode(part)) > name_max:
            raise ToolsubError(f"{printable(str(folder))}: a name longer than the {name_max} "
                               f"bytes this file system allows")
    try:
        fd, probe = tempfile.mkstemp(dir=probe_in, prefix=".toolsub-probe-", suffix=".part")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ToolsubError(f"{printable(str(folder))}: cannot write there "
                           f"({exc.strerror or exc}); choose a writable model-set folder") \
            from None


def check_clouds(good: list[Path], bad: list[Path],
                 digests: dict[Path, str] | None = None) -> dict[Path, str]:
    """Read every cloud once (nothing is hashed or described before all of them are known
    to be clouds) and refuse a cloud given as both suitable and unsuitable (the same file,
    a link to it, or a copy); a TrainingInputError lists every problem. Returns each
    cloud's SHA-256 (``digests``: ones already known, not hashed again)."""
    from toolsub.features.esf import validate_cloud
    from toolsub.io.ply import read_points
    from toolsub.substitution import problem_text

    problems: list[tuple[str, str]] = []
    for path in good + bad:
        try:
            validate_cloud(read_points(path), str(path))
        except ValueError as exc:             # the reader's DataFormatError, ESF's CloudError
            problems.append((str(path), problem_text(exc, path)))
        except MemoryError:
            problems.append((str(path), "too large to read into this machine's memory"))
    if problems:
        raise TrainingInputError(problems, f"{len(problems)} of {len(good) + len(bad)} clouds "
                                           f"cannot be used (listed above); nothing was "
                                           f"trained: fix or remove them")
    known = dict(digests or {})
    for path in good + bad:
        if path not in known:
            known[path] = sha256_file(path)
    first = {}
    for path in good:
        first.setdefault(known[path], path)
    for path in bad:
        twin = first.get(known[path])
        if twin is not None:
            problems.append((str(path), f"the same cloud as the suitable {twin} (a copy or a "
                                        f"link): a cloud cannot be both suitable and "
                                        f"unsuitable"))
    if problems:
        raise TrainingInputError(problems, f"{len(problems)} unsuitable clouds are also given "
                                           f"as suitable (listed above); nothing was trained")
    return known


def train_action(action: str, suitable: Sequence[str | os.PathLike],
                 unsuitable: Sequence[str | os.PathLike], models: str | os.PathLike, *,
                 spectra: str | os.PathLike | None = None,
                 materials: Sequence[str] | None = None, schedule: str = "fast",
                 seed: int = 0, esf_draws: int | None = None,
                 progress: bool = False, estimate: bool = True,
                 readings=None, method: str | None = None,
                 pool: Sequence[str | os.PathLike] | str | None = DATA_SET_POOL) -> ToolModel:
    """Fit and save the tool model of ``action``; returns it. ``method`` names the registered
    shape method to train (None: :data:`DEFAULT_METHOD`, the shipped one; for example the
    real-object study's ``simple+descriptors`` or ``linear+cues``): its own scorer,
    hyperparameters and feature specification, with each cloud's simulated views where the
    method trains on them (:func:`method_rows`). :data:`PAPER_METHOD` trains the paper's
    dual network on, and later scores with, ESF averaged over ``esf_draws`` seeded draws per
    cloud (default :data:`DEFAULT_ESF_DRAWS`; the other methods have their own features and
    refuse ``esf_draws``). ``schedule`` is the networks' (a scorer that is no network ignores
    it, and its record carries none). The material
    network trains on the readings of ``spectra`` (a SCiO export with a Material column) or
    on ``readings`` (:class:`~toolsub.io.scio.ScioReadings` with materials, on any wavelength
    grid: a data set's own, :func:`data_set_inputs`). With
    ``estimate`` (the default), the shape model's ``training_data["estimate"]`` holds its
    cross-validated estimate (see :func:`with_estimate`). ``pool``: the other
    shapes the estimate ranks held-out suitable clouds among (folders or files; the default,
    :data:`DATA_SET_POOL`, takes :func:`default_pool`; None: no pool).

    Every argument and every input (each cloud read, the export read and its materials
    counted, the model-set folder tried) is checked before the first ESF is computed."""
    from toolsub.models import MATERIAL_DUAL, DualScorer

    method = DEFAULT_METHOD if method is None else method
    paper = method == PAPER_METHOD
    check_esf_draws_for(method, esf_draws)
    esf_draws = DEFAULT_ESF_DRAWS if esf_draws is None else esf_draws
    action, models = check_training_arguments(action, models, schedule, seed, esf_draws,
                                              spectra if readings is None else readings,
                                              materials)
    entry = None if paper else shape_method(method)      # an unknown name, before any read
    manifest = models / MANIFEST
    existing = ModelSet.load(models) if manifest.exists() or manifest.is_symlink() else \
        ModelSet(name=models.name)
    good, bad = ply_files(suitable), ply_files(unsuitable)
    if len(good) < 2 or len(bad) < 1:
        raise ToolsubError(f"training {action!r} needs at least 2 suitable and 1 unsuitable "
                           f"cloud; got {len(good)} and {len(bad)}")
    given = check_clouds(good, bad)
    pool_files = pool_clouds(pool, given) if estimate else []
    material = None
    if spectra is not None or readings is not None:
        # The material network's fit (a minute of one core, whatever the clouds) runs in a
        # worker process beside the shape work where there is a core for it: the same model.
        # Not the quick schedule's (seconds): a worker takes seconds to start.
        from toolsub.workers import Background, in_background

        begin = Background.here if schedule == QUICK else in_background
        material = begin(_material_model, _material_input(action, spectra, materials, readings),
                         schedule, seed, DualScorer, MATERIAL_DUAL)
    with material or contextlib.nullcontext():
        parts = {"shape": _shape_model(action, entry, good, bad, schedule, seed, esf_draws,
                                       progress, estimate, pool, pool_files)}
        if material is not None:
            parts["material"] = material.result()
    model = ToolModel(action, **parts)
    existing.add(model)
    try:
        existing.save(models)
    except OSError as exc:
        raise ToolsubError(f"{printable(str(models))}: cannot save the model set "
                           f"({exc.strerror or exc}); the trained model is lost: make the "
                           f"folder writable and train again") from None
    return model


def _shape_model(action, entry, good, bad, schedule, seed, esf_draws, progress, estimate,
                 pool, pool_files) -> ModalityModel:
    """The shape part of :func:`train_action`: ``entry``'s method (None: the paper's) fitted
    on the suitable ``good`` and unsuitable ``bad`` clouds, with its estimate."""
    from toolsub.models import SHAPE_DUAL, DualScorer

    files = good + bad
    labels = np.array([1] * len(good) + [0] * len(bad))
    if entry is None:
        step = EsfStep(seed=0, draws=esf_draws)
        X = Features("esf", cached_esf(files, step, progress=progress))
        y, names = labels, [str(f) for f in files]
        shape = DualScorer(with_schedule(SHAPE_DUAL, schedule), schedule=schedule,
                           random_state=seed)
        extra, measured = {"method": PAPER_METHOD, "schedule": schedule}, None
    else:
        X, owner, step = method_rows(entry, files)
        y, names = labels[owner], [str(files[k]) for k in owner]
        # The first row of each file is its complete cloud: the estimate scores those.
        measured = np.r_[True, owner[1:] != owner[:-1]]
        shape = entry.build(schedule, seed, action, config=with_schedule(entry.config, schedule)
                            if entry.network else None)
        # The schedule is a network's: a scorer that is no network is not "quick" or "paper".
        extra = {"method": entry.name, **({"schedule": schedule} if entry.network else {})}
    shape.fit(X, y, groups=names)
    facts = {"source": "toolsub train", **extra, **fingerprint(X, y, names)}
    # The pool's features only where folds can be made (the estimate says so otherwise).
    from toolsub.estimate import fold_of_rows

    others = pool_rows(step, pool_files, progress) \
        if pool_files and fold_of_rows(y, names, seed) is not None else None
    return ModalityModel(shape, step, with_estimate(
        facts, shape, X, y, names, seed, estimate, progress, measured,
        pool=others, pool_source=pool_words(pool, len(pool_files))))


#: ``--method shipped``: the shape method of the model set ``make models`` wrote.
SHIPPED = "shipped"


def shipped_method() -> str:
    """The shape method of the shipped model set (``make models``, in
    ``data/toolsub-models/``), as its manifest names it."""
    from toolsub import datasets

    folder = datasets.toolsub_models_dir()
    if not (folder / MANIFEST).is_file():
        raise ToolsubError(f"--method {SHIPPED}: no model set in {folder}: run `make models` "
                           f"first, or name a method")
    models = ModelSet.load(folder)
    provenance = models[models.actions[0]].shape.training_data.get("provenance", {})
    method = provenance.get("shape_method")
    if not method:
        raise ToolsubError(f"{folder}: its manifest names no shape method; run `make models` "
                           f"again")
    return method


def shape_method(name: str):
    """The shape method ``name`` of :data:`~toolsub.shape_methods.SHAPE_METHODS` that
    ``toolsub train --method`` trains on clouds (``shipped``: the method of the model set
    ``make models`` wrote). Anything else is refused with the names that can be given."""
    shipped = name == SHIPPED
    if shipped:
        name = shipped_method()
    choices = list(SHAPE_METHODS)
    entry = SHAPE_METHODS.get(name)
    if entry is None and shipped:
        raise ToolsubError(f"--method {SHIPPED}: the model set `make models` wrote ships "
                           f"{printable(name)!r}, which trains on objects made in code by the "
                           f"real-object study (`make real-objects`), not on clouds one gives; "
                           f"toolsub train trains one of {', '.join(choices)} (the default is "
                           f"{DEFAULT_METHOD}) or {PAPER_METHOD}")
    if entry is None:
        raise ToolsubError(f"--method {printable(name)!r}: not a shape method that trains on "
                           f"clouds; give one of {', '.join(choices)}, {PAPER_METHOD} (the "
                           f"paper's dual network on ESF), or {SHIPPED} (the method of the "
                           f"model set `make models` wrote; the default is {DEFAULT_METHOD})")
    return entry


def method_rows(entry, files) -> tuple[Features, np.ndarray, object]:
    """``(X, owner, step)`` of a shape method on cloud files: its scoring step's features of
    each cloud and, where the method trains on simulated views, of the cloud's views (its view
    settings, seeded by the file's name, as the real-object study seeds them); ``owner`` gives
    each row's file (index into ``files``); the step is what the saved model scores clouds
    with. A file's rows are cached on disk (:func:`toolsub.features.cache.cached_cloud_rows`:
    by its content, its name, the step, the view settings and the features' code), so the
    same examples trained again are not described again."""
    from dataclasses import asdict

    from toolsub.features.cache import cached_cloud_rows

    step = entry.features.scoring_step()
    settings = entry.features.view_settings() if entry.features.with_views else None
    views = (lambda points, path: cloud_and_views(points, settings, Path(path).name)) \
        if settings is not None else None
    blocks = cached_cloud_rows(files, step, clouds_of=views,
                               settings=asdict(settings) if settings is not None else None)
    owner = np.repeat(np.arange(len(files)), [len(block) for block in blocks])
    return Features(step.kind, np.vstack(blocks)), owner, step


def default_pool() -> list[Path]:
    """The data set's training clouds: its ``shape_labels.csv`` train rows (a data set of
    one's own), else every cloud under ``point_clouds/`` (the authors'); none where neither
    is there."""
    from toolsub import datasets

    if (datasets.data_root() / datasets.SHAPE_LABELS).exists():
        return sorted({datasets.cloud_path(r.name) for r in datasets.shape_labels()
                       if r.split == "train"})
    if (datasets.data_root() / "point_clouds").is_dir():
        return datasets.training_cloud_paths()
    return []


def pool_clouds(pool, given: dict[Path, str]) -> list[Path]:
    """The pool's clouds (``pool`` as :func:`train_action` takes it), each content once and
    none of those given as suitable or unsuitable (``given``: their SHA-256, from
    :func:`check_clouds`), at most :data:`MAX_POOL` (every k-th), each read and checked (a
    TrainingInputError lists the ones that cannot be used; the clouds of ``--pool`` are read
    before anything else is done with them, the data set's after the choice of at most
    :data:`MAX_POOL`). Every file is hashed once."""
    if pool is None:
        return []
    from_data_set = isinstance(pool, str) and pool == DATA_SET_POOL
    files = default_pool() if from_data_set else \
        ply_files([pool] if isinstance(pool, (str, os.PathLike)) else pool)
    digests = check_clouds(files, []) if files and not from_data_set else {}
    seen = set(given.values())
    unique = []
    for path in files:
        if path not in digests:
            digests[path] = sha256_file(path)
        if digests[path] not in seen:
            seen.add(digests[path])
            unique.append(path)
    if len(unique) > MAX_POOL:
        unique = [unique[int(i)] for i in np.linspace(0, len(unique) - 1, MAX_POOL)]
    if unique and from_data_set:
        check_clouds(unique, [], digests)
    return unique


def pool_rows(step, files: Sequence[Path], progress: bool = False) -> Features:
    """The features of each pool cloud, complete (no views), cached on disk by the file's
    content (:mod:`toolsub.features.cache`): the ESF cache for an ESF step, the rows cache
    for any other step; a pool computed once is read back by every later training."""
    from toolsub.features.cache import cached_cloud_rows

    if isinstance(step, EsfStep):
        return Features("esf", cached_esf(files, step, progress=progress))
    blocks = cached_cloud_rows(files, step, progress=progress)
    return Features(step.kind, np.vstack(blocks) if blocks else np.empty((0, step.width())))


def pool_words(pool, count: int) -> str:
    """Where the estimate's pool came from, in words."""
    if isinstance(pool, str) and pool == DATA_SET_POOL:
        return "the data set's training clouds not given"
    return f"the {count} --pool clouds"


def _material_input(action, spectra, materials, readings=None):
    """The readings, their labels and the suitable materials, checked (before any ESF): a SCiO
    export on the SCiO's grid, or given ``readings`` on their own grid."""
    from toolsub.io.scio import read_scio

    suits = suitable_materials_for(action, materials)
    if readings is None:
        scans = read_scio(spectra)
        step = DerivativeStep(SCIO_WAVELENGTHS)
        step.check_grid(scans.wavelengths, f"{spectra}: the readings")
        source = spectra
    else:
        scans, step, source = readings, DerivativeStep(readings.wavelengths), "the readings"
    from toolsub.own_tables import MIN_OTHER_READINGS, MIN_SUITABLE_READINGS

    y = suitability_labels(scans.materials, suits)
    if y.sum() < MIN_SUITABLE_READINGS or (y == 0).sum() < MIN_OTHER_READINGS:
        raise ToolsubError(f"{source}: {int(y.sum())} readings of a suitable material "
                           f"({', '.join(sorted(suits))}) and {int((y == 0).sum())} of others; "
                           f"a material model needs at least {MIN_SUITABLE_READINGS} and "
                           f"{MIN_OTHER_READINGS}")
    return scans, y, suits, step


def _material_model(material_input, schedule, seed, scorer_class, config):
    from toolsub.features.spectra import first_derivative
    from toolsub.models.fit_cache import cached_fit

    scans, y, suits, step = material_input
    X = Features("spectrum-derivative", first_derivative(scans.spectra, scans.wavelengths))
    # The same readings and materials give the same network, whatever the clouds: a later
    # training on them reads it back (toolsub.models.fit_cache).
    scorer = cached_fit(scorer_class(with_schedule(config, schedule), schedule=schedule,
                                     random_state=seed), X, y, scans.objects)
    return ModalityModel(scorer, step, {"source": "toolsub train", "schedule": schedule,
                                        "materials": sorted(suits),
                                        **fingerprint(X, y, scans.objects)})


def with_estimate(facts: dict, scorer, X, y, groups, seed: int, estimate: bool = True,
                  progress: bool = False, measured=None, pool=None,
                  pool_source: str = "") -> dict:
    """``facts`` (a model's training_data) with the cross-validated estimate of ``scorer``
    on the rows it was fitted on (``X``: the features of the final fit, reused, so no ESF is
    recomputed) under ``"estimate"``; with ``estimate=False``, a record that it was skipped.
    A network's folds (seconds of fitting each, under any schedule but ``quick``) are fitted
    by one worker process per core (:func:`toolsub.estimate.fold_workers`; the numbers are
    the same as one process's)."""
    from toolsub.estimate import ESTIMATE_KEY, MAX_FOLDS, cross_validated_estimate, fold_workers
    from toolsub.shape_methods import NETWORKS

    if not estimate:
        return {**facts, ESTIMATE_KEY: {"status": "skipped", "why": "--no-estimate"}}
    report = (lambda line: print(f"toolsub: {line}", file=sys.stderr, flush=True)) \
        if progress else None
    # Other fits (trees, neighbours, a linear model) take well under the seconds a worker
    # process takes to start, as does a network's quick schedule.
    slow = getattr(scorer, "kind", None) in NETWORKS and \
        getattr(scorer, "schedule", QUICK) != QUICK
    workers = fold_workers(MAX_FOLDS) if slow else 1
    return {**facts, ESTIMATE_KEY: cross_validated_estimate(scorer, X, y, groups, seed=seed,
                                                            progress=report,
                                                            measured=measured, pool=pool,
                                                            pool_source=pool_source,
                                                            workers=workers)}
