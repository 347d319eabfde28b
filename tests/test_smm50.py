import collections
import pickle

import numpy as np
import pytest

from toolsub.errors import DataFormatError
from toolsub.io.scio import ScioReadings
from toolsub.io.smm50 import paper_material_recipe, read_smm50_folder, read_smm50_pickle

WAVELENGTHS = np.arange(740.0, 1071.0)


def smm50_like(rng, objects_per_material=2, readings=60):
    """A made-up SMM50 in its release structure: [X, y, objects, wavelengths]."""
    X, y, names = [], [], []
    for material in ("plastic", "fabric", "paper", "wood", "metal"):
        for k in range(objects_per_material):
            for _ in range(readings):
                X.append(rng.uniform(0, 1, 331))
                y.append(material)
                names.append(f"{material}_{k}")
    return [np.array(X), y, names, WAVELENGTHS]


def test_reads_the_pickle_and_builds_the_paper_recipe(tmp_path, rng):
    path = tmp_path / "smm50_train.pkl"
    path.write_bytes(pickle.dumps(smm50_like(rng), protocol=2))
    smm = read_smm50_pickle(path)
    assert smm.spectra.shape == (600, 331) and smm.materials[0] == "plastic"
    everyday = ScioReadings(objects=["cup"] * 12 + ["mug"] * 5, materials=["foam"] * 12 +
                            ["ceramic"] * 5, spectra=rng.uniform(0, 1, (17, 331)),
                            wavelengths=WAVELENGTHS)
    recipe = paper_material_recipe(smm, everyday)
    counts = collections.Counter(recipe.materials)
    assert "fabric" not in counts and "ceramic" not in counts
    assert counts == {"plastic": 100, "paper": 100, "wood": 100, "metal": 100, "foam": 12}
    assert max(collections.Counter(recipe.objects).values()) == 50
    assert read_smm50_folder(tmp_path).spectra.shape == (600, 331)
    assert read_smm50_folder(tmp_path / "none") is None


def test_refuses_code_and_malformed_structures(tmp_path, rng):
    class Evil:
        def __reduce__(self):
            import os
            return (os.system, ("true",))

    (tmp_path / "evil.pkl").write_bytes(pickle.dumps([Evil()], protocol=2))
    with pytest.raises(DataFormatError, match="evil.pkl.*refused"):
        read_smm50_pickle(tmp_path / "evil.pkl")
    X, y, names, wl = smm50_like(rng, 1, 3)
    for bad, problem in [([X, y, names], r"\[X, y, objects, wavelengths\]"),
                         ([X[:, :300], y, names, wl[:300]], "300 bands"),
                         ([X, y[:-1], names, wl], "labels")]:
        (tmp_path / "bad.pkl").write_bytes(pickle.dumps(bad, protocol=2))
        with pytest.raises(DataFormatError, match=problem):
            read_smm50_pickle(tmp_path / "bad.pkl")


@pytest.mark.data
def test_without_smm50_the_fallback_is_loud():
    from toolsub import datasets

    with pytest.warns(datasets.MaterialDataWarning, match="SMM50"):
        training = datasets.material_training_set()
    assert training.source == "released-readings"
    assert set(training.readings.materials) == {"foam", "plastic", "wood", "metal", "paper"}
    assert len(training.readings) == 298
