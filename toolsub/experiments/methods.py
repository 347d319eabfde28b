"""The method registry: every method and every experiment-3 score source is one frozen entry.

>>> from toolsub.experiments import methods
>>> m = methods.get("dual")                  # Method: label, colour, features, how to build it
>>> m.label, m.seeded, m.paper, m.features
>>> scorer = m.build("shape", m.config("shape"), schedule="fast", seed=0)
>>> methods.for_experiment("exp1")           # the paper's methods of experiment 1, in order
>>> methods.for_experiment("exp1", study="real-objects")   # a study's methods of the same kind

Drivers, cells, the report, the figures and the notebooks read this module; nothing else
spells a method's name. A method says *what* it is (label, colour, modality, whether it is
seeded, whether it is one of the paper's, the study it belongs to) and *how* to run it: the
factory that builds its unfitted scorer from a config and its hyperparameters (``params``),
and, for a shape method, its feature specification (``features``, a
:class:`~toolsub.experiments.shape_features.ShapeFeatures`: what it trains and scores on, saved
in every fitted model's manifest). Released methods are loaded, not built.

The paper's methods are declared here. A study beyond the paper declares its own in a module
of its own that calls :func:`register` when it is imported: whatever runs the study imports it
(and so does each worker process, through the study's work functions), so the code
fingerprint sees every module that registers a method. A user's own module is named in
``TOOLSUB_METHODS`` (comma-separated): those modules are imported on the first lookup in every
process, the experiments' worker processes included, so a method registered that way runs
with ``JOBS`` > 1 too.

Experiment 3 combines a shape method with a material method: a :class:`Source`, also data;
its label is derived from its two methods' labels.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib import import_module
from types import MappingProxyType

from toolsub.errors import ToolsubError
from toolsub.experiments.shape_features import AUTHORS_ESF, ShapeFeatures, SuperquadricFits
from toolsub.models.config import (MATERIAL_DUAL, MATERIAL_MULTICLASS, MATERIAL_SIMPLE,
                                   SHAPE_DUAL, SHAPE_SIMPLE)

SHAPE, MATERIAL = "shape", "material"
EXP1, EXP2 = "exp1", "exp2"
#: Environment variable naming modules of one's own that register methods (comma-separated).
MODULES_VARIABLE = "TOOLSUB_METHODS"

#: ``factory(config, schedule, seed, action=..., **params)`` -> an unfitted scorer.
Factory = Callable[..., object]


@dataclass(frozen=True)
class Method:
    """One method of the experiments.

    ``factory(config, schedule, seed, action=action, **params)`` builds the unfitted scorer
    (None for a released method, which is loaded); ``configs`` maps a modality to the config
    it is built with, ``params`` holds its other hyperparameters (a neighbour count, a
    regularisation strength), so everything that makes the method is in its entry.
    ``features``: a shape method's feature specification (default: the authors' ESF rows).
    ``seeded``: trained once per seed (else once, as seed 0). ``paper``: one of the paper's
    methods (the paper's figures show these); ``paper_as``: whose number in the paper it is
    compared with (the released networks are the paper's Dual NN). ``saves_model``: the
    fitted scorer is kept for experiment 3. ``all_actions``: one fit serves every action
    (a material classifier), its decision is its most probable material. ``study``: None for
    the paper's own methods (``make exp1 exp2 exp3`` runs those); else the study beyond the
    paper that runs it (its own make target).
    """

    name: str
    label: str
    colour: str
    modalities: tuple[str, ...]
    experiments: tuple[str, ...]
    seeded: bool
    paper: bool
    factory: Factory | None = None
    configs: Mapping[str, object] = field(default_factory=dict)
    params: Mapping[str, object] = field(default_factory=dict)
    features: ShapeFeatures | None = None
    saves_model: bool = False
    paper_as: str | None = None
    all_actions: bool = False
    #: A material method's feature step as saved in a manifest (None: the first derivative,
    #: as the paper's networks).
    material_step: Mapping | None = None
    #: The experiment-1 protocols it runs under (the real-object methods: the clean one).
    protocols: tuple[str, ...] = ("paper", "clean")
    #: Its fit depends only on the training rows, their labels and the seed, not on the name
    #: of the protocol or action it is fitted for: cells that would fit the same rows share one
    #: fit (``exp1.PROTOCOL_SHARING``, ``exp2.ACTION_SHARING``). A method whose factory or
    #: features read the action or protocol leaves it False.
    shares_fits: bool = False
    study: str | None = None

    def __post_init__(self):
        if SHAPE in self.modalities:
            features = self.features if self.features is not None else AUTHORS_ESF
            if not isinstance(features, ShapeFeatures):
                raise ToolsubError(f"method {self.name!r}: features must be a ShapeFeatures "
                                   f"(toolsub.experiments.shape_features), not "
                                   f"{type(features).__name__}")
            object.__setattr__(self, "features", features)
        elif self.features is not None:
            raise ToolsubError(f"method {self.name!r}: only a shape method has shape features")
        if self.paper and self.study is not None:
            raise ToolsubError(f"method {self.name!r}: a paper method belongs to no study")
        object.__setattr__(self, "configs", MappingProxyType(dict(self.configs)))
        object.__setattr__(self, "params", MappingProxyType(dict(self.params)))

    @property
    def released(self) -> bool:
        """Loaded from the authors' release rather than trained."""
        return self.factory is None

    def config(self, modality: str):
        try:
            return self.configs[modality]
        except KeyError:
            raise ToolsubError(f"method {self.name!r} has no {modality} config") from None

    def build(self, modality: str, config, schedule: str, seed: int, action: str | None = None):
        """The unfitted scorer of one cell (``action``: the action it is fitted for; a
        classifier of every action starts from the data set's first)."""
        if self.factory is None:
            raise ToolsubError(f"method {self.name!r} is released: load it, do not build it")
        return self.factory(config, schedule, seed, action=action, **self.params)

    def seeds(self, seeds) -> tuple[int, ...]:
        """The seeds this method runs for, of the run's ``seeds``."""
        return tuple(seeds) if self.seeded else (0,)

    def paper_key(self) -> str:
        return self.paper_as or self.name


@dataclass(frozen=True)
class Source:
    """A score source of experiment 3: the shape scorer of ``shape`` (experiment 1, clean
    protocol) beside the material scorer of ``material`` (experiment 2), for every action.
    Its label is derived from the two methods'."""

    name: str
    shape: str
    material: str
    #: Compared with the paper's pipeline and one another (``sources_posthoc.csv``).
    compared: bool = False
    #: The paper's own pipeline (on the authors' ESF rows): what the paper's numbers measure.
    paper: bool = False
    #: May be selected as the project's variant for real objects (a toolsub-trained shape
    #: scorer, chosen on training-side data by the real-object study).
    candidate: bool = False
    study: str | None = None

    @property
    def label(self) -> str:
        shape, material = get(self.shape), get(self.material)
        if self.shape == self.material:
            return f"{shape.label} (shape and material)"
        return f"{shape.label}, beside {material.label} for material"

    @property
    def seeded(self) -> bool:
        return get(self.shape).seeded or get(self.material).seeded


# --- factories (lazy imports: the registry itself needs neither TensorFlow nor the models) --

def build_dual(config, schedule: str, seed: int, action: str | None = None):
    from toolsub.models import DualScorer

    return DualScorer(config, schedule=schedule, random_state=seed)


def build_simple(config, schedule: str, seed: int, action: str | None = None):
    from toolsub.models import SimpleScorer

    return SimpleScorer(config, schedule=schedule, random_state=seed)


def _multiclass(config, schedule: str, seed: int, action: str | None = None):
    from toolsub import datasets
    from toolsub.models.simple import MulticlassScorer

    # The data set's table: its materials are the classes, its actions what a fit scores.
    return MulticlassScorer(action, config, schedule=schedule, random_state=seed,
                            table=datasets.action_table())


def _superquadric(config, schedule: str, seed: int, action: str | None = None, *, k: int):
    from toolsub.models import SuperquadricNeighbourVoteScorer

    return SuperquadricNeighbourVoteScorer(k=k)


# --- the registry -------------------------------------------------------------------------

_METHODS: dict[str, Method] = {}
_SOURCES: dict[str, Source] = {}
_LOADED: list[str] = []


def register(method: Method, replace: bool = False) -> Method:
    """Add ``method`` to the registry (``replace=True`` to redefine one). Call it in a module
    named in ``TOOLSUB_METHODS`` so that worker processes know the method too."""
    if method.name in _METHODS and not replace:
        raise ToolsubError(f"method {method.name!r} is registered already")
    _METHODS[method.name] = method
    return method


def unregister(name: str) -> None:
    _METHODS.pop(name, None)


def register_source(source: Source, replace: bool = False) -> Source:
    if source.name in _SOURCES and not replace:
        raise ToolsubError(f"source {source.name!r} is registered already")
    for name in (source.shape, source.material):
        get(name)  # an unknown method fails here, listing the known ones
    _SOURCES[source.name] = source
    return source


def method_modules() -> tuple[str, ...]:
    """A user's own modules that register methods: those of ``TOOLSUB_METHODS``."""
    return tuple(m.strip() for m in os.environ.get(MODULES_VARIABLE, "").split(",")
                 if m.strip())


def load_modules() -> None:
    """Import the modules of ``TOOLSUB_METHODS`` (once each): every lookup calls it, in the
    driver and in each worker process, which inherits the variable."""
    for module in method_modules():
        if module in _LOADED:
            continue
        _LOADED.append(module)
        try:
            import_module(module)
        except ImportError as exc:
            _LOADED.remove(module)
            raise ToolsubError(f"{MODULES_VARIABLE}: cannot import {module!r} ({exc})") from None


def _lookup(table: dict, name: str, kind: str):
    load_modules()
    try:
        return table[name]
    except KeyError:
        raise ToolsubError(f"unknown {kind} {name!r}; the {kind}s are "
                           f"{', '.join(table)}") from None


def get(name: str) -> Method:
    """The method called ``name``; an unknown name lists the known ones."""
    return _lookup(_METHODS, name, "method")


def all_methods() -> tuple[Method, ...]:
    load_modules()
    return tuple(_METHODS.values())


def for_experiment(experiment: str, names=(), study: str | None = None) -> tuple[Method, ...]:
    """The methods of ``experiment`` that ``study`` runs (None: the paper's own), in registry
    order, or those of ``names`` (METHODS=...), checked."""
    load_modules()
    here = [m for m in _METHODS.values() if experiment in m.experiments and m.study == study]
    if not names:
        return tuple(here)
    known = {m.name for m in here}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ToolsubError(f"METHODS: unknown {unknown} for {experiment}; its methods are "
                           f"{', '.join(m.name for m in here)}")
    return tuple(m for m in here if m.name in names)


def runnable(chosen, named=(), readings: bool = False) -> tuple[Method, ...]:
    """``chosen`` as the data set can run them: the released networks are left out (with a
    line saying so) where it has no release for them (:func:`toolsub.datasets.has_release`:
    a data set of one's own, other actions; ``readings``: a material experiment, which also
    needs the authors' readings); where ``named`` (METHODS) asks for one, a ToolsubError says
    why it cannot run."""
    from toolsub import datasets

    dropped = [m.name for m in chosen if m.released]
    if not dropped or datasets.has_release(readings):
        return tuple(chosen)
    why = (f"the released networks ({', '.join(dropped)}) need the authors' data layout with "
           f"its release ({datasets.published_dir()}, from `make data`): the paper's actions"
           + (" and the SCiO's readings" if readings else ""))
    if any(name in dropped for name in named):
        raise ToolsubError(f"METHODS: {why}; leave them out of METHODS for this data set")
    print(f"left out: {why}")
    return tuple(m for m in chosen if not m.released)


def label(name: str) -> str:
    """A method's or a source's label (the name itself for anything unregistered)."""
    load_modules()
    if name in _METHODS:
        return _METHODS[name].label
    if name in _SOURCES:
        return _SOURCES[name].label
    return name


def source_label(name: str) -> str:
    """A source's label (experiment 3), the name itself for an unregistered one."""
    load_modules()
    return _SOURCES[name].label if name in _SOURCES else name


def colour(name: str) -> str:
    load_modules()
    return _METHODS[name].colour if name in _METHODS else "0.5"


def source(name: str) -> Source:
    """The experiment-3 source called ``name``; an unknown name lists the known ones."""
    return _lookup(_SOURCES, name, "source")


def sources(study: str | None = None, every: bool = False) -> tuple[Source, ...]:
    """The sources of ``study`` (None: the paper's own), or ``every`` source."""
    load_modules()
    return tuple(s for s in _SOURCES.values() if every or s.study == study)


def paper_source() -> Source:
    """The source that is the paper's own pipeline (the one lookup of it)."""
    return next(s for s in sources() if s.paper)


#: The paper's methods (``make exp1 exp2 exp3``).
for _method in (
    Method("dual", "Dual NN, retrained", "tab:blue", (SHAPE, MATERIAL), (EXP1, EXP2),
           seeded=True, paper=True, factory=build_dual,
           configs={SHAPE: SHAPE_DUAL, MATERIAL: MATERIAL_DUAL}, saves_model=True,
           shares_fits=True),
    Method("published", "Dual NN, released weights", "tab:purple", (SHAPE, MATERIAL),
           (EXP1, EXP2), seeded=False, paper=True, paper_as="dual"),
    Method("simple", "Simple NN", "tab:orange", (SHAPE, MATERIAL), (EXP1, EXP2), seeded=True,
           paper=True, factory=build_simple,
           configs={SHAPE: SHAPE_SIMPLE, MATERIAL: MATERIAL_SIMPLE}, saves_model=True,
           shares_fits=True),
    Method("superquadric", "Superquadrics (Abelha et al.)", "tab:green", (SHAPE,), (EXP1,),
           seeded=False, paper=True, factory=_superquadric, params={"k": 5},
           features=SuperquadricFits(), shares_fits=True),
    Method("multiclass", "Multi-class classifier (Erickson et al.)", "tab:red", (MATERIAL,),
           (EXP2,), seeded=True, paper=True, factory=_multiclass,
           configs={MATERIAL: MATERIAL_MULTICLASS}, all_actions=True, saves_model=True),
):
    register(_method)

#: The paper's sources of experiment 3: its own pipeline, and the networks retrained here.
for _source in (Source("published", "published", "published", compared=True, paper=True),
                Source("retrained", "dual", "dual")):
    register_source(_source)
