"""What the experiments share: schedules for a run, data fingerprints, tidy score rows."""

from __future__ import annotations

import numpy as np
import pandas as pd

from toolsub.models.config import quick_config

SCORE_COLUMNS = ["protocol", "method", "seed", "action", "item", "label", "score"]


def network_config(config, settings) -> tuple[object, str]:
    """``(config, schedule name)`` for a run: the asked schedule, or the quick one."""
    if settings.quick:
        return quick_config(config), "quick"
    config.schedules[settings.schedule]  # an unknown name fails here, listing the known ones
    return config, settings.schedule


def release_tensorflow() -> None:
    """Free what a finished fit left behind (a worker runs many cells) and keep what the next
    fits reuse.

    Fits of one network layout share one compiled training epoch per process
    (:class:`toolsub.models.training.EpochProgram`), so a fit no longer leaves a graph behind
    and Keras' session is not cleared: clearing it also drops TensorFlow's instantiated
    functions, which each later fit would then instantiate again (``make bench-train-loop``
    measures the loop with and without). What remains is the fit's own networks and arrays: a
    garbage collection frees them. Measured once here over 60 pairs of short dual and Simple
    NN fits in one process, memory grew by 8 MiB (3 MiB when the session was cleared).

    A full collection scans every object of the process, TensorFlow's and Keras' modules
    included: about a second a cell. After the first one, everything still alive (the
    imported libraries) is frozen out of the collector's view (``gc.freeze``), so later
    collections scan only what the fits since made: milliseconds. Nothing a result depends on
    changes, only when memory is given back."""
    import gc

    gc.collect()
    if not gc.get_freeze_count():
        gc.freeze()


def digest(*arrays) -> str:
    """A short SHA-256 of arrays or strings (for cache keys: the data a cell trains on)."""
    import hashlib

    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes() if isinstance(a, np.ndarray)
                 else str(a).encode())
    return h.hexdigest()[:16]


def table_digest(table, labels: bool = True) -> str:
    """:func:`digest` of an ESF table as a cell's parameters name the data it trains on: its
    features, its labels (``labels=False``: an anchor table, whose labels are all 1) and its
    objects."""
    return digest(table.features, *((table.labels,) if labels else ()), *table.objects)


def readings_digest(readings) -> str:
    """:func:`digest` of readings as a cell's parameters name them: spectra, objects,
    materials."""
    return digest(readings.spectra, *readings.objects, *readings.materials)


def score_rows(protocol: str, method: str, seed: int, action: str, items, labels, scores,
               **extra) -> pd.DataFrame:
    frame = pd.DataFrame({"protocol": protocol, "method": method, "seed": int(seed),
                          "action": action, "item": list(items),
                          "label": np.asarray(labels).astype(int),
                          "score": np.asarray(scores, dtype=float)})
    for key, value in extra.items():
        frame[key] = value
    return frame


def cell_config(p: dict):
    """The network config a cell's parameters carry (None for a scorer without one)."""
    from toolsub.models.config import config_from_dict

    return config_from_dict(p["config"]) if "config" in p else None
