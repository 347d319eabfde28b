"""The method registry: every method and every experiment-3 score source is one frozen entry.

>>> from toolsub.experiments import methods
>>> m = methods.get("dual+views")        # Method: label, colour, inputs, how to build it
>>> m.label, m.seeded, m.paper
>>> scorer = m.build("shape", m.config("shape"), schedule="fast", seed=0)
>>> methods.for_experiment("exp1")       # the methods experiment 1 runs, in table order
>>> methods.register(Method(...))        # a new method: it appears in every table and figure

Drivers, cells, the report, the figures and the notebooks read this module; nothing else
spells a method's name. A method says *what* it is (label, colour, modality, whether it is
seeded, whether it is one of the paper's) and *how* to run it: the factory that builds its
unfitted scorer from a config, and which inputs it trains and scores on (``shape_input``: the
authors' ESF rows, toolsub's stable ESF of the clouds, the same plus simulated views, or
superquadric parameters). Released methods are loaded, not built.

Experiment 3 combines a shape method with a material method: a :class:`Source`, also data.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from toolsub.errors import ToolsubError
from toolsub.models.config import (MATERIAL_DUAL, MATERIAL_MULTICLASS, MATERIAL_SIMPLE,
                                   SHAPE_DUAL, SHAPE_SIMPLE)

#: What a shape method trains and scores on (experiment 1): the authors' ESF rows, toolsub's
#: stable ESF of the clouds, the same with each training object's simulated views (cameras
#: anywhere on a sphere, or above a table as the real scans were taken), toolsub's descriptor
#: blocks (``descriptors``) with views from above, or superquadric parameters of the clouds.
SHAPE_INPUTS = ("authors-esf", "stable-esf", "stable-esf+views", "stable-esf+above",
                "descriptors+above", "superquadric")
#: The view kind each shape input trains on (None: the complete clouds only).
INPUT_VIEWS = {"stable-esf+views": "sphere", "stable-esf+above": "above",
               "descriptors+above": "above"}

SHAPE, MATERIAL = "shape", "material"
EXP1, EXP2 = "exp1", "exp2"

Factory = Callable[[object, str, int], object]


@dataclass(frozen=True)
class Method:
    """One method of the experiments.

    ``factory(config, schedule, seed)`` builds the unfitted scorer (None for a released
    method, which is loaded); ``configs`` maps a modality to the config it is built with.
    ``seeded``: trained once per seed (else once, as seed 0). ``paper``: one of the paper's
    methods (the paper's figures show these); ``paper_as``: whose number in the paper it is
    compared with (the released networks are the paper's Dual NN). ``saves_model``: the
    fitted scorer is kept for experiment 3. ``all_actions``: one fit serves every action
    (a material classifier), its decision is its most probable material.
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
    shape_input: str = "authors-esf"
    saves_model: bool = False
    paper_as: str | None = None
    #: One scorer for all actions (a material classifier, read through the action table).
    all_actions: bool = False
    #: With ``shape_input="descriptors+above"``: the descriptor blocks, in
    #: :mod:`toolsub.features.descriptors`' order.
    descriptors: tuple[str, ...] = ()
    #: A material method's feature step as saved in a manifest (None: the first derivative,
    #: as the paper's networks).
    material_step: Mapping | None = None
    #: The experiment-1 protocols it runs under (the real-object methods: the clean one).
    protocols: tuple[str, ...] = ("paper", "clean")

    def __post_init__(self):
        if self.shape_input not in SHAPE_INPUTS:
            raise ToolsubError(f"method {self.name!r}: shape_input {self.shape_input!r} is "
                               f"not one of {', '.join(SHAPE_INPUTS)}")
        if (self.shape_input == "descriptors+above") != bool(self.descriptors):
            raise ToolsubError(f"method {self.name!r}: descriptors go with shape_input "
                               f"'descriptors+above' and only with it")
        object.__setattr__(self, "configs", MappingProxyType(dict(self.configs)))

    @property
    def released(self) -> bool:
        """Loaded from the authors' release rather than trained."""
        return self.factory is None

    @property
    def uses_views(self) -> bool:
        return self.shape_input in INPUT_VIEWS

    @property
    def views(self) -> str | None:
        """The kind of simulated views it trains on ("sphere", "above"), None for none."""
        return INPUT_VIEWS.get(self.shape_input)

    @property
    def uses_stable_esf(self) -> bool:
        return self.shape_input in ("stable-esf", "stable-esf+views", "stable-esf+above")

    def config(self, modality: str):
        try:
            return self.configs[modality]
        except KeyError:
            raise ToolsubError(f"method {self.name!r} has no {modality} config") from None

    def build(self, modality: str, config, schedule: str, seed: int):
        """The unfitted scorer of one cell."""
        if self.factory is None:
            raise ToolsubError(f"method {self.name!r} is released: load it, do not build it")
        return self.factory(config, schedule, seed)

    def seeds(self, seeds) -> tuple[int, ...]:
        """The seeds this method runs for, of the run's ``seeds``."""
        return tuple(seeds) if self.seeded else (0,)

    def paper_key(self) -> str:
        return self.paper_as or self.name


@dataclass(frozen=True)
class Source:
    """A score source of experiment 3: the shape scorer of ``shape`` (experiment 1, clean
    protocol) beside the material scorer of ``material`` (experiment 2), for every action."""

    name: str
    label: str
    shape: str
    material: str
    #: Compared with the paper's pipeline and one another (``sources_posthoc.csv``).
    compared: bool = False
    #: The paper's own pipeline (on the authors' ESF rows): what the paper's numbers measure.
    paper: bool = False
    #: May be selected as the project's variant for real objects (a toolsub-trained shape
    #: scorer; chosen on training-side data, see :mod:`toolsub.experiments.selection`).
    candidate: bool = False

    @property
    def seeded(self) -> bool:
        return get(self.shape).seeded or get(self.material).seeded


# --- factories (lazy imports: the registry itself needs neither TensorFlow nor the models) --

def _dual(config, schedule: str, seed: int):
    from toolsub.models import DualScorer

    return DualScorer(config, schedule=schedule, random_state=seed)


def _simple(config, schedule: str, seed: int):
    from toolsub.models import SimpleScorer

    return SimpleScorer(config, schedule=schedule, random_state=seed)


def _multiclass(config, schedule: str, seed: int):
    from toolsub.actions import ACTIONS
    from toolsub.models.simple import MulticlassScorer

    return MulticlassScorer(ACTIONS[0], config, schedule=schedule, random_state=seed)


def _superquadric(config, schedule: str, seed: int):
    from toolsub.models import SuperquadricScorer

    return SuperquadricScorer()


def _chemometric(config, schedule: str, seed: int):
    from toolsub.actions import ACTIONS
    from toolsub.models import ChemometricScorer

    return ChemometricScorer(ACTIONS[0], C=CHEMOMETRIC_C, random_state=seed)


#: The chemometric classifier's chain and C: chosen by grouped cross-validation over the
#: experiment-2 training readings without the 58 test readings (``python
#: benchmarks/chemometric_choice.py``; there only foam and plastic remain, so the choice is
#: weak evidence: docs/experiments.md).
CHEMOMETRIC_CHAIN = ({"name": "snv"}, {"name": "sg1", "window": 11, "polyorder": 2})
CHEMOMETRIC_C = 1.0


def _neighbours(config, schedule: str, seed: int):
    from toolsub.models import NeighbourScorer

    return NeighbourScorer(k=3)


# --- the registry -------------------------------------------------------------------------

_METHODS: dict[str, Method] = {}
_SOURCES: dict[str, Source] = {}


def register(method: Method, replace: bool = False) -> Method:
    """Add ``method`` to the registry (``replace=True`` to redefine one)."""
    if method.name in _METHODS and not replace:
        raise ToolsubError(f"method {method.name!r} is registered already")
    _METHODS[method.name] = method
    return method


def unregister(name: str) -> None:
    _METHODS.pop(name, None)


def register_source(source: Source, replace: bool = False) -> Source:
    if source.name in _SOURCES and not replace:
        raise ToolsubError(f"source {source.name!r} is registered already")
    _SOURCES[source.name] = source
    return source


def _lookup(table: dict, name: str, kind: str):
    try:
        return table[name]
    except KeyError:
        raise ToolsubError(f"unknown {kind} {name!r}; the {kind}s are "
                           f"{', '.join(table)}") from None


def get(name: str) -> Method:
    """The method called ``name``; an unknown name lists the known ones."""
    return _lookup(_METHODS, name, "method")


def all_methods() -> tuple[Method, ...]:
    return tuple(_METHODS.values())


def for_experiment(experiment: str, names=()) -> tuple[Method, ...]:
    """The methods of ``experiment`` in registry order, or those of ``names`` (METHODS=...),
    checked."""
    here = [m for m in _METHODS.values() if experiment in m.experiments]
    if not names:
        return tuple(here)
    known = {m.name for m in here}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ToolsubError(f"METHODS: unknown {unknown} for {experiment}; its methods are "
                           f"{', '.join(m.name for m in here)}")
    return tuple(m for m in here if m.name in names)


def label(name: str) -> str:
    """A method's or a source's label (the name itself for anything unregistered)."""
    if name in _METHODS:
        return _METHODS[name].label
    if name in _SOURCES:
        return _SOURCES[name].label
    return name


def source_label(name: str) -> str:
    """A source's label (experiment 3), the name itself for an unregistered one."""
    return _SOURCES[name].label if name in _SOURCES else name


def colour(name: str) -> str:
    return _METHODS[name].colour if name in _METHODS else "0.5"


def source(name: str) -> Source:
    """The experiment-3 source called ``name``; an unknown name lists the known ones."""
    return _lookup(_SOURCES, name, "source")


def sources() -> tuple[Source, ...]:
    return tuple(_SOURCES.values())


def paper_source() -> Source:
    """The source that is the paper's own pipeline."""
    return next(s for s in _SOURCES.values() if s.paper)


for _method in (
    Method("dual", "Dual NN, retrained", "tab:blue", (SHAPE, MATERIAL), (EXP1, EXP2),
           seeded=True, paper=True, factory=_dual,
           configs={SHAPE: SHAPE_DUAL, MATERIAL: MATERIAL_DUAL}, saves_model=True),
    Method("published", "Dual NN, released weights", "tab:purple", (SHAPE, MATERIAL),
           (EXP1, EXP2), seeded=False, paper=True, paper_as="dual"),
    Method("simple", "Simple NN", "tab:orange", (SHAPE, MATERIAL), (EXP1, EXP2), seeded=True,
           paper=True, factory=_simple,
           configs={SHAPE: SHAPE_SIMPLE, MATERIAL: MATERIAL_SIMPLE}, saves_model=True),
    Method("superquadric", "Superquadrics (Abelha et al.)", "tab:green", (SHAPE,), (EXP1,),
           seeded=False, paper=True, factory=_superquadric, shape_input="superquadric"),
    Method("multiclass", "Multi-class classifier (Erickson et al.)", "tab:red", (MATERIAL,),
           (EXP2,), seeded=True, paper=True, factory=_multiclass,
           configs={MATERIAL: MATERIAL_MULTICLASS}, all_actions=True, saves_model=True),
    Method("chemometric", "Chemometric classifier: SNV + Savitzky-Golay, logistic regression "
           "(toolsub)", "tab:cyan", (MATERIAL,), (EXP2,), seeded=False, paper=False,
           factory=_chemometric, all_actions=True, saves_model=True,
           material_step={"kind": "spectrum-chemometric:snv+sg1(w=11,p=2)",
                          "chain": list(CHEMOMETRIC_CHAIN)}),
    Method("dual+stable", "Dual NN, stable ESF (toolsub)", "tab:cyan", (SHAPE,), (EXP1,),
           seeded=True, paper=False, factory=_dual, configs={SHAPE: SHAPE_DUAL},
           shape_input="stable-esf", saves_model=True),
    Method("dual+views", "Dual NN, stable ESF + simulated views (toolsub)", "navy", (SHAPE,),
           (EXP1,), seeded=True, paper=False, factory=_dual,
           configs={SHAPE: SHAPE_DUAL}, shape_input="stable-esf+views",
           saves_model=True),
    Method("simple+views", "Simple NN, stable ESF + simulated views (toolsub)", "tab:brown",
           (SHAPE,), (EXP1,), seeded=True, paper=False, factory=_simple,
           configs={SHAPE: SHAPE_SIMPLE}, shape_input="stable-esf+views",
           saves_model=True),
    # For the real objects (declared before experiment 3 was run on them): views taken as
    # the real scans were, descriptors beyond ESF, a neighbour vote. Clean protocol only.
    Method("dual+above", "Dual NN, stable ESF + views from above (toolsub)", "darkgreen",
           (SHAPE,), (EXP1,), seeded=True, paper=False, factory=_dual,
           configs={SHAPE: SHAPE_DUAL}, shape_input="stable-esf+above", saves_model=True,
           protocols=("clean",)),
    Method("simple+above", "Simple NN, stable ESF + views from above (toolsub)", "olive",
           (SHAPE,), (EXP1,), seeded=True, paper=False, factory=_simple,
           configs={SHAPE: SHAPE_SIMPLE}, shape_input="stable-esf+above", saves_model=True,
           protocols=("clean",)),
    Method("neighbours+above", "Neighbour vote, stable ESF + views from above (toolsub)",
           "tab:pink", (SHAPE,), (EXP1,), seeded=False, paper=False, factory=_neighbours,
           shape_input="stable-esf+above", saves_model=True, protocols=("clean",)),
    Method("simple+descriptors", "Simple NN, ESF + D2 + FPFH + extents, views from above "
           "(toolsub)", "tab:olive", (SHAPE,), (EXP1,), seeded=True, paper=False,
           factory=_simple, configs={SHAPE: SHAPE_SIMPLE}, shape_input="descriptors+above",
           descriptors=("esf", "d2", "fpfh", "extent"), saves_model=True,
           protocols=("clean",)),
    Method("neighbours+descriptors", "Neighbour vote, ESF + D2 + FPFH + extents, views from "
           "above (toolsub)", "tab:gray", (SHAPE,), (EXP1,), seeded=False, paper=False,
           factory=_neighbours, shape_input="descriptors+above",
           descriptors=("esf", "d2", "fpfh", "extent"), saves_model=True,
           protocols=("clean",)),
    Method("simple+geometry", "Simple NN, D2 + FPFH + extents (no ESF), views from above "
           "(toolsub)", "gold", (SHAPE,), (EXP1,), seeded=True, paper=False, factory=_simple,
           configs={SHAPE: SHAPE_SIMPLE}, shape_input="descriptors+above",
           descriptors=("d2", "fpfh", "extent"), saves_model=True, protocols=("clean",)),
):
    register(_method)

#: The declared score sources of experiment 3 (a data file, written before experiment 3 was
#: run on them: every row is reported, see docs/experiments.md).
SOURCES_FILE = "exp3_sources.csv"


def read_sources() -> list[Source]:
    """The sources of :data:`SOURCES_FILE`, in its order."""
    import csv
    from importlib import resources

    text = resources.files("toolsub.resources").joinpath(SOURCES_FILE).read_text()
    rows = csv.DictReader(line for line in text.splitlines() if not line.startswith("#"))
    flags = ("compared", "paper", "candidate")
    out = []
    for r in rows:
        bad = [f for f in flags if r[f].strip() not in ("0", "1")]
        if bad:
            raise ToolsubError(f"{SOURCES_FILE}: source {r['name']!r}: {', '.join(bad)} must be "
                               f"0 or 1")
        out.append(Source(r["name"], r["label"], r["shape"], r["material"],
                          **{f: r[f].strip() == "1" for f in flags}))
    return out


for _source in read_sources():
    register_source(_source)
