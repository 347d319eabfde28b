"""The exceptions toolsub raises for bad input.

Every error a user can cause (a malformed file, an unknown action, missing data) is a
:class:`ToolsubError`. The command line prints its message and exits with code 2; library
users can catch it, or :class:`ValueError` for the input-format errors.
"""

from __future__ import annotations

import os


class ToolsubError(Exception):
    """Base class of every error caused by the user's input or environment."""


class DataFormatError(ToolsubError, ValueError):
    """A file that cannot be read as what it claims to be.

    The message names the file and, where known, the line (1-based) or field at fault, so that
    the user can open the file at the right place.
    """

    def __init__(self, path: str | os.PathLike | None, problem: str, *,
                 line: int | None = None, field: str | None = None):
        self.path = os.fspath(path) if path is not None else None
        self.problem = problem
        self.line = line
        self.field = field
        where = self.path if self.path is not None else "<input>"
        if line is not None:
            where += f", line {line}"
        if field is not None:
            where += f", field {field!r}"
        #: The file, line and field of the problem, as the message names them.
        self.where = where
        super().__init__(f"{where}: {problem}")


class DataProblems(DataFormatError):
    """Every problem a reader found in a data set's files, not only the first, so that one run
    lists all there is to fix: ``errors`` holds each as a :class:`DataFormatError`. With more
    than one, ``problems`` lists them as ``(where, problem)`` (the command line prints one line
    each) and the message counts them; with one, it is that problem's error."""

    def __init__(self, errors):
        errors = list(errors)
        if not errors:
            raise ValueError("DataProblems needs at least one problem")
        first = errors[0]
        super().__init__(first.path, first.problem, line=first.line, field=first.field)
        self.errors = errors
        self.problems = [(e.where, e.problem) for e in errors] if len(errors) > 1 else []
        if len(errors) > 1:
            files = sorted({e.path or "<input>" for e in errors})
            self.args = (f"{len(errors)} problems in {', '.join(files)}: fix them all "
                         f"(each is listed above) and run again",)


class UnknownActionError(ToolsubError, ValueError):
    """An action name that is not in the action table."""


class MissingDataError(ToolsubError, FileNotFoundError):
    """A data file that should be under data/ is not there; the message says how to get it."""


class CloudError(ToolsubError, ValueError):
    """A point cloud that a feature cannot be computed from (empty, NaN, collinear, ...)."""
