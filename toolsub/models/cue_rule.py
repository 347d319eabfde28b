"""A fixed rule per action over the functional cues: a scorer that learns nothing.

>>> scorer = CueRuleScorer("scoop").fit(X, y)   # X: the cues block's columns; nothing is fitted
>>> scorer.score(X_new)                         # (n,) in [0, 1]: the mean of scoop's cues

The learned scorers find what a tool of the training set looks like; this one asks only whether
a cloud has what the action physically needs, in the cues of :mod:`toolsub.features.cues`:
each action's score is the mean of the cues of its function (:data:`CUE_RULES`; "not NAME"
counts 1 - the cue), every cue a share or a ratio in [0, 1] (``tines``, a count capped at
:data:`~toolsub.features.cues.MAX_TINES`, is divided by its cap). The rules were written from
the functions the cues were defined for and checked on made-up shapes only
(``tests/test_cue_rule.py``: a bowl, a plate, a box, a ball, a stick, a fork, a blade), before
experiment 3 was run on them (docs/experiments.md, "A fixed rule per action"); nothing in them
is fitted to, tuned on or chosen by any data set. ``fit`` checks the training data's width and
labels and records nothing from them, so the score of a cloud does not depend on the training
set.

An action without a rule is refused when the scorer is fitted; a user's own action gets a rule
by passing ``rules`` (a mapping of action to cue names).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from toolsub.errors import ToolsubError
from toolsub.features.cues import CUE_NAMES, MAX_TINES
from toolsub.models.base import Scorer
from toolsub.models.scaler import Standardiser

#: The cues of each action's function (docs/experiments.md): scoop holds things, flip needs a
#: flat, thin face, rake tines at the end of a long body, poke a long, pointed body, cut a thin
#: body with an edge, hit a compact, sturdy body. "not NAME" counts 1 - the cue.
CUE_RULES: dict[str, tuple[str, ...]] = {
    "scoop": ("containment",),
    "flip": ("flat_share", "thinness"),
    "rake": ("tines", "tine_gaps", "elongation"),
    "poke": ("elongation", "tip_taper"),
    "cut": ("edge_thinness", "thinness"),
    "hit": ("hull_fill", "not thinness"),
}
#: What each cue is divided by so that it lies in [0, 1] (the others already do).
CUE_SCALES = {"tines": float(MAX_TINES)}
NOT = "not "


class UnknownRuleError(ToolsubError, ValueError):
    """An action without a cue rule, or a rule naming a cue that does not exist."""


class CueRuleScorer(Scorer):
    kind = "cue-rule"

    def __init__(self, action: str, rules: Mapping[str, tuple[str, ...]] | None = None,
                 random_state: int = 0, feature_kind: str | None = None):
        self.action = action
        self.rules = rules
        self.random_state = random_state  # unused: nothing is drawn; kept for clones
        self.feature_kind = feature_kind

    def fit(self, X, y, groups=None) -> CueRuleScorer:
        """Check that ``X`` holds the cues block's columns (:data:`~toolsub.features.cues.
        CUE_NAMES`, in order) and ``y`` 0/1 labels, and that the action has a rule; nothing is
        learned from either."""
        self.cues()
        X, y = self._training_data(X, y)
        if X.shape[1] != len(CUE_NAMES):
            raise ValueError(f"a cue rule reads the {len(CUE_NAMES)} columns of the cues block "
                             f"({', '.join(CUE_NAMES)}), not {X.shape[1]} columns")
        # The identity: the base class reads the input width from a scaler.
        self.scaler_ = Standardiser(np.zeros(len(CUE_NAMES)), np.ones(len(CUE_NAMES)))
        return self

    def suitability(self, X) -> np.ndarray:
        X = self._check_input(X)
        terms = []
        for name in self.cues():
            negated = name.startswith(NOT)
            cue = name[len(NOT):] if negated else name
            value = np.clip(X[:, CUE_NAMES.index(cue)] / CUE_SCALES.get(cue, 1.0), 0.0, 1.0)
            terms.append(1.0 - value if negated else value)
        return np.mean(terms, axis=0)

    def cues(self) -> tuple[str, ...]:
        """The terms this scorer's action is scored by: cue names, "not NAME" for 1 - a cue
        (an unknown action or cue raises :class:`UnknownRuleError`)."""
        rules = CUE_RULES if self.rules is None else self.rules
        if self.action not in rules:
            raise UnknownRuleError(f"no cue rule for the action {self.action!r}: the rules "
                                   f"cover {', '.join(sorted(rules))}; pass rules={{action: "
                                   f"(cue, ...)}} with cues from {', '.join(CUE_NAMES)} "
                                   f"(\"not CUE\" for 1 - a cue)")
        names = tuple(rules[self.action])
        unknown = [n for n in names
                   if (n[len(NOT):] if n.startswith(NOT) else n) not in CUE_NAMES]
        if not names or unknown:
            raise UnknownRuleError(f"the rule for {self.action!r} must name cues from "
                                   f"{', '.join(CUE_NAMES)}, not {list(unknown or names)}")
        return names

    def _arrays(self):
        return {}, {}

    def _restore(self, arrays, meta) -> None:
        self.cues()
        if self.scaler_.mean.shape != (len(CUE_NAMES),):
            raise ValueError("a cue rule's file must hold the cues block's width")
