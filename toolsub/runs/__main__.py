"""``python -m toolsub.runs NAME``: run an experiment, a study, the report or the figures.

Settings come from the environment (:mod:`toolsub.experiments.settings`); ``make exp1`` and
the other targets call this. Each command imports only what it runs: ``exp1`` never imports
a study, so a broken study cannot stop the paper's experiments.
"""

from __future__ import annotations

import inspect
import sys
from collections.abc import Callable

from toolsub.errors import ToolsubError
from toolsub.runs.studies import STUDIES


def _exp1():
    from toolsub.experiments import exp1

    return exp1.main


def _exp2():
    from toolsub.experiments import exp2

    return exp2.main


def _exp3():
    from toolsub.experiments import exp3

    return exp3.main


def _models():
    from toolsub.studies.real_objects import selected_models

    return selected_models.main


def _report():
    from toolsub.runs import report

    return report.main


def _figures():
    from toolsub.runs import notebooks

    return notebooks.main


def _store_superquadric_fits():
    from toolsub.runs import superquadric_store

    return superquadric_store.store_superquadric_fits


#: Command -> what gives the function it runs: the paper's experiments, every study of
#: :data:`~toolsub.runs.studies.STUDIES` (its folder's name with "-": ``real-objects``), and
#: the tools beside them. A function with an ``argv`` parameter is given the other arguments.
COMMANDS: dict[str, Callable[[], Callable]] = {
    "exp1": _exp1, "exp2": _exp2, "exp3": _exp3,
    **{entry.command: (lambda entry=entry: entry.driver().main) for entry in STUDIES},
    "models": _models, "report": _report, "figures": _figures,
    "store-superquadric-fits": _store_superquadric_fits}


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in COMMANDS:
        print(f"usage: python -m toolsub.runs {{{','.join(COMMANDS)}}} [options]\n"
              f"{__doc__.splitlines()[2]}", file=sys.stderr if argv and argv[0] not in
              ("-h", "--help") else sys.stdout)
        return 0 if argv and argv[0] in ("-h", "--help") else 2
    entry = COMMANDS[argv[0]]()
    try:
        if "argv" in inspect.signature(entry).parameters:
            entry(argv=argv[1:])
        else:
            entry()
    except ToolsubError as exc:
        from toolsub.cli import error_lines

        print("\n".join(error_lines(exc, argv[0])), file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
