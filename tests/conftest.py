"""Shared fixtures. Tests marked ``data`` read the released data under data/ (``make data``);
without it they are skipped locally and fail in CI, where their absence would be a bug.

Tiers: tests marked ``slow`` (they train networks, run the experiments, execute notebooks or
fuzz) form the second tier; ``make test-fast`` runs the rest (``-m "not slow"``), ``make
test`` runs the fast tier first, then the slow one.
"""

import contextlib
import io
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
# ESF rows written by `toolsub train` and the data sets made from clouds are cached by the
# clouds' content, so one cache can serve every session: it stays out of the user's home.
os.environ.setdefault("TOOLSUB_CACHE", str(ROOT / ".pytest_cache" / "toolsub"))

from toolsub import datasets


#: Fixtures shared beyond one test (module or session scope) are computed once per worker
#: process. Under ``pytest -n 2`` (``make test``) the tests that share one, directly or through
#: another test, form one group that one worker runs (none is computed twice, and no two
#: workers write the QUICK run's folder at once). pytest-xdist's own ``--dist loadgroup``
#: cannot do it here (it renames tests through an attribute pytest 9 no longer reads), so
#: the workers write each test's group to a file and :func:`pytest_xdist_make_scheduler`
#: schedules by it.
SHARED_SCOPES = ("module", "package", "session")


def _groups_file(controller_pid: int) -> Path:
    import tempfile

    return Path(tempfile.gettempdir()) / f"toolsub-test-groups-{controller_pid}.tsv"


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_make_scheduler(config, log):
    if config.getvalue("dist") not in ("load", "loadgroup"):
        return None                             # another mode asked for by name: xdist's
    from xdist.scheduler import LoadScopeScheduling

    class SharedFixtureScheduling(LoadScopeScheduling):
        """xdist's scope scheduling with the groups of :func:`xdist_groups` as scopes (the
        largest first), every other test a scope of its own."""

        def _split_scope(self, nodeid):
            if not hasattr(self, "_groups"):
                path = _groups_file(os.getpid())
                lines = path.read_text().splitlines() if path.exists() else []
                self._groups = dict(line.split("\t", 1) for line in lines if "\t" in line)
            return self._groups.get(nodeid, nodeid)

    return SharedFixtureScheduling(config, log)


def pytest_unconfigure(config):
    if not hasattr(config, "workerinput"):      # the controller (or a run without workers)
        _groups_file(os.getpid()).unlink(missing_ok=True)


def pytest_collection_modifyitems(config, items):
    long_tests_first(items)
    if hasattr(config, "workerinput"):          # a pytest-xdist worker: say the groups
        text = "".join(f"{item.nodeid}\t@{group}\n"
                       for item, group in zip(items, xdist_groups(items)) if group)
        path = _groups_file(os.getppid())
        part = path.with_suffix(f".{os.getpid()}.part")
        part.write_text(text)
        part.replace(path)                      # every worker writes the same text
    if (datasets.data_root() / "shape_synthetic_test.csv").exists():
        return
    if os.environ.get("CI"):
        raise pytest.UsageError(f"CI: no data in {datasets.data_root()}; run `make data` first")
    skip = pytest.mark.skip(reason="no data/: run `make data`")
    for item in items:
        if "data" in item.keywords:
            item.add_marker(skip)


def long_tests_first(items) -> None:
    """Reorder ``items`` in place: the tests marked ``long`` first, the rest as collected (a
    stable sort, so every worker collects the same order). The scheduler hands out the largest
    group, then the tests in this order, each worker two ahead: a walkthrough of minutes
    picked up last would leave the other worker idle for its length."""
    items.sort(key=lambda item: item.get_closest_marker("long") is None)


def shared_fixtures(item) -> list[str]:
    """The module or session fixtures (of the tests' own conftest and modules) ``item`` uses,
    each named once per instance: ``module::name`` or, for a session one, ``name``."""
    info = getattr(item, "_fixtureinfo", None)
    out = []
    for name, defs in (info.name2fixturedefs.items() if info else ()):
        if defs and defs[-1].scope in SHARED_SCOPES and defs[-1].baseid:  # not pytest's own
            out.append(name if defs[-1].scope == "session" else f"{item.module.__name__}::{name}")
    return out


def xdist_groups(items) -> list[str | None]:
    """Per test, its worker group (tests linked by shared fixtures), or None: anywhere."""
    parent: dict[str, str] = {}

    def root(key):
        while parent.setdefault(key, key) != key:
            key = parent[key]
        return key

    keys = [shared_fixtures(item) for item in items]
    for names in keys:
        for other in names[1:]:
            parent[root(other)] = root(names[0])
    return [root(names[0]) if names else None for names in keys]


@pytest.fixture
def rng():
    import numpy as np
    return np.random.default_rng(0)


def run_quietly(main, *args, **kwargs) -> str:
    """Call a driver's ``main`` in this process, returning what it printed."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
        main(*args, **kwargs)
    return out.getvalue()


#: Where the session's QUICK run keeps its results. Its cells are keyed by the code they run
#: (toolsub.experiments.fingerprint), so a later session recomputes exactly the cells that a
#: change of code can affect, and serves the others; TOOLSUB_FRESH_QUICK=1 starts afresh.
QUICK_RESULTS = ROOT / ".pytest_cache" / "toolsub" / "quick-results"


#: The real-object study's shape methods the QUICK fixture leaves out (their features and
#: scorers are exercised by others: simple+above, neighbours+descriptors, linear+cues+parts,
#: boosted+geometry+cues, generated+linear+cues+gravity and generated+boosted+cues+authors).
QUICK_SKIPS = ("dual+above", "simple+descriptors", "simple+geometry",
               "boosted+geometry+cues+parts", "generated+boosted+cues+gravity",
               "generated+linear+gravity", "generated+linear+cues+authors")


def quick_methods() -> tuple[str, ...]:
    """The real-object study's shape methods of the QUICK fixture."""
    from toolsub.experiments import methods

    return tuple(m.name for m in methods.for_experiment("exp1", study="real-objects")
                 if m.name not in QUICK_SKIPS)


@pytest.fixture(scope="session")
def quick_results(tmp_path_factory):
    """``(results folder, logs)``: one QUICK run of experiments 1, 2, 3, of the real-object
    study, of the ablation (one variant beside the baseline, two seeds) and of the household
    study, shared by every
    test of the session. The drivers run in this process; their cells' fits run in worker
    processes."""
    import shutil
    from dataclasses import replace

    from toolsub.experiments import exp1, exp2, exp3
    from toolsub.experiments.settings import Settings
    from toolsub.studies.ablation import run as ablation
    from toolsub.studies.household import run as household
    from toolsub.studies.real_objects import run as real_objects

    results = QUICK_RESULTS
    if os.environ.get("TOOLSUB_FRESH_QUICK") or os.environ.get("CI"):
        shutil.rmtree(results, ignore_errors=True)
    results.mkdir(parents=True, exist_ok=True)
    settings = Settings(seeds=(0,), quick=True, jobs=2, results=results)
    logs = {"exp1": run_quietly(exp1.main, settings),
            "exp2": run_quietly(exp2.main, settings),
            "exp3": run_quietly(exp3.main, settings, argv=[]),
            # The study without the methods whose code paths others already run (a
            # TensorFlow fit each): every kind of features and scorer is still there.
            "real_objects": run_quietly(real_objects.main,
                                        replace(settings, methods=quick_methods()), argv=[])}
    logs["ablation"] = run_quietly(ablation.main, replace(
        settings, seeds=(0, 1), variants=("mc-dropout",), material_seeds=1))
    logs["household"] = run_quietly(household.main, settings)
    return results, logs
