"""``python -m toolsub.runs store-superquadric-fits``: fit every cloud experiment 1 uses and
write the committed fits (:data:`~toolsub.experiments.shape_features.SQ_STORE`) that give every
machine the same experiment-1 superquadric numbers.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from toolsub import datasets
from toolsub.experiments.shape_features import SQ_CHUNK, SQ_STORE, fit_rows


def store_header() -> str:
    """The comment lines of :data:`SQ_STORE`: what it is, what wrote it, on which machine."""
    from toolsub.machine import machine_record, machine_summary

    return ("# Two-part superquadric fits (seed 0) of the released clouds, keyed by each "
            "cloud's SHA-256.\n# Written by `python -m toolsub.runs "
            "store-superquadric-fits` (toolsub.runs.superquadric_store); do not edit.\n"
            f"# Made on {machine_summary(machine_record())}.\n")


def store_superquadric_fits(argv=None) -> Path:
    """Fit every cloud experiment 1 uses and write :data:`SQ_STORE` into the package's
    resources (``python -m toolsub.runs store-superquadric-fits``; two processes)."""
    import io

    from joblib import Parallel, delayed

    from toolsub.io.files import write_atomically

    names = set(datasets.shape_test_objects().objects)
    for action in datasets.action_table().actions:
        names.update(datasets.shape_train(action).objects)
    names = sorted(names)
    chunks = [names[i:i + SQ_CHUNK] for i in range(0, len(names), SQ_CHUNK)]
    table = pd.concat(Parallel(n_jobs=2)(delayed(fit_rows)(c) for c in chunks),
                      ignore_index=True).sort_values("name")
    target = Path(__file__).resolve().parent.parent / "resources" / SQ_STORE
    header = store_header()
    buffer = io.StringIO()
    table.to_csv(buffer, index=False, float_format="%.17g")
    write_atomically(target, (header + buffer.getvalue()).encode())
    print(f"wrote {target}: {len(table)} clouds")
    return target

