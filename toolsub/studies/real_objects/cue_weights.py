"""Which functional cue speaks for which action: the weights of the study's linear model on
the cues (``linear+cues``), one per action, as trained on the training side.

>>> frame = cue_weights(model_index, ["scoop", "hit"])   # action, cue, weight
>>> print(cue_weights_markdown(frame))

A weight is the change of the log-odds of suitability per standard deviation of the cue (the
cues are standardised on the action's training rows, weighted as the fit weighs them:
:mod:`toolsub.models.linear`), so weights compare within an action;
a positive one speaks for the action. The model is deterministic (one fit per action).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from toolsub.features.cues import CUE_NAMES

#: The method whose weights are read, and its protocol.
METHOD = "linear+cues"
PROTOCOL = "clean"


def cue_weights(model_index: dict[str, Path], actions) -> pd.DataFrame:
    """``action, cue, weight`` of every action whose ``linear+cues`` model is in
    ``model_index`` (the study's shape model index: stem -> file)."""
    from toolsub.models import load_scorer

    rows = []
    for action in actions:
        path = model_index.get(f"{METHOD}-{PROTOCOL}-{action}-seed0")
        if path is None:
            continue
        weights = load_scorer(path).weights()
        if len(weights) != len(CUE_NAMES):
            raise ValueError(f"{path}: {len(weights)} weights for {len(CUE_NAMES)} cues")
        rows += [{"action": action, "cue": cue, "weight": weights[i]}
                 for i, cue in enumerate(CUE_NAMES)]
    return pd.DataFrame(rows, columns=["action", "cue", "weight"])


def cue_weights_markdown(frame: pd.DataFrame) -> str:
    """A table of cues (rows) by actions (columns); each action's largest weight in bold."""
    if frame.empty:
        return ""
    wide = frame.pivot(index="cue", columns="action", values="weight").reindex(CUE_NAMES)
    actions = list(dict.fromkeys(frame["action"]))
    best = {a: wide[a].idxmax() for a in actions}
    lines = ["| cue | " + " | ".join(actions) + " |", "|---|" + "---:|" * len(actions)]
    for cue, row in wide.iterrows():
        cells = [(f"**{row[a]:+.2f}**" if best[a] == cue else f"{row[a]:+.2f}") for a in actions]
        lines.append(f"| `{cue}` | " + " | ".join(cells) + " |")
    lines += ["", f"Weights of `{METHOD}` (logistic regression on the standardised cues of each "
              "training object and its views from above, the objects of a label weighing alike "
              "and the two labels the same): the "
              "change of the log-odds of suitability per standard deviation of a cue; bold: "
              "the action's largest. `results/real_objects/cue_weights.csv`."]
    return "\n".join(lines)
