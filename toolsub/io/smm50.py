"""Read SMM50 (Erickson et al., 2019), the spectrometer data set the paper trained its material
networks on, and build the paper's material training set from it.

SMM50 is not part of the authors' release and cannot be fetched here: put its files in
``data/smm50/`` (``smm50_*.pkl`` and/or SCiO ``*.csv`` exports) and
:func:`toolsub.datasets.material_training_set` uses them. Its pickles are Python-2 lists
``[X, y, objects, wavelengths]``; they are read by the restricted unpickler, which can build
nothing but plain values and numpy arrays.

>>> smm = read_smm50_pickle("data/smm50/smm50_train.pkl")
>>> training = paper_material_recipe(smm, datasets.everyday_materials())
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from toolsub.errors import DataFormatError
from toolsub.io.legacy import read_legacy_pickle
from toolsub.io.scio import SCIO_BANDS, ScioReadings, read_scio

#: At most this many readings per object, as the paper balanced SMM50 (100 scans per object).
MAX_READINGS_PER_OBJECT = 50


def read_smm50_pickle(path: str | os.PathLike) -> ScioReadings:
    """Read one SMM50 pickle ``[X, y, objects, wavelengths]`` as readings."""
    path = os.fspath(path)
    data = read_legacy_pickle(path)
    if not isinstance(data, (list, tuple)) or len(data) != 4:
        raise DataFormatError(path, "expected a list [X, y, objects, wavelengths]")
    X, y, objects, wavelengths = data
    try:
        spectra = np.asarray(X, dtype=np.float64)
        wavelengths = np.asarray(wavelengths, dtype=np.float64).ravel()
    except (TypeError, ValueError) as exc:
        raise DataFormatError(path, f"X or wavelengths are not numeric ({exc})") from None
    if spectra.ndim != 2 or spectra.shape[1] != len(wavelengths):
        raise DataFormatError(path, f"X is {spectra.shape} but there are {len(wavelengths)} "
                                    f"wavelengths")
    if spectra.shape[1] != SCIO_BANDS:
        raise DataFormatError(path, f"spectra have {spectra.shape[1]} bands, expected "
                                    f"{SCIO_BANDS}")
    if len(y) != len(spectra) or len(objects) != len(spectra):
        raise DataFormatError(path, f"{len(spectra)} spectra, {len(y)} labels and "
                                    f"{len(objects)} object names")
    if not np.isfinite(spectra).all():
        raise DataFormatError(path, "X holds NaN or infinite values")
    return ScioReadings(objects=[_text(o) for o in objects],
                        materials=[_text(m).strip().lower() for m in y],
                        spectra=spectra, wavelengths=wavelengths)


def read_smm50_folder(folder: str | os.PathLike) -> ScioReadings | None:
    """All SMM50 files of a folder (pickles and SCiO CSVs) as one set; None if it has none."""
    folder = Path(folder)
    if not folder.is_dir():
        return None
    parts = [read_smm50_pickle(p) for p in sorted(folder.glob("*.pkl"))]
    parts += [read_scio(p) for p in sorted(folder.glob("*.csv"))]
    return ScioReadings.concatenate(parts) if parts else None


def paper_material_recipe(smm50: ScioReadings, everyday: ScioReadings,
                          max_per_object: int = MAX_READINGS_PER_OBJECT) -> ScioReadings:
    """The paper's material training set: SMM50 without its fabric readings, plus the foam
    objects of the everyday-objects export, at most ``max_per_object`` readings per object
    (the first ones, in file order)."""
    keep_smm = [i for i, m in enumerate(smm50.materials) if m != "fabric"]
    keep_foam = [i for i, m in enumerate(everyday.materials) if m == "foam"]
    combined = ScioReadings.concatenate([smm50.select(keep_smm), everyday.select(keep_foam)])
    counts: dict[str, int] = {}
    rows = []
    for i, name in enumerate(combined.objects):
        counts[name] = counts.get(name, 0) + 1
        if counts[name] <= max_per_object:
            rows.append(i)
    return combined.select(rows)


def _text(value) -> str:
    return value.decode("latin1") if isinstance(value, bytes) else str(value)
