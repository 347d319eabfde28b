"""The training loop shared by every learned scorer: Adam on mini-batches, fast.

``model.fit`` spends most of its time per step outside the maths (callbacks, data adapters,
Python dispatch); with 40 small batches per epoch and 4000 epochs that dominates. Here one
compiled TensorFlow function runs a whole epoch: its steps, the validation loss and the copy of
the best weights; batches are index arrays into data that stays in memory as tensors, and a
pair's two examples go through the shared base in one matrix product. The maths is the same as
Keras' ``fit`` with Adam and binary (or categorical) cross-entropy plus the layers' L2
penalties: the same per-example dropout, the same updates, bit for bit
(``tests/test_training_loop.py`` checks this against the loop this one replaced, which called
Keras' optimizer and validated and copied weights outside the compiled function).

Randomness: the caller's numpy generator orders the batches; layer seeds fix initialisation and
dropout. The same seed gives the same weights.
"""

from __future__ import annotations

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

#: Stop early only on an improvement larger than this (validation loss).
MIN_DELTA = 1e-6


class _Adam:
    """Keras 3's Adam (its defaults, no clipping, decay or EMA) as plain TensorFlow ops.

    Why not ``keras.optimizers.Adam``: its ``apply`` goes through tf.distribute wrappers and
    per-variable Python bookkeeping, which every fit pays when it traces its epoch function (the
    networks are new each fit), and it recomputes the bias corrections for every variable at
    every step. Measured on a compiled loop of 40 updates of the shape network's variables, one
    thread: tracing 0.38 s against 0.25 s here, first call 0.19 s against 0.13 s, and 14.6 ms
    against 12.0 ms per call after that. The update below is Keras' ``Adam.update_step`` op for
    op, with the same constants and the same roles (the learning rate is read from a variable,
    as Keras reads it, so that graph optimisations treat it alike): the same numbers, which the
    training-loop test checks bit for bit against Keras. The bias corrections depend on the
    step only, so they are computed once per step.
    """

    # keras.optimizers.Adam's defaults (the test checks that they still are).
    beta_1, beta_2, epsilon = 0.9, 0.999, 1e-7

    def __init__(self, variables: list, learning_rate: float):
        self.variables = variables
        self.learning_rate = tf.Variable(learning_rate, dtype=tf.float32, trainable=False)
        self.iterations = tf.Variable(0, dtype=tf.int64, trainable=False)
        self.momentums = [tf.Variable(tf.zeros(v.shape, v.dtype), trainable=False)
                          for v in variables]
        self.velocities = [tf.Variable(tf.zeros(v.shape, v.dtype), trainable=False)
                           for v in variables]

    def apply(self, grads: list) -> None:
        local_step = self.iterations + 1
        terms = {}
        for grad, var, m, v in zip(grads, self.variables, self.momentums, self.velocities):
            if grad is None:       # Keras skips (and warns about) a variable without gradient
                continue
            if isinstance(var, keras.Variable):
                var = var.value    # the tf.Variable that Keras' TF optimizer assigns into
            dtype = var.dtype
            if dtype not in terms:
                lr = tf.cast(self.learning_rate, dtype)
                step = tf.cast(local_step, dtype)
                beta_1_power = tf.pow(tf.cast(self.beta_1, dtype), step)
                beta_2_power = tf.pow(tf.cast(self.beta_2, dtype), step)
                terms[dtype] = lr * tf.sqrt(1 - beta_2_power) / (1 - beta_1_power)
            alpha = terms[dtype]
            grad = tf.cast(tf.convert_to_tensor(grad), dtype)  # IndexedSlices: dense, as Keras
            # Python floats become constants of the variable's dtype, as in keras.ops.
            m.assign_add(tf.multiply(tf.subtract(grad, m), tf.constant(1 - self.beta_1, dtype)))
            v.assign_add(tf.multiply(tf.subtract(tf.square(grad), v),
                                     tf.constant(1 - self.beta_2, dtype)))
            var.assign_sub(tf.divide(tf.multiply(m, alpha),
                                     tf.add(tf.sqrt(v), tf.constant(self.epsilon, dtype))))
        for var in self.variables:
            if var.constraint is not None:
                var.assign(var.constraint(var))
        self.iterations.assign_add(1)


def train(models: list[keras.Model], batch_loss: Callable, n_items: int, schedule: Schedule,
          rng: np.random.Generator, val_loss: Callable | None = None,
          progress: bool | None = None, before_epoch: Callable[[int], None] | None = None
          ) -> History:
    """Minimise ``batch_loss(indices, training=True)`` over the variables of ``models``.

    ``batch_loss`` maps an int32 tensor of item indices (pairs or examples) to the mean loss of
    that batch, built from TensorFlow ops; ``n_items`` is how many items there are. Each epoch
    visits every item once in a fresh order. With ``val_loss`` (a no-argument callable returning
    the validation loss, built from TensorFlow ops too: it runs inside the compiled epoch) and
    ``schedule.patience``, training stops early and keeps the best weights. A progress bar shows
    on a terminal (``progress=None``) or when asked. ``before_epoch(epoch)`` runs before each
    epoch (a dual network redraws its pairs there).
    """
    start = time.perf_counter()
    variables = [v for m in models for v in m.trainable_variables]
    optimizer = _Adam(variables, schedule.learning_rate)
    batch = min(schedule.batch_size, n_items)
    validating = val_loss is not None and bool(schedule.patience)
    # The best weights are kept in shadow variables, assigned inside the compiled epoch when the
    # validation loss improves (was: a host copy, get_weights and deepcopy, each improvement).
    # ``weights`` is what get_weights/set_weights cover: every weight, seed states excluded.
    weights = [w for m in models for w in m.weights] if validating else []
    shadows = [tf.Variable(tf.zeros(w.shape, w.dtype), trainable=False) for w in weights]

    def regularisation():
        # The layers' L2 penalties, computed from the current weights at each step.
        terms = [tf.reduce_sum(term) for m in models for term in m.losses]
        return tf.add_n(terms) if terms else tf.constant(0.0)

    def step(indices):
        with tf.GradientTape() as tape:
            loss = batch_loss(indices, True)
            objective = loss + regularisation()
        grads = tape.gradient(objective, variables)
        optimizer.apply(grads)
        return loss * tf.cast(tf.shape(indices)[0], tf.float32)

    def save_best():
        for shadow, weight in zip(shadows, weights):
            shadow.assign(weight)
        return tf.constant(True)

    # One compiled function per epoch: the full batches in a loop, a last, smaller batch (as
    # Keras' fit would also make) as one more step, then the validation loss and, when it
    # improves, the copy of the weights. One call and one transfer per epoch instead of up to
    # three calls, eager ops, two transfers and a weight copy; one function to instantiate per
    # fit instead of three. Every value keeps its dtype and its op: the sums are float32 as
    # before, and the early-stopping test is ``current < best - MIN_DELTA`` in float64, as the
    # Python comparison of the floats was (``best - MIN_DELTA`` comes in as ``threshold``).
    # Measured and left as it was (benchmarks/train_loop.py; most of a fit is the steps' matrix
    # products and dropout, which only a change of the numbers would shorten):
    # - XLA (jit_compile=True) was slower: 24 s against 15 s for 200 epochs of the shape
    #   network.
    # - The last batch is traced as a step of its own static size, as before; one step traced
    #   for any batch size (unknown batch dimension) gained nothing measurable, so the graph
    #   keeps the earlier loop's static shapes.
    # - Several epochs per call would save well under 1% (the host work per epoch is a
    #   permutation and one call), and the generator's draws interleave with before_epoch.
    # - The function is traced anew for every fit (0.4 to 0.8 s: the caller's layers, their
    #   gradients and the updates, op by op, once per traced step): ``batch_loss`` and
    #   ``val_loss`` close over the networks, variables and data tensors of their own fit, so a
    #   function traced for one fit cannot serve another unless the callers pass those in.
    n_full, remainder = divmod(n_items, batch)

    @tf.function
    def run_epoch(order, threshold, count):
        batches = tf.reshape(order[:n_full * batch], (n_full, batch))
        total = tf.constant(0.0)
        for b in tf.range(n_full):
            total += step(batches[b])
        if remainder:
            total += step(order[n_full * batch:])
        # ``count`` (n_items) comes in as an argument: a constant divisor would be turned into a
        # multiplication by its reciprocal by TensorFlow's graph optimiser, which rounds
        # differently from the division the earlier loop made.
        train_loss = total / count
        if not validating:
            return tf.cast(train_loss, tf.float64)[None]
        current = val_loss()
        if not isinstance(current, (tf.Tensor, tf.Variable)):
            # A value computed outside TensorFlow would be frozen into the graph at tracing.
            raise TypeError(f"val_loss must return a TensorFlow tensor, not "
                            f"{type(current).__name__}")
        improved = tf.cast(current, tf.float64) < threshold
        improved = tf.cond(improved, save_best, lambda: tf.constant(False))
        return tf.stack([tf.cast(train_loss, tf.float64), tf.cast(current, tf.float64),
                         tf.cast(improved, tf.float64)])

    show = sys.stderr.isatty() if progress is None else progress
    bar = progress_bar(schedule.epochs, show=show, unit="epoch", desc="training")
    count = tf.constant(n_items, tf.float32)
    history = History()
    best = np.inf
    saved = False
    waited = 0
    for epoch in range(schedule.epochs):
        if before_epoch is not None:
            before_epoch(epoch)
        order = tf.constant(rng.permutation(n_items).astype(np.int32))
        # One transfer per epoch; the float32 losses are exact in float64.
        out = run_epoch(order, tf.constant(best - MIN_DELTA, tf.float64), count).numpy()
        history.train_loss.append(float(out[0]))
        if validating:
            current = float(out[1])
            history.val_loss.append(current)
            if out[2]:       # current < best - MIN_DELTA; the weights were saved in the graph
                best, waited, history.best_epoch, saved = current, 0, epoch, True
            else:
                waited += 1
                if waited >= schedule.patience:
                    break
        else:
            history.best_epoch = epoch
        bar.update(1)
    bar.close()
    if saved:
        for weight, shadow in zip(weights, shadows):
            weight.assign(shadow)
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
