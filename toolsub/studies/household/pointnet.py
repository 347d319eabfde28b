"""A small point-cloud network (PointNet-style, in Keras) for the household study: one network
for the six actions, trained on the generated views' points, gravity and metres kept.

>>> inputs = view_points(points, up, seed=3)              # (POINTS, 3) float32
>>> network = PointNetScorer(ACTIONS, seed=0).fit(X, Y)   # X (n, POINTS, 3); Y (n, 6) in {0, 1}
>>> network.score(X_new)                                   # (m, 6) suitability per action

After Qi et al. (CVPR 2017) without the transform networks: the rig's up is known, so each
cloud is put in its gravity frame (:func:`toolsub.features.cues.gravity_frame`: its footprint's
principal axes on the table, its height above its lowest point, metres) and the only pose left
free is a turn about up, which training draws at random for every example and epoch. A shared
per-point network (1x1 convolutions 3 -> 32 -> 64 -> 128, ReLU), a max over the points (the
order of points cannot matter), a dense layer of 64 and a sigmoid per action; binary
cross-entropy summed over the actions, Adam. Seeded: one seed sets the subsample, the initial
weights, the batches and the turns; TensorFlow runs on one thread
(:mod:`toolsub.models.networks`' setting), so the same seed gives the same network.
"""

from __future__ import annotations

import numpy as np

#: Points a cloud is given to the network as (a seeded subsample, or drawn with replacement
#: from a smaller cloud).
POINTS = 256
WIDTHS = (32, 64, 128)
HIDDEN = 64
EPOCHS = 40
BATCH = 32
LEARNING_RATE = 1e-3


def view_points(points: np.ndarray, up, seed: int = 0) -> np.ndarray:
    """``points`` (metres, any frame) in their gravity frame along ``up``, as :data:`POINTS`
    points."""
    from toolsub.features.cues import gravity_frame

    frame = gravity_frame(np.asarray(points, dtype=np.float64), up)
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(frame), POINTS, replace=len(frame) < POINTS)
    return frame[np.sort(pick)].astype(np.float32)


def _turned(X: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Each cloud turned about up (its third axis) by its own random angle."""
    angle = rng.uniform(0, 2 * np.pi, len(X))
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    x, y = X[:, :, 0], X[:, :, 1]
    return np.stack([c * x - s * y, s * x + c * y, X[:, :, 2]], axis=2).astype(np.float32)


class PointNetScorer:
    """The network of the module text for ``actions``; :meth:`fit` then :meth:`score`."""

    def __init__(self, actions, seed: int = 0, epochs: int = EPOCHS):
        self.actions, self.seed, self.epochs = tuple(actions), int(seed), int(epochs)

    def _network(self):
        import toolsub.models.networks  # noqa: F401  (TensorFlow's one-thread setting first)
        import keras

        keras.utils.set_random_seed(self.seed)
        inputs = keras.Input((POINTS, 3))
        x = inputs
        for width in WIDTHS:
            x = keras.layers.Conv1D(width, 1, activation="relu")(x)
        x = keras.layers.GlobalMaxPooling1D()(x)
        x = keras.layers.Dense(HIDDEN, activation="relu")(x)
        outputs = keras.layers.Dense(len(self.actions), activation="sigmoid")(x)
        network = keras.Model(inputs, outputs)
        network.compile(optimizer=keras.optimizers.Adam(LEARNING_RATE),
                        loss="binary_crossentropy")
        return network

    def fit(self, X: np.ndarray, Y: np.ndarray) -> PointNetScorer:
        X, Y = np.asarray(X, np.float32), np.asarray(Y, np.float32)
        if X.ndim != 3 or X.shape[1:] != (POINTS, 3) or Y.shape != (len(X), len(self.actions)):
            raise ValueError(f"a point network takes (n, {POINTS}, 3) clouds and (n, "
                             f"{len(self.actions)}) labels, not {X.shape} and {Y.shape}")
        self.network_ = self._network()
        rng = np.random.default_rng([self.seed, 3])
        for _ in range(self.epochs):
            order = rng.permutation(len(X))
            self.network_.fit(_turned(X[order], rng), Y[order], batch_size=BATCH, epochs=1,
                              shuffle=False, verbose=0)
        return self

    def score(self, X: np.ndarray) -> np.ndarray:
        """``(n, actions)`` suitability, each cloud scored as it is given."""
        X = np.asarray(X, np.float32)
        # Called, not predict(): predict compiles a function for every new network.
        return np.concatenate([np.asarray(self.network_(X[i:i + 256], training=False),
                                          dtype=np.float64)
                               for i in range(0, len(X), 256)]) if len(X) else \
            np.zeros((0, len(self.actions)))
