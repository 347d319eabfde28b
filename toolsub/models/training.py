"""The training loop shared by every learned scorer: Adam on mini-batches, fast.

``model.fit`` spends most of its time per step outside the maths (callbacks, data adapters,
Python dispatch); with 40 small batches per epoch and 4000 epochs that dominates. Here one
compiled TensorFlow function runs a whole epoch: its steps, the validation loss and the copy of
the best weights, and fits of one network layout share it (:class:`EpochProgram`); batches are
index arrays into data that stays in memory as the program's variables, and a pair's two
examples go through the shared base in one matrix product. The maths is the same as
Keras' ``fit`` with Adam and binary (or categorical) cross-entropy plus the layers' L2
penalties: the same per-example dropout, the same updates, bit for bit
(``tests/test_training_loop.py`` checks this against the loop this one replaced, which called
Keras' optimizer and validated and copied weights outside the compiled function).

Randomness: the caller's numpy generator orders the batches; layer seeds fix initialisation and
dropout. The same seed gives the same weights.
"""

from __future__ import annotations

import sys
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Hashable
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
    per-variable Python bookkeeping, which is paid whenever an epoch function is traced, and it
    recomputes the bias corrections for every variable at every step: slower to trace and to
    call (``make bench-train-loop`` times the earlier loop, which used it, against this one).
    The update below is Keras' ``Adam.update_step`` op for op, with the same constants and the
    same roles (the learning rate is read from a variable, as Keras reads it, so that graph
    optimisations treat it alike): the same numbers, which the training-loop test checks bit
    for bit against Keras. The bias corrections depend on the step only, so they are computed
    once per step.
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

    def reset(self, learning_rate: float) -> None:
        """Back to the state of a new optimiser with ``learning_rate`` (a new fit)."""
        self.learning_rate.assign(learning_rate)
        self.iterations.assign(0)
        for slot in (*self.momentums, *self.velocities):
            slot.assign(tf.zeros(slot.shape, slot.dtype))


def train(models: list[keras.Model], losses: Callable, data: dict, n_items: int,
          schedule: Schedule, rng: np.random.Generator, *, key: Hashable | None = None,
          progress: bool | None = None,
          before_epoch: Callable[[int], dict | None] | None = None) -> History:
    """Minimise a batch loss over the variables of ``models``, Adam on mini-batches.

    ``data`` names the arrays the losses read (features, labels, pairs, ...), and
    ``losses(models, slots)`` builds the losses from TensorFlow ops, where ``slots`` holds each
    array of ``data`` under its name as a variable: it returns ``(batch_loss, val_loss)``.
    ``batch_loss(indices, training)`` maps an int32 tensor of item indices (pairs or examples)
    to the mean loss of that batch; ``n_items`` is how many items there are. ``val_loss`` (a
    no-argument callable returning the validation loss, or None) runs inside the compiled epoch.

    Each epoch visits every item once in a fresh order. With ``val_loss`` and
    ``schedule.patience``, training stops early and keeps the best weights. A progress bar shows
    on a terminal (``progress=None``) or when asked. ``before_epoch(epoch)`` runs before each
    epoch and may return new values for some of ``data``'s arrays (a dual network redraws its
    pairs there).

    ``key``: fits of the same key in one process (and thread) share one compiled epoch (see
    :class:`EpochProgram`); the caller promises that its ``losses`` build the same graph for
    equal keys: the same networks' layout, the same loss, the same arrays by name, dtype and
    number of dimensions (their sizes may differ: the caller's key holds the widths the
    networks are built for). Without a key every fit compiles its own.
    """
    data = {name: tf.convert_to_tensor(value) for name, value in data.items()}
    batch = min(schedule.batch_size, n_items)
    full_key = None if key is None else (key, batch, schedule.patience > 0, tuple(
        (name, value.dtype.name, value.shape.rank) for name, value in data.items()))
    program = _PROGRAMS.get(full_key) if full_key is not None else None
    if program is None:
        program = EpochProgram(models, losses, data, batch, bool(schedule.patience))
        if full_key is not None:
            _PROGRAMS.put(full_key, program)
    else:
        program.load(models, data)
    history = program.run(n_items, schedule, rng, progress, before_epoch)
    program.store(models)
    return history


class EpochProgram:
    """One compiled TensorFlow function that runs a whole epoch of a fit, reusable by the next
    fits of the same layout in this process.

    Tracing the epoch (the layers, their gradients and the updates, op by op) cost 1.0 to
    1.5 s a fit here (cProfile of the shape networks' fits), before its graph is instantiated:
    as much as a Simple NN's whole training on the study's views, and a worker runs hundreds
    of fits of a few layouts. So the program keeps the networks it was traced with, their
    optimiser state, shadows of the best weights and a variable for each array the losses read
    (every dimension open, so that a fit with more or fewer rows or pairs fits in, a table's
    transpose too). A later fit copies its freshly built networks' weights and
    dropout seed states in (:meth:`load`), and the trained weights back out (:meth:`store`):
    its networks start and draw as they would have in a program of their own (their seed
    states are not copied back: nothing reads them after a fit), and the same seed gives the
    same weights bit for bit, whichever fits ran before (``tests/test_training_loop.py``).

    Inside, one call runs an epoch's full batches in a loop, a last, smaller batch (as Keras'
    ``fit`` would also make) as one more step, then the validation loss and, when it improves,
    the copy of the weights: one call and one transfer per epoch. Every value keeps its dtype
    and its op: the sums are float32 and the early-stopping test is
    ``current < best - MIN_DELTA`` in float64 (``best - MIN_DELTA`` comes in as ``threshold``).
    Measured and left as it was (benchmarks/train_loop.py; most of a fit is the steps' matrix
    products and dropout, which only a change of the numbers would shorten):

    - XLA (jit_compile=True) was slower: 24 s against 15 s for 200 epochs of the shape
      network.
    - Several epochs per call would save well under 1% (the host work per epoch is a
      permutation and one call), and the generator's draws interleave with before_epoch.
    """

    def __init__(self, models: list, losses: Callable, data: dict, batch: int,
                 validate: bool):
        self.models = models
        # Every dimension of every array is left open: fits differ in rows and pairs, and a
        # transposed table has its rows last.
        self.slots = {name: tf.Variable(value, trainable=False, name=f"slot_{name}",
                                        shape=tf.TensorShape([None] * value.shape.rank))
                      for name, value in data.items()}
        batch_loss, val_loss = losses(models, self.slots)
        self.validating = val_loss is not None and validate
        self.variables = [v for m in models for v in m.trainable_variables]
        self.optimizer = _Adam(self.variables, 0.0)
        # ``weights`` is what get_weights/set_weights cover: every weight, seed states excluded.
        self.weights = [w for m in models for w in m.weights]
        self.seed_states = _seed_states(models)
        # The best weights are kept in shadow variables, assigned inside the compiled epoch
        # when the validation loss improves: no copy to the host.
        self.shadows = [tf.Variable(tf.zeros(w.shape, w.dtype), trainable=False)
                        for w in self.weights] if self.validating else []
        self.run_epoch = self._compile(batch_loss, val_loss, batch)

    def _compile(self, batch_loss, val_loss, batch: int):
        variables, optimizer, models = self.variables, self.optimizer, self.models
        weights, shadows, validating = self.weights, self.shadows, self.validating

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

        # The order's length is open (a Simple NN's items are its training rows, which differ
        # from fit to fit); the full batches keep their static size, the last batch is one
        # step traced for any size.
        @tf.function(input_signature=[tf.TensorSpec([None], tf.int32),
                                      tf.TensorSpec([], tf.float64),
                                      tf.TensorSpec([], tf.float32)])
        def run_epoch(order, threshold, count):
            n_full = tf.shape(order)[0] // batch
            batches = tf.reshape(order[:n_full * batch], (n_full, batch))
            total = tf.constant(0.0)
            for b in tf.range(n_full):
                total += step(batches[b])
            rest = order[n_full * batch:]
            total += tf.cond(tf.shape(rest)[0] > 0, lambda: step(rest),
                             lambda: tf.constant(0.0))
            # ``count`` (n_items) comes in as an argument: a constant divisor would be turned
            # into a multiplication by its reciprocal by TensorFlow's graph optimiser, which
            # rounds differently from the division of the reference loop that
            # tests/test_training_loop.py checks this one against.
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

        return run_epoch

    def load(self, models: list, data: dict) -> None:
        """Start a fit of ``models`` (built as for a program of their own) on ``data``."""
        theirs = [w for m in models for w in m.weights]
        if len(theirs) != len(self.weights) or any(
                a.shape != b.shape for a, b in zip(theirs, self.weights)):
            raise ValueError("the networks do not match the compiled program's")
        for mine, weight in zip(self.weights, theirs):
            mine.assign(weight.value)
        for mine, state in zip(self.seed_states, _seed_states(models), strict=True):
            mine.assign(state.value)
        for name, value in data.items():
            self.slots[name].assign(value)

    def store(self, models: list) -> None:
        """The trained weights into ``models`` (nothing to do for the program's own)."""
        if models is self.models:
            return
        for weight, mine in zip((w for m in models for w in m.weights), self.weights):
            weight.assign(mine.value)

    def run(self, n_items: int, schedule: Schedule, rng: np.random.Generator,
            progress: bool | None, before_epoch) -> History:
        start = time.perf_counter()
        self.optimizer.reset(schedule.learning_rate)
        show = sys.stderr.isatty() if progress is None else progress
        bar = progress_bar(schedule.epochs, show=show, unit="epoch", desc="training")
        count = tf.constant(n_items, tf.float32)
        history = History()
        best = np.inf
        saved = False
        waited = 0
        for epoch in range(schedule.epochs):
            if before_epoch is not None:
                for name, value in (before_epoch(epoch) or {}).items():
                    self.slots[name].assign(value)
            order = tf.constant(rng.permutation(n_items).astype(np.int32))
            # One transfer per epoch; the float32 losses are exact in float64.
            out = self.run_epoch(order, tf.constant(best - MIN_DELTA, tf.float64),
                                 count).numpy()
            history.train_loss.append(float(out[0]))
            if self.validating:
                current = float(out[1])
                history.val_loss.append(current)
                if out[2]:   # current < best - MIN_DELTA; the weights were saved in the graph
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
            for weight, shadow in zip(self.weights, self.shadows):
                weight.assign(shadow)
        history.seconds = time.perf_counter() - start
        return history


def _seed_states(models: list) -> list:
    """The state variables of the dropout layers' seed generators, in layer order."""
    return [layer.seed_generator.state for m in models for layer in m.layers
            if isinstance(getattr(layer, "seed_generator", None), keras.random.SeedGenerator)]


class _ProgramCache:
    """The compiled epochs of this thread, most recently used last (a worker process trains a
    few layouts: the shape and material networks, a Simple NN per feature width)."""

    def __init__(self, size: int):
        self.size = size
        self.local = threading.local()

    def _programs(self) -> OrderedDict:
        if not hasattr(self.local, "programs"):
            self.local.programs = OrderedDict()
        return self.local.programs

    def get(self, key) -> EpochProgram | None:
        programs = self._programs()
        if key in programs:
            programs.move_to_end(key)
        return programs.get(key)

    def put(self, key, program: EpochProgram) -> None:
        programs = self._programs()
        programs[key] = program
        while len(programs) > self.size:
            programs.popitem(last=False)

    def clear(self) -> None:
        self._programs().clear()

    def __len__(self) -> int:
        return len(self._programs())


#: Compiled epochs kept per thread.
PROGRAMS_KEPT = 8
_PROGRAMS = _ProgramCache(PROGRAMS_KEPT)


def forget_programs() -> None:
    """Drop this thread's compiled epochs (the next fit of every layout compiles anew)."""
    _PROGRAMS.clear()


def kept_programs() -> int:
    """How many compiled epochs this thread keeps (one per layout trained, at most
    :data:`PROGRAMS_KEPT`)."""
    return len(_PROGRAMS)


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
