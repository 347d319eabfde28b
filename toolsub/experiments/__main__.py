"""``python -m toolsub.experiments NAME``: run an experiment, a study, the report or the figures.

Settings come from the environment (:mod:`toolsub.experiments.settings`); ``make exp1`` and
the other targets call this.
"""

from __future__ import annotations

import inspect
import sys
from importlib import import_module

from toolsub.errors import ToolsubError
from toolsub.studies.registry import STUDIES

#: Command -> the module whose ``main`` runs it: the paper's experiments, every study of the
#: registry (its folder's name with "-": ``real-objects``), and the tools beside them.
COMMANDS = {"exp1": "toolsub.experiments.exp1", "exp2": "toolsub.experiments.exp2",
            "exp3": "toolsub.experiments.exp3",
            **{folder.replace("_", "-"): f"{package}.run" for folder, package in STUDIES.items()},
            "models": "toolsub.studies.real_objects.selected_models",
            "report": "toolsub.experiments.report", "figures": "toolsub.figures",
            "store-superquadric-fits": "toolsub.experiments.shape_features"}
#: The function each command's module runs (``main`` unless named here); one with an ``argv``
#: parameter is given the other arguments.
ENTRY = {"store-superquadric-fits": "store_superquadric_fits"}


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in COMMANDS:
        print(f"usage: python -m toolsub.experiments {{{','.join(COMMANDS)}}} [options]\n"
              f"{__doc__.splitlines()[2]}", file=sys.stderr if argv and argv[0] not in
              ("-h", "--help") else sys.stdout)
        return 0 if argv and argv[0] in ("-h", "--help") else 2
    entry = getattr(import_module(COMMANDS[argv[0]]), ENTRY.get(argv[0], "main"))
    try:
        if "argv" in inspect.signature(entry).parameters:
            entry(argv=argv[1:])
        else:
            entry()
    except ToolsubError as exc:
        print(f"{argv[0]}: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
