import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from toolsub.errors import CloudError
from toolsub.features.esf import esf, esf_many, stock_esf


def box_surface(rng, n=3000, size=(1.0, 0.4, 0.2)):
    """Points on the surface of a box: a cloud with a real inside and outside."""
    points = rng.uniform(-1, 1, size=(n, 3))
    axis = rng.integers(0, 3, n)
    points[np.arange(n), axis] = np.sign(points[np.arange(n), axis])
    return (points * np.asarray(size)).astype(np.float32)


@pytest.fixture
def cloud(rng):
    return box_surface(rng)


def test_descriptor_is_a_normalised_histogram(cloud):
    d = esf(cloud)
    assert d.shape == (640,) and d.dtype == np.float32
    assert (d >= 0).all() and d.sum() == pytest.approx(1.0, abs=1e-5)


def test_same_seed_same_bits_different_seed_close(cloud):
    np.testing.assert_array_equal(esf(cloud, seed=7), esf(cloud, seed=7))
    a, b = esf(cloud, seed=1), esf(cloud, seed=2)
    assert not np.array_equal(a, b)
    assert np.corrcoef(a, b)[0, 1] > 0.99


def test_equals_stock_pcl_after_srand_of_the_same_second(cloud):
    # Stock PCL seeds rand() with time(nullptr) inside compute: a call that starts and ends in
    # the same second used that second as its seed.
    # A call takes ~10 ms, so one of 50 tries starts and ends in the same second for sure.
    for _ in range(50):
        before = int(time.time())
        stock = stock_esf(cloud)
        if int(time.time()) == before:
            break
    else:
        pytest.fail("the clock ticked during 50 stock calls in a row")
    np.testing.assert_array_equal(esf(cloud, seed=before), stock)


def test_seed_none_seeds_from_the_clock_in_seconds(cloud, monkeypatch):
    # A fixed clock makes the check deterministic: seed=None must use int(time.time()).
    monkeypatch.setattr(time, "time", lambda: 1_700_000_123.75)
    np.testing.assert_array_equal(esf(cloud, seed=None), esf(cloud, seed=1_700_000_123))


def test_same_bits_in_another_process(cloud, tmp_path):
    np.save(tmp_path / "c.npy", cloud)
    code = ("import sys, numpy as np; from toolsub.features.esf import esf; "
            "np.save(sys.argv[2], esf(np.load(sys.argv[1]), seed=11))")
    subprocess.run([sys.executable, "-c", code, str(tmp_path / "c.npy"),
                    str(tmp_path / "d.npy")], check=True)
    np.testing.assert_array_equal(np.load(tmp_path / "d.npy"), esf(cloud, seed=11))


def test_threads_at_once_give_the_serial_results(rng):
    clouds = [box_surface(rng, n, size) for n, size in
              [(500, (1, 1, 1)), (4000, (1, .2, .2)), (2000, (2, 1, .1)), (800, (1, .5, .5))]]
    serial = [esf(c, seed=3) for c in clouds]
    with ThreadPoolExecutor(max_workers=8) as pool:
        parallel = list(pool.map(lambda i: esf(clouds[i % 4], seed=3), range(32)))
    for i, d in enumerate(parallel):
        np.testing.assert_array_equal(d, serial[i % 4])


def test_esf_many_does_not_depend_on_jobs_or_order(rng):
    clouds = [box_surface(rng, 600 + 100 * i) for i in range(6)]
    one = esf_many(clouds, seed=5, n_jobs=1)
    two = esf_many(clouds, seed=5, n_jobs=2)
    backwards = esf_many(clouds[::-1], seed=5, n_jobs=-1)[::-1]
    assert one.shape == (6, 640)
    np.testing.assert_array_equal(one, two)
    np.testing.assert_array_equal(one, backwards)
    done = []
    esf_many(clouds[:3], on_done=done.append)
    assert sorted(done) == [0, 1, 2]
    assert esf_many([]).shape == (0, 640)


def test_dtype_layout_and_copies_give_the_same_answer(cloud):
    reference = esf(cloud)
    np.testing.assert_array_equal(esf(cloud.astype(np.float64)), reference)
    np.testing.assert_array_equal(esf(np.asfortranarray(cloud)), reference)
    strided = np.zeros((len(cloud), 6), np.float32)
    strided[:, ::2] = cloud
    np.testing.assert_array_equal(esf(strided[:, ::2]), reference)
    np.testing.assert_array_equal(esf(cloud.tolist()), reference)
    integers = np.round(cloud * 100).astype(np.int32)
    assert esf(integers).shape == (640,)


@pytest.mark.parametrize("points, problem", [
    (np.zeros((0, 3), np.float32), "at least 3 points"),
    (np.zeros((2, 3), np.float32), "at least 3 points"),
    (np.ones((50, 3), np.float32), "coincide"),
    (np.array([[0, 0, 0], [1, 1, 1]] * 20, np.float32), "on a line"),
    (np.outer(np.linspace(0, 1, 100), [1, 2, 3]).astype(np.float32), "on a line"),
    (np.zeros((10, 2), np.float32), r"shape \(10, 2\)"),
    (np.zeros((10, 3, 1), np.float32), r"shape \(10, 3, 1\)"),
    (np.zeros(30, np.float32), r"shape \(30,\)"),
    (np.zeros((5, 3), complex), "real numbers"),
    (np.zeros((5, 3), bool), "real numbers"),
    (np.array([["a", "b", "c"]] * 5), "real numbers"),
    (np.full((5, 3), 1e39), "infinite"),
])
def test_bad_clouds_raise_clear_errors(points, problem):
    with pytest.raises(CloudError, match=problem):
        esf(points, name="tool.ply")


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_points_are_named(cloud, bad):
    cloud[12, 2] = bad
    with pytest.raises(CloudError, match=r"tool\.ply: 1 points have NaN.*point 12"):
        esf(cloud, name="tool.ply")


def test_nearly_degenerate_cloud_raises_instead_of_hanging():
    # 100k points stacked on two spots and one point beside them: a triple makes a triangle
    # only when it holds that one point, about once in 66,000 draws, so stock PCL needs over a
    # billion draws for its 20,000 triples. The seeded ESF gives up with a clear error.
    points = np.vstack([np.zeros((50_000, 3)), np.ones((50_000, 3)), [[1.0, 0.0, 0.0]]])
    points = points.astype(np.float32)
    start = time.perf_counter()
    with pytest.raises(CloudError, match="no valid point triple"):
        esf(points)
    assert time.perf_counter() - start < 30


def test_seed_range_is_checked(cloud):
    assert esf(cloud, seed=2**32 - 1).shape == (640,)
    for seed in (-1, 2**32, 1.5, "1", True):
        with pytest.raises(ValueError, match="seed"):
            esf(cloud, seed=seed)


@pytest.mark.slow
def test_five_million_points(rng):
    points = box_surface(rng, n=5_000_000)
    d = esf(points, seed=1)
    assert d.shape == (640,) and np.isfinite(d).all()
    # The descriptor of a dense box agrees with that of a sparse sample of it.
    assert np.corrcoef(d, esf(points[::500], seed=1))[0, 1] > 0.98
