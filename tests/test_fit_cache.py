"""toolsub.models.fit_cache: a fit is read back as it was made, and only for the same fit."""

import numpy as np
import pytest

from toolsub.features.steps import Features
from toolsub.models import DualScorer, MATERIAL_DUAL
from toolsub.models.config import quick_config
from toolsub.models.fit_cache import cached_fit, fit_key
from toolsub.models.linear import LinearScorer


def rows(seed=0, n=24, d=6):
    rng = np.random.default_rng(seed)
    y = np.arange(n) % 2
    return Features("spectrum-derivative", rng.normal(size=(n, d)) + y[:, None]), y, \
        [f"object{i // 2}" for i in range(n)]


def test_a_cached_fit_is_read_back_and_scores_as_the_fit_made_it(tmp_path, monkeypatch):
    X, y, groups = rows()
    first = cached_fit(LinearScorer(), X, y, groups, cache=tmp_path)
    assert len(list(tmp_path.glob("*.npz"))) == 1
    fitted = []
    monkeypatch.setattr(LinearScorer, "fit", lambda self, *a, **k: fitted.append(1) or self)
    again = cached_fit(LinearScorer(), X, y, groups, cache=tmp_path)
    assert fitted == [] and again is not first
    np.testing.assert_array_equal(again.score(X), first.score(X))


def test_another_fit_is_not_served_a_cached_one(tmp_path):
    X, y, groups = rows()
    key = fit_key(LinearScorer(), X, y, groups)
    other_X = Features(X.kind, X.values.copy())
    other_X.values[0, 0] += 1e-12
    assert fit_key(LinearScorer(C=0.5), X, y, groups) != key            # parameters
    assert fit_key(LinearScorer(), other_X, y, groups) != key           # rows
    assert fit_key(LinearScorer(), X, 1 - y, groups) != key             # labels
    assert fit_key(LinearScorer(), X, y, groups[::-1]) != key           # objects
    assert fit_key(LinearScorer(), Features("esf", X.values), y, groups) != key   # kind
    assert fit_key(LinearScorer(), X, y, list(groups)) == key


def test_a_damaged_cache_file_costs_only_the_fit(tmp_path):
    X, y, groups = rows()
    first = cached_fit(LinearScorer(), X, y, groups, cache=tmp_path)
    (cached,) = tmp_path.glob("*.npz")
    cached.write_bytes(b"not a scorer")
    again = cached_fit(LinearScorer(), X, y, groups, cache=tmp_path)
    np.testing.assert_array_equal(again.score(X), first.score(X))
    unwritable = tmp_path / "a file"
    unwritable.write_text("")
    assert cached_fit(LinearScorer(), X, y, groups, cache=unwritable).score(X).shape == (24,)


@pytest.mark.slow
def test_a_network_read_back_is_the_network_fitted_bit_for_bit(tmp_path):
    X, y, groups = rows(d=331)
    fitted = cached_fit(DualScorer(quick_config(MATERIAL_DUAL), schedule="quick"), X, y, groups,
                        cache=tmp_path)
    read = cached_fit(DualScorer(quick_config(MATERIAL_DUAL), schedule="quick"), X, y, groups, cache=tmp_path)
    assert read is not fitted
    for a, b in zip((*fitted.base_.kernels, *fitted.base_.biases, fitted.head_kernel_,
                     fitted.anchor_embeddings_, fitted.scaler_.scale),
                    (*read.base_.kernels, *read.base_.biases, read.head_kernel_,
                     read.anchor_embeddings_, read.scaler_.scale)):
        np.testing.assert_array_equal(a, b)
    assert read.history_.to_meta() == fitted.history_.to_meta()
