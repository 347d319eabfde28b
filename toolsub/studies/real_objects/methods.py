"""The real-object study's methods and score sources, registered when this module is imported
(by the study's driver, its cell functions and its figures).

Shape scorers for partial, noisy clouds (stable ESF, simulated views, views from above as the
real scans were taken, descriptor blocks, neighbour votes) and a chemometric material
classifier. Each shape entry is one of the methods toolsub trains on clouds
(:data:`toolsub.shape_methods.SHAPE_METHODS`: scorer, hyperparameters, features), with its
label and colour here and its features computed by the study's banks
(:class:`~toolsub.studies.real_objects.banks.BankFeatures`). The study's score sources are the
rows of :data:`SOURCES_FILE`, declared before experiment 3 was run on them (every row is reported).
"""

from __future__ import annotations

from functools import partial

from toolsub.experiments.methods import (EXP1, EXP2, MATERIAL, SHAPE, Method, Source, register,
                                         register_source)
from toolsub.shape_methods import SHAPE_METHODS, build_scorer
from toolsub.studies.household.records import LEARNERS
from toolsub.studies.real_objects.banks import BankFeatures
from toolsub.studies.real_objects.generated import SCALE_FREE, GeneratedViews

STUDY = "real-objects"
#: The declared score sources of the study (a data file: every row is reported).
SOURCES_FILE = "real_object_sources.csv"
#: The chemometric classifier's chain and C: chosen by grouped cross-validation over the
#: experiment-2 training readings without the 58 test readings (``make bench-chemometric``;
#: there only foam and plastic remain, so the choice is weak evidence: docs/experiments.md).
CHEMOMETRIC_CHAIN = ({"name": "snv"}, {"name": "sg1", "window": 11, "polyorder": 2})
CHEMOMETRIC_C = 1.0


def _chemometric(config, schedule: str, seed: int, action: str | None = None, *,
                 C: float):
    from toolsub import datasets
    from toolsub.models import ChemometricScorer

    return ChemometricScorer(action, C=C, random_state=seed, table=datasets.action_table())


def _shape(name: str, label: str, colour: str) -> Method:
    """The study's method of the shape method ``name`` that toolsub trains on clouds
    (:data:`toolsub.shape_methods.SHAPE_METHODS`: its scorer, hyperparameters and features),
    seeded when it trains a network (a neighbour vote or a linear model is not: their fits are
    deterministic)."""
    method = SHAPE_METHODS[name]
    return Method(name, label, colour, (SHAPE,), (EXP1,), seeded=method.network, paper=False,
                  factory=partial(build_scorer, method.scorer),
                  configs={SHAPE: method.config} if method.network else {},
                  params=method.params, features=BankFeatures.of(method.features),
                  saves_model=True, protocols=("clean",), study=STUDY)


#: The scorer kinds of :func:`~toolsub.shape_methods.build_scorer` of the household learners.
_SCORER_KINDS = {"LinearScorer": "linear", "BoostedScorer": "boosted"}
#: What each feature group of a household learner reads.
_GROUP_PARTS = {"descriptors": SCALE_FREE, "gravity": ("gravity",)}
_GROUP_WORDS = {"descriptors": "extents + cues + parts", "gravity": "gravity-aware cues"}


def _generated(learner: str, colour: str) -> Method:
    """The study's method of the household study's learner ``learner``
    (:data:`toolsub.studies.household.run.LEARNERS`): the same scorer and hyperparameters on
    the generated objects' views (:class:`~toolsub.studies.real_objects.generated.
    GeneratedViews`), deterministic fits."""
    entry = LEARNERS[learner]
    scorer = _SCORER_KINDS[entry.scorer.__name__]
    parts = tuple(p for g in entry.groups for p in _GROUP_PARTS[g])
    words = " + ".join(_GROUP_WORDS[g] for g in entry.groups)
    model = "Linear model" if scorer == "linear" else "Boosted trees"
    authors = " + the authors' tools" if entry.with_authors else ""
    label = f"{model}, {words}, household objects made in code{authors} (toolsub)"
    return Method(f"generated+{learner}", label, colour, (SHAPE,), (EXP1,), seeded=False,
                  paper=False, factory=partial(build_scorer, scorer), params=entry.params,
                  features=GeneratedViews(parts, with_authors=entry.with_authors),
                  saves_model=True, protocols=("clean",), study=STUDY)


# Every study method trains under the clean protocol only: the paper protocol's training
# tables hold experiment-1 test objects, a leak the paper's own rows keep for fidelity and a
# study beyond the paper has no reason to repeat (it also halved these three methods' fits).
for _method in (
    _shape("dual+stable", "Dual NN, stable ESF (toolsub)", "tab:cyan"),
    _shape("dual+views", "Dual NN, stable ESF + simulated views (toolsub)", "navy"),
    _shape("simple+views", "Simple NN, stable ESF + simulated views (toolsub)", "tab:brown"),
    # For the real objects (declared before experiment 3 was run on them): views taken as
    # the real scans were, descriptors beyond ESF, a neighbour vote.
    _shape("dual+above", "Dual NN, stable ESF + views from above (toolsub)", "darkgreen"),
    _shape("simple+above", "Simple NN, stable ESF + views from above (toolsub)", "olive"),
    _shape("neighbours+above", "Neighbour vote, stable ESF + views from above (toolsub)",
           "tab:pink"),
    _shape("simple+descriptors", "Simple NN, ESF + D2 + FPFH + extents, views from above "
           "(toolsub)", "tab:olive"),
    _shape("neighbours+descriptors", "Neighbour vote, ESF + D2 + FPFH + extents, views from "
           "above (toolsub)", "tab:gray"),
    _shape("simple+geometry", "Simple NN, D2 + FPFH + extents (no ESF), views from above "
           "(toolsub)", "gold"),
    # Functional cues (declared in docs/experiments.md before experiment 3 was run on them).
    _shape("linear+cues", "Linear model, functional cues, views from above (toolsub)",
           "crimson"),
    _shape("neighbours+cues", "Neighbour vote, functional cues, views from above (toolsub)",
           "salmon"),
    _shape("linear+geometry+cues", "Linear model, D2 + FPFH + extents + functional cues, views "
           "from above (toolsub)", "darkorange"),
    # Either-or rules over the cues (declared before experiment 3 was run on them).
    _shape("boosted+cues", "Boosted trees, functional cues, views from above (toolsub)",
           "darkred"),
    _shape("boosted+geometry+cues", "Boosted trees, D2 + FPFH + extents + functional cues, "
           "views from above (toolsub)", "peru"),
    # Grasp and action parts beside the cues (declared before experiment 3 was run on them).
    _shape("linear+cues+parts", "Linear model, functional cues + parts, views from above "
           "(toolsub)", "mediumvioletred"),
    _shape("boosted+geometry+cues+parts", "Boosted trees, D2 + FPFH + extents + functional "
           "cues + parts, views from above (toolsub)", "sienna"),
    # A fixed rule per action over the cues, nothing learned (declared in docs/experiments.md
    # before experiment 3 was run on it).
    _shape("rule+cues", "Fixed rule per action, functional cues, views from above (toolsub)",
           "teal"),
    # Trained on household objects made in code and labelled by tests of their function
    # (the household study's learners; declared before the study scored them on real objects).
    _generated("linear+cues+gravity", "tab:blue"),
    _generated("boosted+cues+gravity", "indigo"),
    _generated("linear+gravity", "deepskyblue"),
    _generated("linear+cues+authors", "slateblue"),
    _generated("boosted+cues+authors", "darkslateblue"),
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
