"""The training loop shared by every learned scorer: Adam on mini-batches, fast.

``model.fit`` spends most of its time per step outside the maths (callbacks, data adapters,
Python dispatch); with 40 small batches per epoch and 4000 epochs that dominates. Here one
compiled TensorFlow function runs a whole epoch of steps, batches are index arrays into data
that stays in memory as tensors, and a pair's two examples go through the shared base in one
matrix product. The maths is the same as Keras' ``fit`` with Adam and binary (or categorical)
cross-entropy plus the layers' L2 penalties: the same per-example dropout, the same updates.

Randomness: the caller's numpy generator orders the batches; layer seeds fix initialisation and
dropout. The same seed gives the same weights.
"""

from __future__ import annotations

import copy
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from toolsub.models.base import History
from toolsub.models.scaler import Standardiser, fit_standardiser
from toolsub.models.config import Schedule
from toolsub.models.networks import keras
from toolsub.progress import progress_bar

import tensorflow as tf  # noqa: E402  (after networks: it sets the Keras backend)


def train(models: list[keras.Model], batch_loss: Callable, n_items: int, schedule: Schedule,
          rng: np.random.Generator, val_loss: Callable | None = None,
          progress: bool | None = None, before_epoch: Callable[[int], None] | None = None
          ) -> History:
    """Minimise ``batch_loss(indices, training=True)`` over the variables of ``models``.

    ``batch_loss`` maps an int32 tensor of item indices (pairs or examples) to the mean loss of
    that batch, built from TensorFlow ops; ``n_items`` is how many items there are. Each epoch
    visits every item once in a fresh order. With ``val_loss`` (a no-argument callable returning
    the validation loss) and ``schedule.patience``, training stops early and keeps the best
    weights. A progress bar shows on a terminal (``progress=None``) or when asked.
    ``before_epoch(epoch)`` runs before each epoch (a dual network redraws its pairs there).
    """
    start = time.perf_counter()
    variables = [v for m in models for v in m.trainable_variables]
    optimizer = keras.optimizers.Adam(learning_rate=schedule.learning_rate)
    optimizer.build(variables)
    batch = min(schedule.batch_size, n_items)

    def regularisation():
        # The layers' L2 penalties, computed from the current weights at each step.
        terms = [tf.reduce_sum(term) for m in models for term in m.losses]
        return tf.add_n(terms) if terms else tf.constant(0.0)

    def step(indices):
        with tf.GradientTape() as tape:
            loss = batch_loss(indices, True)
            objective = loss + regularisation()
        grads = tape.gradient(objective, variables)
        optimizer.apply(grads, variables)
        return loss * tf.cast(tf.shape(indices)[0], tf.float32)

    # Full batches run inside one compiled loop; a last, smaller batch, as Keras' fit would
    # also make, runs as one more compiled step. (XLA, jit_compile=True, was measured slower
    # here: 24 s against 15 s for 200 epochs of the shape network.)
    n_full, remainder = divmod(n_items, batch)

    @tf.function
    def run_full_batches(batches):
        total = tf.constant(0.0)
        for b in tf.range(n_full):
            total += step(batches[b])
        return total

    run_last_batch = tf.function(step)

    def run_epoch(order):
        total = run_full_batches(tf.constant(order[:n_full * batch].reshape(n_full, batch)))
        if remainder:
            total += run_last_batch(tf.constant(order[n_full * batch:]))
        return total / n_items

    show = sys.stderr.isatty() if progress is None else progress
    bar = progress_bar(schedule.epochs, show=show, unit="epoch", desc="training")
    history = History()
    best = np.inf
    best_weights = None
    waited = 0
    for epoch in range(schedule.epochs):
        if before_epoch is not None:
            before_epoch(epoch)
        history.train_loss.append(float(run_epoch(rng.permutation(n_items).astype(np.int32))))
        if val_loss is not None and schedule.patience:
            current = float(val_loss())
            history.val_loss.append(current)
            if current < best - 1e-6:
                best, waited, history.best_epoch = current, 0, epoch
                best_weights = [copy.deepcopy(m.get_weights()) for m in models]
            else:
                waited += 1
                if waited >= schedule.patience:
                    break
        else:
            history.best_epoch = epoch
        bar.update(1)
    bar.close()
    if best_weights is not None:
        for model, weights in zip(models, best_weights):
            model.set_weights(weights)
    history.seconds = time.perf_counter() - start
    return history


@dataclass(frozen=True)
class FitSetup:
    """What every fit starts from: the schedule, the random streams, the split by object, the
    scaler and the standardised features as a tensor."""

    schedule: Schedule
    rng: np.random.Generator      # pairs, splits, batch order
    seed: int                     # layer initialisation and dropout
    train_rows: np.ndarray
    val_rows: np.ndarray
    scaler: Standardiser
    features: tf.Tensor


def prepare_fit(X: np.ndarray, schedule: Schedule, random_state: int, groups,
                stratify: np.ndarray) -> FitSetup:
    """Seed the run from ``random_state``, split the rows by object (``groups``; default: each
    row its own object) when the schedule validates, and standardise ``X``."""
    rng = np.random.default_rng(random_state)
    seed = int(rng.integers(0, 2**31 - 1000))
    n_rows = len(X)
    groups = np.arange(n_rows) if groups is None else np.asarray(groups)
    if schedule.validation_fraction > 0:
        train_rows, val_rows = object_split(groups, schedule.validation_fraction, rng,
                                            labels=stratify)
    else:
        train_rows, val_rows = np.arange(n_rows), np.array([], dtype=int)
    scaler = fit_standardiser(X)
    features = tf.constant(scaler.transform(X).astype(np.float32))
    return FitSetup(schedule, rng, seed, train_rows, val_rows, scaler, features)


def binary_cross_entropy(y, p):
    """Mean binary cross-entropy of probabilities ``p``, clipped as Keras clips them."""
    eps = keras.backend.epsilon()
    p = tf.clip_by_value(p, eps, 1.0 - eps)
    return -tf.reduce_mean(y * tf.math.log(p) + (1.0 - y) * tf.math.log(1.0 - p))


def categorical_cross_entropy(labels, probabilities):
    eps = keras.backend.epsilon()
    p = tf.clip_by_value(probabilities, eps, 1.0 - eps)
    picked = tf.gather(p, labels, axis=1, batch_dims=1)
    return -tf.reduce_mean(tf.math.log(picked))


def object_split(groups: np.ndarray, fraction: float, rng: np.random.Generator,
                 labels: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Indices of a train/validation split by object: all rows of one group fall on one side.

    With ``labels``, the validation objects are drawn within each label so that both sides keep
    both classes where possible.
    """
    groups = np.asarray(groups)
    unique = np.unique(groups)
    if labels is None:
        chosen = rng.permutation(unique)[:max(1, int(round(fraction * len(unique))))]
    else:
        chosen = []
        labels = np.asarray(labels)
        for label in np.unique(labels):
            members = np.unique(groups[labels == label])
            count = int(round(fraction * len(members)))
            if 0 < count < len(members):
                chosen.extend(rng.permutation(members)[:count])
        chosen = np.array(chosen)
    val = np.isin(groups, chosen)
    return np.flatnonzero(~val), np.flatnonzero(val)
