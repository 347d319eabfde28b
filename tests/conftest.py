"""Shared fixtures. Tests marked ``data`` read the released data under data/ (``make data``);
without it they are skipped locally and fail in CI, where their absence would be a bug."""

import os
import tempfile

import pytest

# ESF caches written by `toolsub train` during the tests stay out of the user's home.
os.environ.setdefault("TOOLSUB_CACHE", tempfile.mkdtemp(prefix="toolsub-test-cache-"))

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
