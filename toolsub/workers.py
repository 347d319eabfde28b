"""Fits shared with worker processes, for fits that each take seconds of one core.

TensorFlow runs each of toolsub's fits on one thread (:mod:`toolsub.models.networks`: the
fastest for these small networks, and the only way a fit gives the same numbers everywhere),
and fits in threads of one process queue behind each other; so ``toolsub train`` puts the
other cores to work with processes: joblib's loky workers, new interpreters of this Python (a
user's script without a ``__main__`` guard is not run again in them). Every fit is seeded by
its arguments alone, so a result is the same number for number wherever it was computed.

>>> results = in_workers(fit_fold, tasks, workers=usable_cores())   # in the tasks' order
>>> with in_background(fit, data) as later:   # begun in a worker where a core is free
...     ...                                    # this process works on meanwhile
...     model = later.result()                 # fit(data), or its error raised here

A worker that dies (killed, out of memory) costs only time: its work is done again here. A
worker draws no progress bars: its stderr is the terminal's too, and bars from several
processes would overwrite each other's lines.
"""

from __future__ import annotations

import io
import os
import sys
from collections.abc import Callable, Sequence


def usable_cores() -> int:
    """The cores this process may run on (a container or taskset can allow fewer than
    exist)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return os.cpu_count() or 1


class _NotATerminal(io.TextIOBase):
    """A worker's stderr: what is written goes on to the terminal, but it says it is none, so
    that the work's progress bars (shown on a terminal only) stay off."""

    def __init__(self, stream):
        self.stream = stream

    def isatty(self) -> bool:
        return False

    def writable(self) -> bool:
        return True

    def write(self, text: str) -> int:
        return self.stream.write(text)

    def flush(self) -> None:
        self.stream.flush()


class _Raised:
    """What a worker's function raised, carried back as its result, so that this process
    raises the error of the first task that failed in the tasks' order, not of whichever
    worker failed first."""

    def __init__(self, error: Exception):
        self.error = error


#: The variables a task takes from the process that gives it (toolsub's own).
ENVIRONMENT_PREFIX = "TOOLSUB_"


def task_environment() -> dict[str, str]:
    """This process's ``TOOLSUB_*`` variables (the data folder, the cache, a user's methods),
    to travel with a task: loky keeps its workers between calls, and a worker started earlier
    holds the environment of that moment."""
    return {k: v for k, v in os.environ.items() if k.startswith(ENVIRONMENT_PREFIX)}


def adopt_environment(environment: dict[str, str]) -> None:
    """Make this (worker) process's ``TOOLSUB_*`` variables exactly ``environment``."""
    for key in [k for k in os.environ if k.startswith(ENVIRONMENT_PREFIX)]:
        if key not in environment:
            del os.environ[key]
    os.environ.update(environment)


def _in_worker(function: Callable, environment: dict[str, str], *args):
    """``function(*args)`` in a worker process, under the giving process's ``TOOLSUB_*``
    variables and with no progress bars; its error returned as a :class:`_Raised`."""
    adopt_environment(environment)
    if not isinstance(sys.stderr, _NotATerminal):
        sys.stderr = _NotATerminal(sys.stderr)
    try:
        return function(*args)
    except Exception as error:
        return _Raised(error)


def _returned(result):
    """A worker's result, or the error it carried raised here."""
    if isinstance(result, _Raised):
        raise result.error
    return result


def in_workers(function: Callable, tasks: Sequence, workers: int = 1,
               done: Callable[[int], None] | None = None) -> list:
    """``[function(task) for task in tasks]``, shared by up to ``workers`` worker processes
    (1: in this process, one after the other). ``done(k)`` is called as the ``k``-th result
    (from 0) comes back. An error of ``function`` itself is raised here: the first task's (in
    the tasks' order) that failed, whichever worker failed first."""
    workers = min(int(workers), len(tasks))
    if workers > 1:
        from joblib import Parallel, delayed, parallel_config
        from joblib.externals.loky.process_executor import TerminatedWorkerError

        results, environment = [], task_environment()
        try:
            # One thread per worker: the cores are the workers'.
            with parallel_config(backend="loky", n_jobs=workers, inner_max_num_threads=1):
                for result in Parallel(return_as="generator")(
                        delayed(_in_worker)(function, environment, task) for task in tasks):
                    results.append(_returned(result))
                    if done is not None:
                        done(len(results) - 1)
            return results
        except TerminatedWorkerError:
            tasks = tasks[len(results):]
    else:
        results = []
    for task in tasks:
        results.append(function(task))
        if done is not None:
            done(len(results) - 1)
    return results


def in_background(function: Callable, *args) -> Background:
    """``function(*args)`` begun in a worker process of its own where this process may run on
    more than one core (else it runs when its result is asked for): see
    :class:`Background`."""
    return Background(function, args)


class Background:
    """Work begun in a worker process: :meth:`result` waits for it (the function's error is
    raised as it would be here; a worker that died leaves the work to this process),
    :meth:`cancel` ends the worker (when what needed the result failed). Use it as a context
    manager to cancel whatever was not waited for."""

    def __init__(self, function: Callable, args: tuple, worker: bool = True):
        self.function, self.args = function, args
        self.executor = self.future = None
        if not worker or usable_cores() < 2:
            return
        from joblib.externals.loky import BrokenProcessPool, ProcessPoolExecutor

        try:
            self.executor = ProcessPoolExecutor(max_workers=1)
            self.future = self.executor.submit(_in_worker, function, task_environment(), *args)
        except (OSError, BrokenProcessPool):
            self.cancel()

    @classmethod
    def here(cls, function: Callable, *args) -> Background:
        """``function(*args)``, run in this process when its result is asked for (work too
        short to start a worker for, behind the same interface)."""
        return cls(function, args, worker=False)

    def result(self):
        from joblib.externals.loky import BrokenProcessPool

        try:
            if self.future is not None:
                return _returned(self.future.result())
        except BrokenProcessPool:
            pass
        finally:
            self.cancel()
        return self.function(*self.args)

    def cancel(self) -> None:
        if self.executor is not None:
            self.executor.shutdown(wait=False, kill_workers=True)
        self.executor = self.future = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.cancel()
