"""The extractor against the authors' ESF tables (computed with the PCL of 2019).

54 of the 60 experiment clouds (30 test objects, 30 real objects) reproduce the authors' rows
(correlation >= 0.98, and each matches its own row best). Six test objects do not, with PCL 1.13
or with the pre-2016 ESF variant (which dropped degenerate triangles instead of redrawing them):
the authors' rows for five poke tools put 68-80 % of the angle (A3) mass in the 90-degree bin,
which no ESF of these clouds does, and cut_74's distance histograms disagree. Their rows were
evidently computed from other versions of these clouds. The test keeps that list exact, so a
regression of the extractor, or a fix of the finding, shows up.
"""

import numpy as np
import pytest

from toolsub import datasets
from toolsub.features.esf import esf_many
from toolsub.io.ply import read_points

pytestmark = pytest.mark.data

AUTHORS_ROWS_NOT_FROM_THESE_CLOUDS = {"cut_74.ply", "poke_12.ply", "poke_32.ply", "poke_37.ply",
                                      "poke_55.ply", "poke_92.ply"}


@pytest.fixture(scope="module")
def comparison():
    test = datasets.shape_test_objects()
    real = datasets.real_objects()
    names = list(test.objects) + [p.name for p in real.cloud_paths]
    authors = np.vstack([test.features, real.esf])
    paths = [datasets.cloud_path(n) for n in test.objects] + list(real.cloud_paths)
    ours = esf_many([read_points(p) for p in paths], seed=0, n_jobs=-1)
    corr = np.corrcoef(np.vstack([ours, authors]))[:60, 60:]
    return names, ours, authors, corr


def test_objects_match_their_own_authors_row(comparison):
    names, _, _, corr = comparison
    checked = [i for i, n in enumerate(names) if n not in AUTHORS_ROWS_NOT_FROM_THESE_CLOUDS]
    assert len(checked) == 54
    for i in checked:
        assert corr[i, i] >= 0.98, f"{names[i]}: correlation {corr[i, i]:.4f}"
        assert corr[i].argmax() == i, f"{names[i]} matches {names[corr[i].argmax()]} best"


def test_the_known_mismatches_are_still_mismatches(comparison):
    names, _, authors, corr = comparison
    for name in AUTHORS_ROWS_NOT_FROM_THESE_CLOUDS:
        i = names.index(name)
        assert corr[i, i] < 0.98
        if name.startswith("poke"):
            a3 = authors[i, :192].reshape(3, 64)
            assert a3[:, 63].sum() / a3.sum() > 0.6  # the 90-degree spike


def test_distance_to_the_authors_rows_is_near_the_seed_noise(comparison):
    names, ours, authors, _ = comparison
    l1 = np.abs(ours - authors).sum(axis=1)
    good = [i for i, n in enumerate(names) if n not in AUTHORS_ROWS_NOT_FROM_THESE_CLOUDS]
    assert np.median(l1[good]) < 0.12   # two seeds of the same cloud differ by about 0.06
