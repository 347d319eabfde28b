"""The studies beyond the paper, as ``python -m toolsub.runs``, ``make report`` and ``make
figures`` find them: the one list of them.

>>> [study.folder for study in STUDIES]     # ['real_objects', 'ablation', 'household']
>>> study("real_objects").driver().CODE.driver()   # the code fingerprint of its driver
>>> [r.TITLE for r in reports().values()]         # the report modules, in the docs' order

A study is a package under :mod:`toolsub.studies` whose ``__init__`` names its ``FOLDER``
(under ``results/``; its command is the folder with "-": ``real-objects``) and ``TARGET`` (its
make target), with a ``run`` module (its driver: ``CODE``, an
:class:`~toolsub.experiments.fingerprint.ExperimentCode`, and ``main(settings)``) and a
``report`` module. The report module provides what the README's report reads from it:

- ``TITLE``, ``TARGET``, ``available(results)``, ``details(results)`` (its section of
  docs/experiments.md), ``headline_rows(results)`` and ``headline_after(results)`` (its rows of
  the README's results table and the lines under it);
- optionally ``FIGURES`` (its figures among the README's key figures),
  ``reproduction_note(results)`` (a sentence for docs/reproduction.md on why retrained
  networks differ), ``machine_note(results)`` (a sentence under the table of numbers measured
  on two machines) and ``doc_blocks(results)`` (``(file under docs/, block name, text)`` of
  the blocks it fills in other pages).

A run of a study whose ``run.json`` records ``inputs_code`` (the experiment-1 and -2 runs whose
models it read) is checked against those runs by the report. Adding a study is a new package
and an entry here; the paper's experiments never import a study. The driver and the report
are imported when asked for, so that running one study never imports another.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from types import ModuleType

from toolsub.errors import ToolsubError
from toolsub.studies import ablation, household, real_objects


def _real_objects() -> tuple[ModuleType, ModuleType]:
    from toolsub.studies.real_objects import report, run

    return run, report


def _ablation() -> tuple[ModuleType, ModuleType]:
    from toolsub.studies.ablation import report, run

    return run, report


def _household() -> tuple[ModuleType, ModuleType]:
    from toolsub.studies.household import report, run

    return run, report


@dataclass(frozen=True)
class Study:
    """One study: its package (``FOLDER``, ``TARGET``) and how to import its two modules."""

    package: ModuleType
    modules: Callable[[], tuple[ModuleType, ModuleType]]

    @property
    def folder(self) -> str:
        return self.package.FOLDER

    @property
    def command(self) -> str:
        return self.folder.replace("_", "-")

    def driver(self) -> ModuleType:
        return self.modules()[0]

    def report(self) -> ModuleType:
        return self.modules()[1]


#: The studies, in the order of the docs.
STUDIES = (Study(real_objects, _real_objects), Study(ablation, _ablation),
           Study(household, _household))


def study(folder: str) -> Study:
    """The study writing ``results/<folder>/``; an unknown one lists the known ones."""
    for entry in STUDIES:
        if entry.folder == folder:
            return entry
    raise ToolsubError(f"unknown study {folder!r}; the studies are "
                       f"{', '.join(s.folder for s in STUDIES)}")


def reports() -> dict[str, ModuleType]:
    """Folder -> report module of every study."""
    return {entry.folder: entry.report() for entry in STUDIES}
