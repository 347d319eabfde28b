"""A feature step read back from a model's manifest: the one module that knows every family of
step, so that the families' own modules (descriptors, chemometrics) stay below it.

>>> step = step_from_meta(model_manifest["features"])    # an EsfStep, a DescriptorStep, ...
>>> step_from_meta(step.to_meta()) == step

A step is a frozen value with ``kind`` (its family, or ``family:detail``), ``modality``
("shape": called as ``step(clouds, names=None, n_jobs=1)``; "material": called as
``step(spectra, wavelengths, source=...)``), ``width()`` (features per input), and
``to_meta()`` / ``from_meta(meta)`` (a JSON object with ``kind``; ``from_meta`` raises
ValueError on anything it cannot use). A new family is a class with those and an entry in
:func:`step_from_meta`.
"""

from __future__ import annotations

import numpy as np

from toolsub.features.steps import DERIVATIVE_KIND, ESF_KIND, DerivativeStep, EsfStep


def step_from_meta(meta: dict):
    """The step a manifest entry describes (the inverse of ``to_meta``)."""
    # The families' modules are imported here, when a manifest names one: a release of the
    # paper's networks needs neither (nor Open3D, which the descriptors' FPFH loads).
    from toolsub.features import chemometrics, descriptors

    if not isinstance(meta, dict):
        raise ValueError(f"a feature step is described by an object, not {type(meta).__name__}")
    kind = meta.get("kind")
    family = kind.split(":", 1)[0] if isinstance(kind, str) else None
    families = {descriptors.FAMILY: descriptors.DescriptorStep,
                chemometrics.FAMILY: chemometrics.ChemometricStep}
    if family in families:
        return families[family].from_meta(meta)
    if kind == ESF_KIND:
        return EsfStep(seed=meta.get("seed"), draws=meta.get("draws"))
    if kind == DERIVATIVE_KIND:
        try:
            wavelengths = np.asarray(meta["wavelengths"], dtype=np.float64)
        except (KeyError, TypeError, ValueError):
            raise ValueError("the derivative step has no usable wavelength list") from None
        return DerivativeStep(wavelengths, scheme=meta.get("scheme"))
    raise ValueError(f"unknown feature step {kind!r}")
