"""The one rule for the names a data set gives: actions, materials, objects, readings, clouds.

>>> name_problem("hit", "action") is None
True
>>> name_problem("x/../../escaped", "action")
"action 'x/../../escaped': a name is ASCII letters, digits, '_', '-', '+' and '.', starting with a letter or digit"
>>> name_problem("mean", "action")
"action 'mean': the name of the mean row of the results' summaries; call it otherwise"

A name becomes part of a file name (experiment 2's model of an action), a column of a results
table, a row of a summary, a key of an array file and a word of ``real_objects.csv``'s
``actions`` cell (separated by spaces), so one rule serves all of them: the check of a data
folder (:mod:`toolsub.datacheck`) refuses every name that breaks it, with its file and line,
and ``toolsub train`` refuses an action name by the same rule.
"""

from __future__ import annotations

import re

from toolsub.io.limits import MAX_NAME_CHARS
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]*")
#: Names that the results' tables already use for a row of their own.
RESERVED = {"action": {"mean": "the name of the mean row of the results' summaries",
                       "action": "the first column of actions.csv's header (a second header?)"}}


def name_problem(name: str, kind: str) -> str | None:
    """What is wrong with ``name`` as the name of a ``kind`` (``action``, ``material``,
    ``object``, ``reading``, ``cloud``), or None when it follows the rule."""
    shown = _shown(name)
    if not name:
        return f"the {kind} has no name"
    if len(name) > MAX_NAME_CHARS:
        return f"{kind} {shown}: {len(name)} characters, at most {MAX_NAME_CHARS} (names " \
               f"become parts of file names)"
    if not _NAME.fullmatch(name):
        return f"{kind} {shown}: a name is ASCII letters, digits, '_', '-', '+' and '.', " \
               f"starting with a letter or digit"
    why = RESERVED.get(kind, {}).get(name.lower())
    if why:
        return f"{kind} {shown}: {why}; call it otherwise"
    return None


def _shown(name: str) -> str:
    from toolsub.io.text import printable

    text = printable(name)
    return repr(text if len(text) <= 80 else text[:77] + "...")
