"""What a run records: its ``run.json`` (settings, configs, the code and machine that made it,
timings), and the whole run of one of the paper's drivers.

>>> record = run_record(settings, configs, watch.seconds, {"experiment": 1}, code=driver_code)
>>> write_run(record, out / "run.json")       # keeps who computed cells a rerun read back
>>> run_experiment(settings, CODE, "exp1", run_shape_methods, "exp1")   # a driver's main
"""

from __future__ import annotations

import json
import platform
from pathlib import Path

from toolsub import datacheck
from toolsub.experiments import methods
from toolsub.experiments.runner import current_commit
from toolsub.experiments.settings import Settings
from toolsub.io.files import staged_files
from toolsub.io.writers import write_json
from toolsub.results import RUN_RECORD, run_folder


def run_record(settings: Settings, configs: dict, stages: dict[str, float],
               extra: dict | None = None, code: str | None = None) -> dict:
    """The content of ``run.json``: settings, resolved configs, commit, the code fingerprint
    of the driver (``code``), package versions, timings."""
    from importlib import metadata

    from toolsub import __version__

    versions = {"toolsub": __version__, "python": platform.python_version()}
    # Read from the installed packages' metadata: the workers import TensorFlow, the driver not.
    for name, dist in (("numpy", "numpy"), ("pandas", "pandas"), ("scipy", "scipy"),
                       ("scikit-learn", "scikit-learn"), ("statsmodels", "statsmodels"),
                       ("joblib", "joblib"), ("keras", "keras"),
                       ("tensorflow", "tensorflow-cpu"), ("tensorflow", "tensorflow")):
        if name not in versions:
            try:
                versions[name] = metadata.version(dist)
            except metadata.PackageNotFoundError:
                pass
    import toolsub.models.networks  # noqa: F401  (TensorFlow as the workers load it, quietly)
    from toolsub.machine import machine_record

    return {"settings": settings.to_meta(), "configs": configs, "commit": current_commit(),
            "code": code, "machine": machine_record(tensorflow=True),
            "versions": versions, "seconds": {k: round(v, 2) for k, v in stages.items()},
            **(extra or {})}


def run_experiment(settings: Settings, code, name: str, run_methods, stage: str) -> None:
    """A paper driver's whole run: its methods of the registry (``METHODS`` may narrow them)
    through ``run_methods(settings, chosen, out, cell code, stage)`` into
    ``results/<name>/``, then its ``run.json`` and the mean accuracies on the terminal."""
    # Every problem of its data, before any work.
    datacheck.require(name, set_plan=settings.set_plan())
    driver_code = code.driver()  # the code as it was when the run began
    chosen = methods.runnable(methods.for_experiment(name, settings.methods), settings.methods,
                              readings=name != "exp1")
    out = run_folder(settings.results, name)
    # The tables and the record are written beside the folder and moved in whole at the end:
    # a run that fails midway leaves the last run's files (the caches stay inside).
    with staged_files(out, last=(RUN_RECORD,)) as tables:
        summary, fields, watch = run_methods(settings, chosen, out, code.cells(), stage,
                                             tables=tables)
        configs = fields.pop("configs")
        write_run(run_record(settings, configs, watch.seconds,
                             {"experiment": int(name[-1]), **fields}, code=driver_code),
                  tables / RUN_RECORD, previous=out / RUN_RECORD)
    print(summary[summary["action"] == "mean"].to_string(index=False))
    print(f"wrote {out}/ in {sum(watch.seconds.values()):.0f} s")


def write_run(record: dict, path: Path, previous: Path | None = None) -> None:
    """Write ``run.json``. A rerun that computed no cell (all served from the cache, the same
    cell code) keeps, from the file it replaces (``previous``, default ``path``: where the
    record is written into a staging folder, the one it will replace), ``computed_by``: the
    commit, seconds (in all and per stage) and cell count of the run that computed them, so
    the report says what the results cost, not what reading them back did."""
    path = Path(path)
    try:
        previous = json.loads(Path(previous or path).read_text())
    except (OSError, ValueError):
        previous = {}
    cells = record.get("cells") or {}
    # The same cells: the same cell code and the settings that choose them (a QUICK run, or
    # one of a few METHODS, writes other cells into the same folder); not the workers.
    same_cells = previous.get("cell_code") is not None and \
        previous.get("cell_code") == record.get("cell_code") and \
        _cell_settings(previous) == _cell_settings(record)
    if cells.get("total") and not cells.get("computed"):
        # Served from the cache: the run that computed these cells (same cell code) said so.
        computed_by = (previous.get("computed_by") or _computing(previous)) if same_cells \
            else None
    else:
        computed_by = _computing(record)
    write_json({**record, "computed_by": computed_by}, path)


#: Settings that say how a run was carried out, not which cells it holds.
RUN_ONLY_SETTINGS = ("backend", "jobs", "scheduler", "results")


def _cell_settings(record: dict) -> dict:
    return {k: v for k, v in (record.get("settings") or {}).items()
            if k not in RUN_ONLY_SETTINGS}


def _computing(record: dict) -> dict | None:
    """What the run of ``record`` computed: commit, cells and seconds (None if nothing)."""
    cells = record.get("cells") or {}
    if cells.get("total") and not cells.get("computed"):
        return None
    return {"commit": record.get("commit"), "cells": cells.get("computed"),
            "seconds": round(sum(record.get("seconds", {}).values()), 1),
            "stages": dict(record.get("seconds", {}))}
