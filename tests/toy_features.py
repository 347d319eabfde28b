"""A method of one's own with features of its own, as a user would write it: one module, named
in ``TOOLSUB_METHODS``, that the registry imports in every process (the experiments' workers
included). Used by test_experiments.py.

The features: toolsub's extent-ratio block (PCA extents and a width profile of the normalised
cloud), computed from each object's cloud in ``inputs`` and by the same step when a saved
model scores a raw cloud.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from toolsub import datasets
from toolsub.experiments.methods import Method, register
from toolsub.experiments.shape_features import ShapeFeatures, feature_kind


@feature_kind
@dataclass(frozen=True)
class ToyExtents(ShapeFeatures):
    kind: ClassVar[str] = "toy-extents"

    def scoring_step(self, quick: bool = False):
        from toolsub.features.descriptors import DescriptorStep

        return DescriptorStep(parts=("extent",), seed=0, draws=1)

    def _rows(self, objects):
        from toolsub.io.ply import read_points

        clouds = [read_points(datasets.cloud_path(name)) for name in objects]
        return self.scoring_step()(clouds)

    def inputs(self, train, test, params, seed):
        return (self._rows(train.objects), np.asarray(train.labels), np.asarray(train.objects),
                self._rows(test.objects))


def _neighbours(config, schedule, seed, action=None, k=3):
    from toolsub.models import NeighbourScorer

    return NeighbourScorer(k=k)


TOY = register(Method("toy-extents", "Neighbour vote on extents (toy)", "tab:olive", ("shape",),
                      ("exp1",), seeded=False, paper=False, factory=_neighbours,
                      params={"k": 3}, features=ToyExtents(), saves_model=True),
               replace=True)
