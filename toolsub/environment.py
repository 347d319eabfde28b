"""What the environment asks of a run, read in one place for the experiments' settings
(:mod:`toolsub.experiments.settings`), ``toolsub train`` and ``toolsub data check``.

>>> quick_requested()                          # QUICK set and not 0
>>> whole_number(os.environ, "JOBS", 2)        # 2 when unset; a ToolsubError when not a number
>>> set_plan(None, 5)                          # (6, 5): experiment 3's sets, the paper's unless
...                                            # SETS / SET_SIZE say otherwise
"""

from __future__ import annotations

import os
from collections.abc import Mapping

from toolsub.errors import ToolsubError
from toolsub.metrics import PAPER_SET_PLAN

#: The fewest sets per action and objects per set that experiment 3 can draw.
MIN_SETS, MIN_SET_SIZE = 1, 2


def quick_requested(environ: Mapping[str, str] | None = None) -> bool:
    """Whether ``QUICK`` asks for quick runs (``os.environ`` unless given): set and not ``0``.
    The experiments and ``toolsub train`` (its default schedule) read it here."""
    env = os.environ if environ is None else environ
    return env.get("QUICK", "") not in ("", "0")


def whole_number(env: Mapping[str, str], name: str, default):
    """The whole number the variable ``name`` of ``env`` holds, ``default`` when it is unset
    or empty; a ToolsubError naming it when it holds anything else."""
    text = env.get(name, "").strip()
    if not text:
        return default
    try:
        return int(text)
    except ValueError:
        raise ToolsubError(f"{name}={text!r} is not a whole number") from None


def check_at_least(value: int | None, least: int, name: str) -> None:
    """A ToolsubError when ``value`` (given as ``name``) is below ``least``; None passes."""
    if value is not None and value < least:
        raise ToolsubError(f"{name}={value}: too small (at least {least})")


def set_plan(sets: int | None, set_size: int | None, names=("SETS", "SET_SIZE")
             ) -> tuple[int, int]:
    """Experiment 3's ``(sets per action, objects per set)``: ``sets`` and ``set_size`` where
    given (checked, each named in an error by ``names``), else the paper's 6 sets of 10."""
    check_at_least(sets, MIN_SETS, names[0])
    check_at_least(set_size, MIN_SET_SIZE, names[1])
    return (sets if sets is not None else PAPER_SET_PLAN[0],
            set_size if set_size is not None else PAPER_SET_PLAN[1])
