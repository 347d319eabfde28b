"""Which functional cue, and which part, speaks for which action: the weights of the study's
linear models on the cues (``linear+cues``) and on the cues beside the grasp and action parts
(``linear+cues+parts``), one per action, as trained on the training side.

>>> frame = cue_weights(model_index, ["scoop", "hit"])   # method, action, cue, weight
>>> from toolsub.studies.real_objects.report import cue_weights_markdown   # the tables
>>> print(cue_weights_markdown(frame))

A weight is the change of the log-odds of suitability per standard deviation of the cue (the
cues are standardised on the action's training rows, weighted as the fit weighs them:
:mod:`toolsub.models.linear`), so weights compare within an action and a model;
a positive one speaks for the action. The models are deterministic (one fit per action).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from toolsub.features.cues import CUE_NAMES
from toolsub.features.parts import PART_NAMES

#: The methods whose weights are read (in the order of the tables), each with its columns'
#: names and what they are (for the report's caption), and their protocol.
WEIGHTED = {"linear+cues": (CUE_NAMES, "the standardised cues"),
            "linear+cues+parts": (CUE_NAMES + PART_NAMES, "the standardised cues and parts")}
PROTOCOL = "clean"
COLUMNS = ["method", "action", "cue", "weight"]


def cue_weights(model_index: dict[str, Path], actions) -> pd.DataFrame:
    """``method, action, cue, weight`` of every method of :data:`WEIGHTED` and action whose
    model is in ``model_index`` (the study's shape model index: stem -> file)."""
    from toolsub.models import load_scorer

    rows = []
    for method, (names, _) in WEIGHTED.items():
        for action in actions:
            path = model_index.get(f"{method}-{PROTOCOL}-{action}-seed0")
            if path is None:
                continue
            weights = load_scorer(path).weights()
            if len(weights) != len(names):
                raise ValueError(f"{path}: {len(weights)} weights for the {len(names)} columns "
                                 f"of {method}")
            rows += [{"method": method, "action": action, "cue": cue, "weight": weights[i]}
                     for i, cue in enumerate(names)]
    return pd.DataFrame(rows, columns=COLUMNS)
