"""Train the tool model of a new (or existing) action from folders of clouds: ``toolsub train``.

>>> from toolsub.train import train_action
>>> train_action("ladle", suitable=["clouds/good"], unsuitable=["clouds/bad"],
...              models="my_models")               # adds "ladle" to the model set my_models/
>>> train_action("ladle", ..., spectra="scans.csv", materials=["metal", "wood"])

Shape: a dual network (the paper's SHAPE_DUAL) on the ESF of every cloud (cached on disk),
one object per cloud, labelled by its folder. Material, when a SCiO export is given: a dual
network (MATERIAL_DUAL) on the authors' derivative of its readings, a reading suitable when
its material is one of ``materials`` (or the action table's row for a known action). The
result joins the model set at ``models`` (created if absent; an earlier model of the same
action is replaced), which ``toolsub rank --models`` reads.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from toolsub.actions import default_table
from toolsub.errors import ToolsubError
from toolsub.features.cache import cached_esf
from toolsub.features.steps import (SCIO_WAVELENGTHS, STABLE_ESF_DRAWS, DerivativeStep, EsfStep,
                                    Features)
from toolsub.substitution import cloud_files
from toolsub.modelset import MANIFEST, ModelSet
from toolsub.toolmodel import ModalityModel, ToolModel, fingerprint


def suitable_materials_for(action: str, materials: Sequence[str] | None) -> frozenset[str]:
    table = default_table()
    if materials:
        chosen = frozenset(m.strip().lower() for m in materials if m.strip())
        unknown = sorted(chosen - set(table.materials))
        if unknown:
            raise ToolsubError(f"--materials: unknown {', '.join(unknown)}; the materials are "
                               f"{', '.join(table.materials)}")
        return chosen
    if action in table.suits:
        return table.suits[action]
    raise ToolsubError(f"{action!r} is not in the action table: say which materials suit it "
                       f"with --materials (from {', '.join(table.materials)})")


#: ESF draws averaged per cloud by models that ``toolsub train`` makes, in training and when
#: they score: a ranking that depends far less on the ESF seed (the README's ESF-stability
#: table), for 8 times one ESF's time. ``esf_draws=1`` is the paper's single ESF.
DEFAULT_ESF_DRAWS = STABLE_ESF_DRAWS


def train_action(action: str, suitable: Sequence[str | os.PathLike],
                 unsuitable: Sequence[str | os.PathLike], models: str | os.PathLike, *,
                 spectra: str | os.PathLike | None = None,
                 materials: Sequence[str] | None = None, schedule: str = "fast",
                 seed: int = 0, esf_draws: int = DEFAULT_ESF_DRAWS,
                 progress: bool = False) -> ToolModel:
    """Fit and save the tool model of ``action``; returns it. The shape network trains on,
    and later scores, ESF averaged over ``esf_draws`` seeded draws per cloud."""
    from toolsub.models import MATERIAL_DUAL, SHAPE_DUAL, DualScorer

    action = action.strip().lower()
    if not action or not action.replace("-", "").replace("_", "").isalnum():
        raise ToolsubError(f"action name {action!r}: use letters, digits, '-' or '_'")
    models = Path(models)
    existing = ModelSet.load(models) if (models / MANIFEST).is_file() else \
        ModelSet(name=models.name)
    good, bad = cloud_files(suitable), cloud_files(unsuitable)
    if len(good) < 2 or len(bad) < 1:
        raise ToolsubError(f"training {action!r} needs at least 2 suitable and 1 unsuitable "
                           f"cloud; got {len(good)} and {len(bad)}")
    files = good + bad
    both = sorted({f.resolve() for f in good} & {f.resolve() for f in bad})
    if both:
        raise ToolsubError(f"{both[0]}: given as both suitable and unsuitable")
    step = EsfStep(seed=0, draws=esf_draws)
    X = Features("esf", cached_esf(files, step, progress=progress))
    y = np.array([1] * len(good) + [0] * len(bad))
    names = [str(f) for f in files]
    shape = DualScorer(SHAPE_DUAL, schedule=schedule, random_state=seed).fit(X, y, groups=names)
    parts = {"shape": ModalityModel(shape, step, {"source": "toolsub train",
                                                   **fingerprint(X, y, names)})}
    if spectra is not None:
        parts["material"] = _material_model(action, spectra, materials, schedule, seed,
                                            DualScorer, MATERIAL_DUAL)
    model = ToolModel(action, **parts)
    existing.add(model)
    existing.save(models)
    return model


def _material_model(action, spectra, materials, schedule, seed, scorer_class, config):
    from toolsub.features.spectra import first_derivative
    from toolsub.io.scio import read_scio

    suits = suitable_materials_for(action, materials)
    scans = read_scio(spectra)
    step = DerivativeStep(SCIO_WAVELENGTHS)
    step.check_grid(scans.wavelengths, f"{spectra}: the readings")
    y = np.isin(scans.materials, list(suits)).astype(int)
    if y.sum() < 2 or (y == 0).sum() < 1:
        raise ToolsubError(f"{spectra}: {int(y.sum())} readings of a suitable material "
                           f"({', '.join(sorted(suits))}) and {int((y == 0).sum())} of others; "
                           f"a material model needs at least 2 and 1")
    X = Features("spectrum-derivative", first_derivative(scans.spectra, scans.wavelengths))
    scorer = scorer_class(config, schedule=schedule, random_state=seed).fit(
        X, y, groups=scans.objects)
    return ModalityModel(scorer, step, {"source": "toolsub train", "materials": sorted(suits),
                                        **fingerprint(X, y, scans.objects)})
