"""Checks of scorer parameters that several scorers share."""

from __future__ import annotations

import numpy as np


def check_C(C) -> None:
    """Refuse an inverse regularisation strength ``C`` that is not a finite number in (0, 1e6)
    (a bool is no number here; NaN and infinity fail the bounds)."""
    if isinstance(C, bool) or not isinstance(C, (int, float, np.integer, np.floating)) or \
            not 0 < C < 1e6:
        raise ValueError(f"C must be a positive number below 1e6, not {C!r}")
