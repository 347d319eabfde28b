"""Accuracy, the rank of the correct tool in a set, Hit@k, and the seeded substitution sets.

>>> grade(scores)                               # the decisions: suitable where score >= 0.5
>>> accuracy(scores, labels)                    # share of those decisions that are right
>>> expected_rank(scores, correct=3)            # 1 + #higher + #tied / 2
>>> hit_at_k(scores, correct=3, k=5)            # probability the correct tool is in the top 5
>>> sets = draw_sets(names, actions_of, "hit", np.random.default_rng(0))

Ties are broken at random, and the metrics are the expectation over that draw rather than one
coin flip: with ``h`` other candidates scored strictly higher than the correct one and ``t``
scored the same, the correct tool's position is uniform over ``h + 1 .. h + t + 1``, so its
expected rank is ``1 + h + t / 2`` and ``P(rank <= k) = clip((k - h) / (t + 1), 0, 1)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from toolsub.errors import ToolsubError


#: A score at or above this is a "suitable" decision (the paper's rule).
THRESHOLD = 0.5


def grade(scores, threshold: float = THRESHOLD) -> np.ndarray:
    """The decisions of suitability scores: True where ``score >= threshold``. Every
    accuracy in the project is graded by this one rule."""
    return np.asarray(scores, dtype=float) >= threshold


def accuracy(scores, labels, threshold: float = THRESHOLD) -> float:
    """Share of items whose decision (:func:`grade`) equals its 0/1 label."""
    scores, labels = np.asarray(scores, dtype=float), np.asarray(labels).astype(int)
    if scores.shape != labels.shape or scores.size == 0:
        raise ValueError(f"scores {scores.shape} and labels {labels.shape} must match")
    return float(np.mean(grade(scores, threshold).astype(int) == labels))


def _higher_and_tied(scores, correct: int) -> tuple[int, int]:
    scores = np.asarray(scores, dtype=float)
    if not 0 <= correct < len(scores):
        raise IndexError(f"correct index {correct} outside a set of {len(scores)}")
    if np.isnan(scores).any():
        raise ValueError("scores hold NaN")
    target = scores[correct]
    others = np.delete(scores, correct)
    return int((others > target).sum()), int((others == target).sum())


def expected_rank(scores, correct: int) -> float:
    """Expected rank (1 = best) of candidate ``correct`` under random tie-breaking."""
    higher, tied = _higher_and_tied(scores, correct)
    return 1.0 + higher + tied / 2.0


def hit_at_k(scores, correct: int, k: int) -> float:
    """Probability that candidate ``correct`` ranks within the top ``k`` (ties at random)."""
    higher, tied = _higher_and_tied(scores, correct)
    return float(np.clip((k - higher) / (tied + 1), 0.0, 1.0))


def set_metrics(scores, correct: int, ks: Sequence[int] = (1, 5)) -> dict[str, float]:
    """``{"rank": ..., "hit@1": ..., "hit@5": ...}`` of one set."""
    out = {"rank": expected_rank(scores, correct)}
    out.update({f"hit@{k}": hit_at_k(scores, correct, k) for k in ks})
    return out


def set_metrics_of_sets(scores, correct, ks: Sequence[int] = (1, 5)) -> dict[str, np.ndarray]:
    """:func:`set_metrics` of many sets of one size at once: ``scores`` ``(sets, size)``,
    ``correct`` the position of each set's correct candidate; each metric an array over the
    sets, equal to :func:`set_metrics` of each row (the same counts and formulas)."""
    scores = np.asarray(scores, dtype=float)
    correct = np.asarray(correct, dtype=np.int64)
    if scores.ndim != 2 or correct.shape != (len(scores),):
        raise ValueError(f"scores {scores.shape} must be (sets, size), correct one per set")
    if len(scores) and not ((0 <= correct) & (correct < scores.shape[1])).all():
        raise IndexError(f"a correct index outside a set of {scores.shape[1]}")
    if np.isnan(scores).any():
        raise ValueError("scores hold NaN")
    target = scores[np.arange(len(scores)), correct][:, None]
    higher = (scores > target).sum(axis=1)
    tied = (scores == target).sum(axis=1) - 1      # the correct candidate itself is not tied
    out = {"rank": 1.0 + higher + tied / 2.0}
    out.update({f"hit@{k}": np.clip((k - higher) / (tied + 1), 0.0, 1.0) for k in ks})
    return out


#: The paper's draw of experiment 3: 6 sets per action, 10 objects a set.
PAPER_SET_PLAN = (6, 10)


def set_shortfalls(names, actions_of, actions, n_sets: int, size: int) -> list[str]:
    """Per action of ``actions`` that has too few of the objects ``names`` (each suiting the
    actions ``actions_of``) for ``n_sets`` sets of ``size``, a line saying what it has and what
    the sets need (none: every action can be drawn)."""
    out = []
    for action in actions:
        correct = sum(action in acts for acts in actions_of)
        line = set_shortfall(correct, len(names) - correct, n_sets, size)
        if line:
            out.append(f"action {action}: {line} (add objects, or set SETS and SET_SIZE lower)")
    return out


def set_shortfall(correct: int, other: int, n_sets: int, size: int) -> str | None:
    """Why ``correct`` correct and ``other`` other objects of an action cannot make ``n_sets``
    sets of ``size`` (each one correct, distinct across the sets), or None when they can."""
    if correct >= n_sets and other >= size - 1:
        return None
    return (f"{correct} correct and {other} other objects; {n_sets} sets of {size} need "
            f"{n_sets} correct and {size - 1} others")


@dataclass(frozen=True)
class SubstitutionSet:
    """One experiment-3 set: ``members`` (object names, shuffled) of which ``correct`` is the
    one correct substitute for ``action``."""

    action: str
    index: int
    correct: str
    members: tuple[str, ...]

    @property
    def correct_position(self) -> int:
        return self.members.index(self.correct)


def draw_sets(names: Sequence[str], actions_of: Sequence[Sequence[str]], action: str,
              rng: np.random.Generator, n_sets: int = 6, size: int = 10
              ) -> list[SubstitutionSet]:
    """``n_sets`` sets for ``action``: each holds one correct object (distinct across the
    sets) and ``size - 1`` objects not correct for the action, in a shuffled order."""
    names = list(names)
    correct = [n for n, acts in zip(names, actions_of) if action in acts]
    wrong = [n for n, acts in zip(names, actions_of) if action not in acts]
    short = set_shortfall(len(correct), len(wrong), n_sets, size)
    if short:
        raise ToolsubError(f"{action}: {short}")
    chosen = rng.choice(len(correct), n_sets, replace=False)
    sets = []
    for index, c in enumerate(chosen):
        fill = rng.choice(len(wrong), size - 1, replace=False)
        members = [correct[c]] + [wrong[i] for i in fill]
        order = rng.permutation(size)
        sets.append(SubstitutionSet(action, index, correct[c],
                                    tuple(members[i] for i in order)))
    return sets
