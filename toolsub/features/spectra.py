"""Features of SCiO spectra: the first derivative over wavelength, the paper's material input.

>>> from toolsub.features.spectra import first_derivative
>>> x = first_derivative(scans.spectra, scans.wavelengths)     # (n, 331)

The derivative removes the overall reflectance level (which depends on distance and lighting
more than on material) and keeps the shape of the spectrum. Central differences inside, one-sided
at the two ends (numpy.gradient), so the output has as many bands as the input, as the released
material scalers (331 features) expect.
"""

from __future__ import annotations

import numpy as np

from toolsub.errors import DataFormatError


def first_derivative(spectra: np.ndarray, wavelengths: np.ndarray) -> np.ndarray:
    """d(reflectance)/d(wavelength) of each spectrum (row), in units per nm."""
    spectra = np.asarray(spectra, dtype=np.float64)
    wavelengths = np.asarray(wavelengths, dtype=np.float64)
    if spectra.ndim == 1:
        spectra = spectra[None, :]
    if spectra.ndim != 2 or spectra.shape[1] != wavelengths.shape[0]:
        raise DataFormatError(None, f"spectra {spectra.shape} do not match "
                                    f"{wavelengths.shape[0]} wavelengths")
    if spectra.shape[1] < 2 or not (np.diff(wavelengths) > 0).all():
        raise DataFormatError(None, "wavelengths must be at least two, strictly increasing")
    if not np.isfinite(spectra).all():
        raise DataFormatError(None, "spectra hold NaN or infinite values")
    return np.gradient(spectra, wavelengths, axis=1)
