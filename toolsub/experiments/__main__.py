"""``python -m toolsub.experiments NAME``: run an experiment, the report or the figures.

Settings come from the environment (:mod:`toolsub.experiments.settings`); ``make exp1`` and
the other targets call this.
"""

from __future__ import annotations

import sys
from importlib import import_module

from toolsub.errors import ToolsubError

#: Command -> the module whose ``main`` runs it (those of ARGUMENTS take the other arguments).
COMMANDS = {"exp1": "toolsub.experiments.exp1", "exp2": "toolsub.experiments.exp2",
            "exp3": "toolsub.experiments.exp3",
            "exp1-ablation": "toolsub.experiments.exp1_ablation",
            "report": "toolsub.experiments.report", "figures": "toolsub.figures",
            "models": "toolsub.experiments.ship"}
ARGUMENTS = ("exp3", "report", "figures", "models")


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in COMMANDS:
        print(f"usage: python -m toolsub.experiments {{{','.join(COMMANDS)}}} [options]\n"
              f"{__doc__.splitlines()[2]}", file=sys.stderr if argv and argv[0] not in
              ("-h", "--help") else sys.stdout)
        return 0 if argv and argv[0] in ("-h", "--help") else 2
    module = import_module(COMMANDS[argv[0]])
    try:
        if argv[0] in ARGUMENTS:
            module.main(argv=argv[1:])
        else:
            module.main()
    except ToolsubError as exc:
        print(f"{argv[0]}: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
