"""The shape methods toolsub trains on clouds (``toolsub train --method NAME``): for each, its
scorer and hyperparameters, the feature step that computes its input from a cloud, and the
simulated views of each training cloud it trains on.

>>> method = SHAPE_METHODS["boosted+geometry+cues+parts"]      # the shipped method
>>> step = method.features.scoring_step()                        # what the saved model scores
>>> clouds = cloud_and_views(points, method.features.view_settings(), "mug.ply")
>>> scorer = method.build("fast", seed=0, action="scoop")       # unfitted

The entries are data: the real-object study (:mod:`toolsub.studies.real_objects.methods`)
registers the same entries as methods of its experiments, with their labels and colours, so
what ``toolsub train`` trains is what the study measured. The views: four per cloud, seeded by
the cloud's file name (:func:`view_seed`), of a sphere of cameras round the cloud
(``"sphere"``) or of a camera above the table as the real scans were taken (``"above"``).
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from toolsub.features.steps import STABLE_ESF_DRAWS, EsfStep
from toolsub.features.views import ViewSettings, simulate_views

#: The ESF of the banks: averaged over the stable draws (``make bench-stability`` for the
#: choice).
STABLE_STEP = EsfStep(seed=0, draws=STABLE_ESF_DRAWS)
#: Views per training cloud: four, spread evenly round the cloud, so that four views see every
#: side of it, where four independent draws often crowd two cameras together.
BANK_VIEWS = 4
VIEW_SETTINGS = ViewSettings(views=BANK_VIEWS, spread=True)
#: Base of the per-cloud view seeds (each cloud's seed also mixes in its name).
VIEW_SEED = 0
#: Views as the real scans were taken: a camera above the table (elevations 30-90 degrees),
#: each view keeping a log-uniform count of points between 600 and 10,000 (the real scans hold
#: 109-10,852, median 2,432: their one use in training, a label-free statistic, as the
#: scan-statistics table of experiment 3 shows side by side), depth noise of 0.4 % of the
#: diagonal (the real scans' local plane residual is about twice the 0.2 % views').
ABOVE_VIEW_SETTINGS = ViewSettings(views=BANK_VIEWS, points=10000, min_points=600,
                                   depth_noise=0.004, camera="above", elevation=30.0,
                                   spread=True)
#: The descriptor blocks of the above views (every descriptor method takes a subset).
DESCRIPTOR_PARTS = ("esf", "d2", "fpfh", "extent", "cues", "parts")
#: QUICK=1: few draws and views, small views (every code path in seconds, no meaning).
QUICK_STEP = EsfStep(seed=0, draws=1)
QUICK_VIEW_SETTINGS = ViewSettings(views=1, points=500)
QUICK_ABOVE_SETTINGS = ViewSettings(views=1, points=500, camera="above")
#: The two kinds of views: sphere (ESF alone) and above (descriptor blocks).
BANKS = ("sphere", "above")


def descriptor_step(parts=DESCRIPTOR_PARTS, quick: bool = False):
    """The descriptor step of ``parts`` (ESF averaged over the stable draws)."""
    from toolsub.features.descriptors import DescriptorStep

    return DescriptorStep(parts=tuple(parts), seed=0, draws=QUICK_STEP.draws if quick
                          else STABLE_ESF_DRAWS)


def view_settings(bank: str, quick: bool = False) -> ViewSettings:
    """How the views of ``bank`` are taken."""
    if bank == "sphere":
        return QUICK_VIEW_SETTINGS if quick else VIEW_SETTINGS
    return QUICK_ABOVE_SETTINGS if quick else ABOVE_VIEW_SETTINGS


def bank_settings(bank: str, quick: bool = False) -> tuple[dict, ViewSettings]:
    """``(step meta, view settings)`` of the views of ``bank``: the step that computes every
    column a method on them may take, and how the views are taken."""
    step = (QUICK_STEP if quick else STABLE_STEP) if bank == "sphere" else \
        descriptor_step(quick=quick)
    return step.to_meta(), view_settings(bank, quick)


def view_seed(name: str) -> int:
    """The seed of one cloud's views: fixed by its name, so adding clouds changes no other."""
    return (VIEW_SEED * 1_000_003 + zlib.crc32(name.encode())) & 0xFFFFFFFF


def cloud_and_views(points: np.ndarray, settings: ViewSettings, name: str
                    ) -> list[np.ndarray]:
    """A cloud and its simulated views (``settings``, seeded by the cloud's file ``name``): the
    complete cloud first (view -1), then views 0..V-1. The real-object study's feature banks
    and ``toolsub train --method`` make their rows with it."""
    return [points] + [v.points for v in simulate_views(points, settings, view_seed(name))]


@dataclass(frozen=True)
class CloudFeatures:
    """What a shape method computes from a cloud: the features of ``bank``'s views
    ("sphere" or "above"), its descriptor blocks ``parts`` (above; the sphere views hold ESF
    alone), with each training cloud's simulated views (``with_views``) or the cloud alone.

    >>> CloudFeatures("sphere")                              # stable ESF of the clouds
    >>> CloudFeatures("above", ("cues", "parts"), with_views=True)
    """

    bank: str = "sphere"
    parts: tuple[str, ...] = ()
    with_views: bool = False

    def __post_init__(self):
        if self.bank not in BANKS:
            raise ValueError(f"bank must be one of {', '.join(BANKS)}, not {self.bank!r}")
        parts = tuple(self.parts) or (("esf",) if self.bank == "above" else ())
        if self.bank == "sphere" and parts:
            raise ValueError("the sphere bank holds ESF alone: give no parts")
        unknown = [p for p in parts if p not in DESCRIPTOR_PARTS]
        if unknown:
            raise ValueError(f"unknown descriptor blocks {unknown}; the blocks are "
                             f"{', '.join(DESCRIPTOR_PARTS)}")
        object.__setattr__(self, "parts", parts)
        object.__setattr__(self, "with_views", bool(self.with_views))

    @property
    def name(self) -> str:
        if self.bank == "above":
            return "stable-esf+above" if self.parts == ("esf",) else "descriptors+above"
        return "stable-esf+views" if self.with_views else "stable-esf"

    def scoring_step(self, quick: bool = False):
        """The feature step that computes these features from a cloud."""
        if self.bank == "above":
            return descriptor_step(self.parts, quick)
        return QUICK_STEP if quick else STABLE_STEP

    def view_settings(self, quick: bool = False) -> ViewSettings:
        return view_settings(self.bank, quick)


def build_scorer(scorer: str, config, schedule: str, seed: int, action: str | None = None,
                 **params):
    """An unfitted shape scorer of kind ``scorer`` ("dual", "simple": networks of ``config``
    under ``schedule``; "neighbours", "linear", "boosted": fits with ``params``; "cue-rule": a
    fixed rule of ``action``)."""
    from toolsub import models

    if scorer == "dual":
        return models.DualScorer(config, schedule=schedule, random_state=seed)
    if scorer == "simple":
        return models.SimpleScorer(config, schedule=schedule, random_state=seed)
    if scorer == "neighbours":
        return models.NeighbourScorer(**params)
    if scorer == "linear":
        from toolsub.models.linear import LinearScorer

        return LinearScorer(**params)
    if scorer == "boosted":
        from toolsub.models.boosted import BoostedScorer

        return BoostedScorer(**params)
    if scorer == "cue-rule":
        return models.CueRuleScorer(action)
    raise ValueError(f"unknown scorer {scorer!r}")


#: The networks a shape method may train, by scorer.
NETWORKS = ("dual", "simple")


@dataclass(frozen=True)
class ShapeMethod:
    """A shape method toolsub trains on clouds: ``scorer`` (a kind of :func:`build_scorer`)
    with ``params``, on ``features``. A network is seeded and trained under a schedule; the
    other fits are deterministic."""

    name: str
    scorer: str
    features: CloudFeatures
    params: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "params", MappingProxyType(dict(self.params)))

    @property
    def network(self) -> bool:
        return self.scorer in NETWORKS

    @property
    def config(self):
        """The network's config (None for a scorer that is no network)."""
        from toolsub.models.config import SHAPE_DUAL, SHAPE_SIMPLE

        return {"dual": SHAPE_DUAL, "simple": SHAPE_SIMPLE}.get(self.scorer)

    def build(self, schedule: str, seed: int, action: str | None = None, config=None):
        """The unfitted scorer (``config``: the network's, default :attr:`config`)."""
        return build_scorer(self.scorer, config if config is not None else self.config,
                            schedule, seed, action, **self.params)


#: The hyperparameters of the scorers that are not networks (fixed before any run).
NEIGHBOURS = {"k": 3}
LINEAR = {"C": 1.0}
#: Gradient-boosted trees over the cues: scikit-learn's usual learning rate and leaf count,
#: 200 trees, leaves of at least 20 rows (a few objects' views), fixed before any run.
BOOSTED = {"trees": 200, "learning_rate": 0.1, "leaves": 15, "min_leaf": 20, "l2": 1.0}

STABLE = CloudFeatures("sphere")
SPHERE_VIEWS = CloudFeatures("sphere", with_views=True)
ABOVE = CloudFeatures("above", ("esf",), with_views=True)
DESCRIPTORS = CloudFeatures("above", ("esf", "d2", "fpfh", "extent"), with_views=True)
GEOMETRY = CloudFeatures("above", ("d2", "fpfh", "extent"), with_views=True)
#: The functional cues (toolsub.features.cues) of views from above: alone, and beside the
#: descriptor blocks other than ESF (whose eight draws per cloud would cost more time than a
#: linear model gains from 640 more columns).
CUES = CloudFeatures("above", ("cues",), with_views=True)
GEOMETRY_CUES = CloudFeatures("above", ("d2", "fpfh", "extent", "cues"), with_views=True)
#: The grasp and action parts (toolsub.features.parts) beside the cues, and beside the
#: geometry and the cues.
CUES_PARTS = CloudFeatures("above", ("cues", "parts"), with_views=True)
GEOMETRY_CUES_PARTS = CloudFeatures("above", ("d2", "fpfh", "extent", "cues", "parts"),
                                    with_views=True)

#: Every shape method toolsub trains on clouds, by name.
SHAPE_METHODS: dict[str, ShapeMethod] = {m.name: m for m in (
    ShapeMethod("dual+stable", "dual", STABLE),
    ShapeMethod("dual+views", "dual", SPHERE_VIEWS),
    ShapeMethod("simple+views", "simple", SPHERE_VIEWS),
    ShapeMethod("dual+above", "dual", ABOVE),
    ShapeMethod("simple+above", "simple", ABOVE),
    ShapeMethod("neighbours+above", "neighbours", ABOVE, NEIGHBOURS),
    ShapeMethod("simple+descriptors", "simple", DESCRIPTORS),
    ShapeMethod("neighbours+descriptors", "neighbours", DESCRIPTORS, NEIGHBOURS),
    ShapeMethod("simple+geometry", "simple", GEOMETRY),
    ShapeMethod("linear+cues", "linear", CUES, LINEAR),
    ShapeMethod("neighbours+cues", "neighbours", CUES, NEIGHBOURS),
    ShapeMethod("linear+geometry+cues", "linear", GEOMETRY_CUES, LINEAR),
    ShapeMethod("boosted+cues", "boosted", CUES, BOOSTED),
    ShapeMethod("boosted+geometry+cues", "boosted", GEOMETRY_CUES, BOOSTED),
    ShapeMethod("linear+cues+parts", "linear", CUES_PARTS, LINEAR),
    ShapeMethod("boosted+geometry+cues+parts", "boosted", GEOMETRY_CUES_PARTS, BOOSTED),
    ShapeMethod("rule+cues", "cue-rule", CUES),
)}
#: The method ``toolsub train`` trains when none is named: of these, the one with the highest
#: selection criterion of the real-object study (``toolsub.train.DEFAULT_METHOD`` says why).
DEFAULT_SHAPE_METHOD = "boosted+geometry+cues+parts"
