"""Scorers: fitted for one action, they map inputs to a suitability in [0, 1].

Importing this package does not import TensorFlow; fitting a learned scorer does.
"""

from toolsub.models.base import NotFittedError, Scorer, load_scorer
from toolsub.models.boosted import BoostedScorer
from toolsub.models.chemometric import ChemometricScorer
from toolsub.models.cue_rule import CueRuleScorer
from toolsub.models.config import (DUAL_CONFIGS, MATERIAL_DUAL, MATERIAL_MULTICLASS,
                                   MATERIAL_SIMPLE, SHAPE_DUAL, SHAPE_SIMPLE, SIMPLE_CONFIGS,
                                   DualConfig, Schedule, SimpleConfig)
from toolsub.models.dual import DualScorer
from toolsub.models.linear import LinearScorer
from toolsub.models.neighbours import NeighbourScorer
from toolsub.models.simple import MulticlassScorer, SimpleScorer
from toolsub.models.superquadric import SuperquadricNeighbourVoteScorer

__all__ = ["BoostedScorer", "ChemometricScorer", "CueRuleScorer", "DUAL_CONFIGS", "DualConfig", "DualScorer", "MATERIAL_DUAL",
           "LinearScorer", "MATERIAL_MULTICLASS", "MATERIAL_SIMPLE", "MulticlassScorer",
           "NeighbourScorer",
           "NotFittedError", "SHAPE_DUAL", "SHAPE_SIMPLE", "SIMPLE_CONFIGS", "Schedule",
           "Scorer", "SimpleConfig", "SimpleScorer", "SuperquadricNeighbourVoteScorer",
           "load_scorer"]
