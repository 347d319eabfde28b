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


def pytest_collection_modifyitems(config, items):
    if (datasets.data_root() / "shape_synthetic_test.csv").exists():
        return
    if os.environ.get("CI"):
        raise pytest.UsageError(f"CI: no data in {datasets.data_root()}; run `make data` first")
    skip = pytest.mark.skip(reason="no data/: run `make data`")
    for item in items:
        if "data" in item.keywords:
            item.add_marker(skip)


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
#: scorers are exercised by others: simple+above, neighbours+descriptors).
QUICK_SKIPS = ("dual+above", "simple+descriptors", "simple+geometry")


def quick_methods() -> tuple[str, ...]:
    """The real-object study's shape methods of the QUICK fixture."""
    from toolsub.experiments import methods

    return tuple(m.name for m in methods.for_experiment("exp1", study="real-objects")
                 if m.name not in QUICK_SKIPS)


@pytest.fixture(scope="session")
def quick_results(tmp_path_factory):
    """``(results folder, logs)``: one QUICK run of experiments 1, 2, 3, of the real-object
    study and of the ablation (one variant beside the baseline, two seeds), shared by every
    test of the session. The drivers run in this process; their cells' fits run in worker
    processes."""
    import shutil
    from dataclasses import replace

    from toolsub.experiments import exp1, exp2, exp3
    from toolsub.experiments.settings import Settings
    from toolsub.studies.ablation import run as ablation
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
    return results, logs
