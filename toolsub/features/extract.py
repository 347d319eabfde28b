"""ESF of PLY files in bulk: read, describe and write the authors' CSV layout.

>>> from toolsub.io.files import ply_files
>>> result = extract_files(ply_files(["data/point_clouds/CUT"]), seed=0, n_jobs=-1,
...                        output="cut.csv")
>>> result.objects[:2], result.features.shape, result.failed

Used by ``toolsub esf``. A file that cannot be read or described is reported in
``result.failed`` with the reason and does not stop the others; the CSV (written atomically)
holds the files that succeeded, in input order.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from toolsub.errors import ToolsubError
from toolsub.features.esf import ESF_LENGTH, esf, resolve_jobs
from toolsub.io.esf_csv import write_esf_csv
from toolsub.io.ply import read_points
from toolsub.progress import progress_bar


@dataclass
class Extraction:
    objects: list[str]                 # file names (the authors' Object column)
    features: np.ndarray               # (len(objects), 640) float32
    failed: list[tuple[str, str]] = field(default_factory=list)  # (path, problem)


def extract_files(files: list[Path], *, seed: int = 0, n_jobs: int = -1,
                  output: str | os.PathLike | None = None, progress: bool = False
                  ) -> Extraction:
    """ESF of each file on ``n_jobs`` threads; writes ``output`` (CSV) when given."""
    rows: list[np.ndarray | None] = [None] * len(files)
    problems: list[str | None] = [None] * len(files)
    bar = progress_bar(len(files), show=progress, unit="cloud", desc="ESF")
    lock = threading.Lock()

    def one(i: int) -> None:
        try:
            rows[i] = esf(read_points(files[i]), seed, name=str(files[i]))
        except (ToolsubError, ValueError) as exc:  # the reader's and ESF's own errors
            problems[i] = str(exc).removeprefix(f"{files[i]}: ")
        except MemoryError:
            problems[i] = "too large to read into memory"
        with lock:
            bar.update(1)

    with ThreadPoolExecutor(max_workers=resolve_jobs(n_jobs)) as pool:
        list(pool.map(one, range(len(files))))
    bar.close()
    done = [i for i, row in enumerate(rows) if row is not None]
    result = Extraction(
        objects=[files[i].name for i in done],
        features=np.stack([rows[i] for i in done]) if done
        else np.empty((0, ESF_LENGTH), np.float32),
        failed=[(str(files[i]), problems[i]) for i in range(len(files)) if rows[i] is None],
    )
    if output is not None and done:
        write_esf_csv(output, result.objects, result.features)
    return result
