"""The studies beyond the paper, as the paper's report, ``make report`` and ``make figures``
find them: one entry per study, the folder it writes under ``results/`` and its package.

>>> STUDIES["real_objects"]                 # 'toolsub.studies.real_objects'
>>> driver("real_objects").CODE.driver()     # the code fingerprint of its driver
>>> [r.TITLE for r in reports().values()]   # the report modules, in the order of the docs

A study is a package with a ``run`` module (its driver: ``CODE``, an
:class:`~toolsub.experiments.fingerprint.ExperimentCode`, and ``main(settings)``) and a
``report`` module. The report module provides what the paper's report reads from it:

- ``TITLE``, ``TARGET`` (its make target), ``available(results)``, ``details(results)`` (its
  section of docs/experiments.md), ``headline_rows(results)`` and ``headline_after(results)``
  (its rows of the README's results table and the lines under it);
- optionally ``FIGURES`` (its figures among the README's key figures),
  ``reproduction_note(results)`` (a sentence for docs/reproduction.md on why retrained
  networks differ), ``machine_note(results)`` (a sentence under the table of numbers measured
  on two machines) and ``doc_blocks(results)`` (``(file under docs/, block name, text)`` of
  the blocks it fills in other pages).

A run of a study whose ``run.json`` records ``inputs_code`` (the experiment-1 and -2 runs whose
models it read) is checked against those runs by the report. Adding a study is a new package
and an entry here; the paper's drivers and report stay as they are.
"""

from __future__ import annotations

from importlib import import_module
from types import ModuleType

#: The studies: the folder each writes under results/ -> its package, in the order of the docs.
STUDIES = {"real_objects": "toolsub.studies.real_objects",
           "ablation": "toolsub.studies.ablation"}


def driver(folder: str) -> ModuleType:
    """The study's driver module (``<package>.run``)."""
    return import_module(f"{STUDIES[folder]}.run")


def report(folder: str) -> ModuleType:
    """The study's report module (``<package>.report``)."""
    return import_module(f"{STUDIES[folder]}.report")


def reports() -> dict[str, ModuleType]:
    """Folder -> report module of every study (imported by name: a study reads the paper's
    results, never the other way round)."""
    return {folder: report(folder) for folder in STUDIES}
