"""Features of SCiO spectra: the first derivative, the paper's material input.

>>> from toolsub.features.spectra import first_derivative
>>> x = first_derivative(scans.spectra, scans.wavelengths)     # (n, 331)

The derivative removes the overall reflectance level (which depends on distance and lighting
more than on material) and keeps the shape of the spectrum.

``scheme="forward"`` (the default) is the authors' derivative, the one their released material
networks were trained on: ``dx[i] = (x[i+1] - x[i]) / (w[i+1] - w[i])`` for every band but the
last, and the last band repeats the one before it, so the output keeps all 331 bands. Two
things pin it down. The authors' training script computes exactly these forward differences
(per band). And in all six released material scalers the mean and the scale of the last
feature equal those of the second-to-last bit for bit, which only a repeated last band
produces. On the SCiO grid (740-1070 nm, 1 nm apart) a difference per band and per nanometre
are the same numbers, so the released scalers fit both; toolsub divides by the wavelength step
so that the unit (reflectance per nm) does not depend on the grid, and the tool models refuse
spectra on another grid than the one they were trained on (see
:class:`toolsub.features.steps.DerivativeStep`). With the authors' derivative the released
networks reach 0.851 mean accuracy on the 58 experiment-2 readings.

``scheme="central"`` (``numpy.gradient``: central differences inside, one-sided at the ends) is
kept as a named variant for comparison: it is *not* what the released networks expect (0.848 on
the same readings, and real-object scores that move by up to 0.23).
"""

from __future__ import annotations

import numpy as np

from toolsub.errors import DataFormatError

SCHEMES = ("forward", "central")


def first_derivative(spectra: np.ndarray, wavelengths: np.ndarray, *,
                     scheme: str = "forward") -> np.ndarray:
    """d(reflectance)/d(wavelength) of each spectrum (row), in units per nm: ``(n, bands)``."""
    if scheme not in SCHEMES:
        raise ValueError(f"scheme must be one of {SCHEMES}, not {scheme!r}")
    spectra = np.asarray(spectra, dtype=np.float64)
    wavelengths = np.asarray(wavelengths, dtype=np.float64)
    if spectra.ndim == 1:
        spectra = spectra[None, :]
    if spectra.ndim != 2 or wavelengths.ndim != 1 or spectra.shape[1] != wavelengths.shape[0]:
        raise DataFormatError(None, f"spectra {spectra.shape} do not match "
                                    f"{wavelengths.shape[0] if wavelengths.ndim else 0} "
                                    f"wavelengths")
    if spectra.shape[1] < 2 or not (np.diff(wavelengths) > 0).all():
        raise DataFormatError(None, "wavelengths must be at least two, strictly increasing")
    if not np.isfinite(spectra).all():
        raise DataFormatError(None, "spectra hold NaN or infinite values")
    if scheme == "central":
        return np.gradient(spectra, wavelengths, axis=1)
    forward = np.diff(spectra, axis=1) / np.diff(wavelengths)
    return np.concatenate([forward, forward[:, -1:]], axis=1)
