"""Which functional cue, and which part, speaks for which action: the weights of the study's
linear models on the cues (``linear+cues``) and on the cues beside the grasp and action parts
(``linear+cues+parts``), one per action, as trained on the training side.

>>> frame = cue_weights(model_index, ["scoop", "hit"])   # method, action, cue, weight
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
from toolsub.markdown import table_head, table_row

#: The methods whose weights are read (in the order of the tables), each with its columns'
#: names and what they are (for the table's caption), and their protocol.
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


def cue_weights_markdown(frame: pd.DataFrame) -> str:
    """One table per method: cues (rows) by actions (columns); each action's largest weight
    in bold."""
    if frame.empty:
        return ""
    out = []
    for method, (names, what) in WEIGHTED.items():
        part = frame[frame["method"] == method]
        if part.empty:
            continue
        wide = part.pivot(index="cue", columns="action", values="weight").reindex(names)
        actions = list(dict.fromkeys(part["action"]))
        best = {a: wide[a].idxmax() for a in actions}
        lines = table_head(["cue"], actions)
        for cue, row in wide.iterrows():
            cells = [(f"**{row[a]:+.2f}**" if best[a] == cue else f"{row[a]:+.2f}")
                     for a in actions]
            lines.append(table_row([f"`{cue}`", *cells]))
        lines += ["", f"Weights of `{method}` (logistic regression on {what} of each training "
                  "object and its views from above, the objects of a label weighing alike and "
                  "the two labels the same): the change of the log-odds of suitability per "
                  "standard deviation of a column; bold: the action's largest. "
                  "`results/real_objects/cue_weights.csv`."]
        out.append("\n".join(lines))
    return "\n\n".join(out)
