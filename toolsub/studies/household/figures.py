"""The household study's figures: generated views beside the real scans, and the labels.

>>> figure = views_beside_scans(rig, clouds, names)    # one view a family over six real scans
>>> figure = label_shares_map(pd.read_csv("results/household/label_shares.csv"))
"""

from __future__ import annotations

import numpy as np

from toolsub.studies.household.families import FAMILIES
from toolsub.studies.household.generate import make_object
from toolsub.studies.household.labels import ACTIONS
from toolsub.studies.household.rig import Rig, view


def _cloud(ax, points: np.ndarray, title: str) -> None:
    """A cloud as the camera sees it: x and y of the camera frame, nearer points darker."""
    ax.scatter(points[:, 0], points[:, 1], c=points[:, 2], s=0.6, cmap="viridis_r")
    ax.set_aspect("equal")
    ax.invert_yaxis()
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=7)


def views_beside_scans(rig: Rig, clouds, names, seed: int = 0, real_shown: int = 7):
    """One generated object of each family seen through ``rig`` (top row) above
    ``real_shown`` of the real scans ``clouds`` (bottom row), in metres in the camera frame;
    each titled with its name and points."""
    import matplotlib.pyplot as plt

    columns = max(len(FAMILIES), real_shown)
    figure, axes = plt.subplots(2, columns, figsize=(2.1 * columns, 5.4))
    for ax in axes.ravel():
        ax.set_axis_off()
    for k, family in enumerate(FAMILIES):
        made = make_object(family, 0, seed)
        points = view(made.mesh, rig, seed=seed)
        axes[0, k].set_axis_on()
        _cloud(axes[0, k], points, f"{made.name}\n{len(points)} points")
    picks = np.linspace(0, len(clouds) - 1, min(real_shown, len(clouds))).astype(int)
    for k, index in enumerate(picks):
        axes[1, k].set_axis_on()
        _cloud(axes[1, k], clouds[index], f"real: {names[index]}\n{len(clouds[index])} points")
    figure.suptitle("Generated views through the rig (top) beside real scans (bottom), "
                    "camera frame", fontsize=9)
    figure.tight_layout(h_pad=2.0)
    return figure


def label_shares_map(shares):
    """Per family (rows) and action (columns), the share of objects the tests label suitable."""
    import matplotlib.pyplot as plt

    values = shares[list(ACTIONS)].to_numpy(dtype=float)
    figure, ax = plt.subplots(figsize=(6, 0.45 * len(shares) + 1.2))
    image = ax.imshow(values, vmin=0, vmax=1, cmap="Blues", aspect="auto")
    ax.set_xticks(range(len(ACTIONS)), ACTIONS)
    ax.set_yticks(range(len(shares)), shares["family"])
    for (i, j), value in np.ndenumerate(values):
        ax.text(j, i, f"{100 * value:.0f}", ha="center", va="center", fontsize=7,
                color="white" if value > 0.6 else "black")
    figure.colorbar(image, ax=ax, label="share labelled suitable")
    ax.set_title("What the tests of function say of each family", fontsize=9)
    figure.tight_layout()
    return figure
