"""Seeded, balanced training pairs for dual networks, drawn within one split of the data.

>>> pairs, same = draw_pairs(labels, 4000, rng)               # the paper's pairing
>>> pairs, same = draw_pairs(labels, 4000, rng, "same-label")  # the released shape script's

``paper``: a pair is positive when both examples suit the action, negative when either does
not (two unsuitable examples make a negative pair). ``same-label``: positive when both labels
are equal, so two unsuitable tools make a positive pair. Half the pairs are positive. A pair
never joins an example with itself.
"""

from __future__ import annotations

import numpy as np

PAIRINGS = ("paper", "same-label")


def draw_pairs(labels: np.ndarray, n_pairs: int, rng: np.random.Generator,
               pairing: str = "paper") -> tuple[np.ndarray, np.ndarray]:
    """``(pairs, targets)``: ``pairs[k] = (i, j)`` index ``labels``; ``targets[k]`` is 1 or 0."""
    if pairing not in PAIRINGS:
        raise ValueError(f"pairing must be one of {PAIRINGS}, not {pairing!r}")
    labels = np.asarray(labels).astype(int)
    suitable = np.flatnonzero(labels == 1)
    unsuitable = np.flatnonzero(labels == 0)
    if len(suitable) < 2 or len(unsuitable) < 1:
        raise ValueError(f"pairs need at least 2 suitable and 1 unsuitable example, got "
                         f"{len(suitable)} and {len(unsuitable)}")
    n_positive = n_pairs // 2
    n_negative = n_pairs - n_positive
    if pairing == "paper":
        positive = _distinct_pairs(suitable, suitable, n_positive, rng)
        negative = _pairs_where(lambda a, b: (labels[a] == 0) | (labels[b] == 0), len(labels),
                                n_negative, rng)
    else:
        if len(unsuitable) >= 2:
            # Same-label positives: both suitable or both unsuitable, in proportion to how many
            # such pairs exist.
            positive = _pairs_where(lambda a, b: labels[a] == labels[b], len(labels), n_positive,
                                    rng)
        else:
            positive = _distinct_pairs(suitable, suitable, n_positive, rng)
        negative = np.stack([rng.choice(suitable, n_negative), rng.choice(unsuitable, n_negative)],
                            axis=1)
    pairs = np.concatenate([positive, negative]).astype(np.int32)
    targets = np.concatenate([np.ones(n_positive), np.zeros(n_negative)]).astype(np.float32)
    order = rng.permutation(len(pairs))
    return pairs[order], targets[order]


def _distinct_pairs(left: np.ndarray, right: np.ndarray, count: int,
                    rng: np.random.Generator) -> np.ndarray:
    out = np.empty((0, 2), dtype=np.int64)
    while len(out) < count:
        a = rng.choice(left, 2 * count)
        b = rng.choice(right, 2 * count)
        keep = a != b
        out = np.concatenate([out, np.stack([a[keep], b[keep]], axis=1)])
    return out[:count]


def _pairs_where(condition, n: int, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` uniformly drawn pairs (i != j) of ``range(n)`` satisfying ``condition``."""
    out = np.empty((0, 2), dtype=np.int64)
    while len(out) < count:
        a = rng.integers(0, n, 4 * count)
        b = rng.integers(0, n, 4 * count)
        keep = (a != b) & condition(a, b)
        out = np.concatenate([out, np.stack([a[keep], b[keep]], axis=1)])
    return out[:count]
