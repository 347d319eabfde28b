"""The real-object study's methods and score sources (registered on import by the registry,
:data:`toolsub.experiments.methods.STUDY_MODULES`).

Shape scorers for partial, noisy clouds (stable ESF, simulated views, views from above as the
real scans were taken, descriptor blocks, neighbour votes) and a chemometric material
classifier; each entry carries its features (:class:`~toolsub.studies.real_objects.banks.
BankFeatures`) and its hyperparameters. The study's score sources are the rows of
:data:`SOURCES_FILE`, declared before experiment 3 was run on them (every row is reported).
"""

from __future__ import annotations

from toolsub.experiments.methods import (EXP1, EXP2, MATERIAL, SHAPE, Method, Source,
                                         build_dual, build_simple, register, register_source)
from toolsub.models.config import SHAPE_DUAL, SHAPE_SIMPLE
from toolsub.studies.real_objects.banks import BankFeatures

STUDY = "real-objects"
#: The declared score sources of the study (a data file: every row is reported).
SOURCES_FILE = "real_object_sources.csv"
#: The chemometric classifier's chain and C: chosen by grouped cross-validation over the
#: experiment-2 training readings without the 58 test readings (``make bench-chemometric``;
#: there only foam and plastic remain, so the choice is weak evidence: docs/experiments.md).
CHEMOMETRIC_CHAIN = ({"name": "snv"}, {"name": "sg1", "window": 11, "polyorder": 2})
CHEMOMETRIC_C = 1.0
ALL_BLOCKS = ("esf", "d2", "fpfh", "extent")


def _neighbours(config, schedule: str, seed: int, action: str | None = None, *, k: int):
    from toolsub.models import NeighbourScorer

    return NeighbourScorer(k=k)


def _linear(config, schedule: str, seed: int, action: str | None = None, *, C: float):
    from toolsub.models.linear import LinearScorer

    return LinearScorer(C=C)


def _boosted(config, schedule: str, seed: int, action: str | None = None, **params):
    from toolsub.models.boosted import BoostedScorer

    return BoostedScorer(**params)


def _cue_rule(config, schedule: str, seed: int, action: str | None = None):
    from toolsub.models import CueRuleScorer

    return CueRuleScorer(action)


def _chemometric(config, schedule: str, seed: int, action: str | None = None, *,
                 C: float):
    from toolsub.models import ChemometricScorer

    return ChemometricScorer(action, C=C, random_state=seed)


#: The hyperparameters of the study's scorers that are not networks (fixed before any run);
#: the factories above take them from the entries only, so that each lives here once.
NEIGHBOURS = {"k": 3}
LINEAR = {"C": 1.0}
#: Gradient-boosted trees over the cues: scikit-learn's usual learning rate and leaf count,
#: 200 trees, leaves of at least 20 rows (a few objects' views), fixed before any run.
BOOSTED = {"trees": 200, "learning_rate": 0.1, "leaves": 15, "min_leaf": 20, "l2": 1.0}


def _shape(name: str, label: str, colour: str, factory, features: BankFeatures,
           params: dict | None = None) -> Method:
    """A study shape method (seeded when it trains a network; a neighbour vote or a linear
    model is not: their fits are deterministic)."""
    network = factory in (build_dual, build_simple)
    configs = {SHAPE: SHAPE_DUAL if factory is build_dual else SHAPE_SIMPLE} if network else {}
    return Method(name, label, colour, (SHAPE,), (EXP1,), seeded=network, paper=False,
                  factory=factory, configs=configs,
                  params={} if network else dict(NEIGHBOURS if params is None else params),
                  features=features, saves_model=True, protocols=("clean",), study=STUDY)


STABLE = BankFeatures("sphere")
SPHERE_VIEWS = BankFeatures("sphere", with_views=True)
ABOVE = BankFeatures("above", ("esf",), with_views=True)
DESCRIPTORS = BankFeatures("above", ALL_BLOCKS, with_views=True)
GEOMETRY = BankFeatures("above", ("d2", "fpfh", "extent"), with_views=True)
#: The functional cues (toolsub.features.cues) of views from above: alone, and beside the
#: descriptor blocks other than ESF (whose eight draws per cloud would cost the study's time
#: budget more than a linear model gains from 640 more columns).
CUES = BankFeatures("above", ("cues",), with_views=True)
GEOMETRY_CUES = BankFeatures("above", ("d2", "fpfh", "extent", "cues"), with_views=True)
#: The grasp and action parts (toolsub.features.parts) beside the cues, and beside the
#: selected variant's columns (declared before experiment 3 was run on them).
CUES_PARTS = BankFeatures("above", ("cues", "parts"), with_views=True)
GEOMETRY_CUES_PARTS = BankFeatures("above", ("d2", "fpfh", "extent", "cues", "parts"),
                                   with_views=True)

# Every study method trains under the clean protocol only: the paper protocol's training
# tables hold experiment-1 test objects, a leak the paper's own rows keep for fidelity and a
# study beyond the paper has no reason to repeat (it also halved these three methods' fits).
for _method in (
    _shape("dual+stable", "Dual NN, stable ESF (toolsub)", "tab:cyan", build_dual, STABLE),
    _shape("dual+views", "Dual NN, stable ESF + simulated views (toolsub)", "navy", build_dual,
           SPHERE_VIEWS),
    _shape("simple+views", "Simple NN, stable ESF + simulated views (toolsub)", "tab:brown",
           build_simple, SPHERE_VIEWS),
    # For the real objects (declared before experiment 3 was run on them): views taken as
    # the real scans were, descriptors beyond ESF, a neighbour vote.
    _shape("dual+above", "Dual NN, stable ESF + views from above (toolsub)", "darkgreen",
           build_dual, ABOVE),
    _shape("simple+above", "Simple NN, stable ESF + views from above (toolsub)", "olive",
           build_simple, ABOVE),
    _shape("neighbours+above", "Neighbour vote, stable ESF + views from above (toolsub)",
           "tab:pink", _neighbours, ABOVE),
    _shape("simple+descriptors", "Simple NN, ESF + D2 + FPFH + extents, views from above "
           "(toolsub)", "tab:olive", build_simple, DESCRIPTORS),
    _shape("neighbours+descriptors", "Neighbour vote, ESF + D2 + FPFH + extents, views from "
           "above (toolsub)", "tab:gray", _neighbours, DESCRIPTORS),
    _shape("simple+geometry", "Simple NN, D2 + FPFH + extents (no ESF), views from above "
           "(toolsub)", "gold", build_simple, GEOMETRY),
    # Functional cues (declared in docs/experiments.md before experiment 3 was run on them).
    _shape("linear+cues", "Linear model, functional cues, views from above (toolsub)",
           "crimson", _linear, CUES, LINEAR),
    _shape("neighbours+cues", "Neighbour vote, functional cues, views from above (toolsub)",
           "salmon", _neighbours, CUES),
    _shape("linear+geometry+cues", "Linear model, D2 + FPFH + extents + functional cues, views "
           "from above (toolsub)", "darkorange", _linear, GEOMETRY_CUES, LINEAR),
    # Either-or rules over the cues (declared before experiment 3 was run on them).
    _shape("boosted+cues", "Boosted trees, functional cues, views from above (toolsub)",
           "darkred", _boosted, CUES, BOOSTED),
    _shape("boosted+geometry+cues", "Boosted trees, D2 + FPFH + extents + functional cues, "
           "views from above (toolsub)", "peru", _boosted, GEOMETRY_CUES, BOOSTED),
    # Grasp and action parts beside the cues (declared before experiment 3 was run on them).
    _shape("linear+cues+parts", "Linear model, functional cues + parts, views from above "
           "(toolsub)", "mediumvioletred", _linear, CUES_PARTS, LINEAR),
    _shape("boosted+geometry+cues+parts", "Boosted trees, D2 + FPFH + extents + functional "
           "cues + parts, views from above (toolsub)", "sienna", _boosted, GEOMETRY_CUES_PARTS,
           BOOSTED),
    # A fixed rule per action over the cues, nothing learned (declared in docs/experiments.md
    # before experiment 3 was run on it).
    _shape("rule+cues", "Fixed rule per action, functional cues, views from above (toolsub)",
           "teal", _cue_rule, CUES, {}),
    Method("chemometric", "Chemometric classifier: SNV + Savitzky-Golay, logistic regression "
           "(toolsub)", "tab:cyan", (MATERIAL,), (EXP2,), seeded=False, paper=False,
           factory=_chemometric, params={"C": CHEMOMETRIC_C}, all_actions=True,
           saves_model=True, study=STUDY,
           material_step={"kind": "spectrum-chemometric:snv+sg1(w=11,p=2)",
                          "chain": list(CHEMOMETRIC_CHAIN)}),
):
    register(_method)


def read_sources() -> list[Source]:
    """The sources of :data:`SOURCES_FILE`, in its order."""
    from importlib import resources

    from toolsub.errors import ToolsubError
    from toolsub.io.text import read_commented_csv

    rows = read_commented_csv(resources.files("toolsub.resources").joinpath(SOURCES_FILE)
                              .read_text())
    flags = ("compared", "paper", "candidate")
    out = []
    for r in rows:
        bad = [f for f in flags if r[f].strip() not in ("0", "1")]
        if bad:
            raise ToolsubError(f"{SOURCES_FILE}: source {r['name']!r}: {', '.join(bad)} must be "
                               f"0 or 1")
        out.append(Source(r["name"], r["shape"], r["material"], study=STUDY,
                          **{f: r[f].strip() == "1" for f in flags}))
    return out


for _source in read_sources():
    register_source(_source)
