"""The training loop (toolsub.models.training.train) gives, bit for bit, what the loop it replaced
gave: the same trained weights, the same History, the same draws from the caller's generator.

``reference_train`` below is that earlier loop, kept verbatim as the reference: Keras' Adam,
one compiled function for the full batches, another for the last batch, the validation loss and
the copy of the best weights (get_weights, deepcopy) on the host. benchmarks/train_loop.py
times the two.
"""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import pytest

from toolsub.models import SHAPE_DUAL, SHAPE_SIMPLE, DualScorer, Schedule, SimpleScorer
from toolsub.models.base import History

# It trains networks (and imports TensorFlow): the slow tier.
pytestmark = pytest.mark.slow


def reference_train(models, batch_loss, n_items, schedule, rng, val_loss=None, progress=None,
                    before_epoch=None) -> History:
    """The training loop before it was made faster (the reference for bit-identity)."""
    import time

    import tensorflow as tf

    from toolsub.models.networks import keras

    start = time.perf_counter()
    variables = [v for m in models for v in m.trainable_variables]
    optimizer = keras.optimizers.Adam(learning_rate=schedule.learning_rate)
    optimizer.build(variables)
    batch = min(schedule.batch_size, n_items)

    def regularisation():
        terms = [tf.reduce_sum(term) for m in models for term in m.losses]
        return tf.add_n(terms) if terms else tf.constant(0.0)

    def step(indices):
        with tf.GradientTape() as tape:
            loss = batch_loss(indices, True)
            objective = loss + regularisation()
        grads = tape.gradient(objective, variables)
        optimizer.apply(grads, variables)
        return loss * tf.cast(tf.shape(indices)[0], tf.float32)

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
    if best_weights is not None:
        for model, weights in zip(models, best_weights):
            model.set_weights(weights)
    history.seconds = time.perf_counter() - start
    return history


def reference_with_data(models, losses, data, n_items, schedule, rng, *, key=None,
                        progress=None, before_epoch=None) -> History:
    """``reference_train`` called as the scorers call ``training.train``: the arrays of ``data``
    become tensors of their own fit (variables where ``before_epoch`` redraws them), never a
    compiled program shared with another fit."""
    import tensorflow as tf

    slots = {name: tf.Variable(value, trainable=False) if before_epoch else tf.constant(value)
             for name, value in data.items()}
    batch_loss, val_loss = losses(models, slots)

    def redraw(epoch):
        for name, value in (before_epoch(epoch) or {}).items():
            slots[name].assign(value)

    return reference_train(models, batch_loss, n_items, schedule, rng, val_loss, progress,
                           redraw if before_epoch else None)


def recording(loop, log: dict):
    """``loop`` that also records the trained models' weights and the generator's state after
    training (the callers draw from it afterwards)."""
    def run(models, losses, data, n_items, schedule, rng, **kwargs):
        history = loop(models, losses, data, n_items, schedule, rng, **kwargs)
        log["weights"] = [w for m in models for w in m.get_weights()]
        log["rng"] = rng.bit_generator.state
        log["history"] = history
        return history
    return run


def fit_with(monkeypatch, loop, make_scorer, fit_args) -> dict:
    """What ``make_scorer().fit(*fit_args)`` trained with the training loop ``loop``."""
    from toolsub.models import training

    log: dict = {}
    with monkeypatch.context() as patch:
        patch.setattr(training, "train", recording(loop, log))
        make_scorer().fit(*fit_args[:2], **fit_args[2])
    return log


def assert_identical(new: dict, old: dict) -> None:
    assert new["history"].train_loss == old["history"].train_loss
    assert new["history"].val_loss == old["history"].val_loss
    assert new["history"].best_epoch == old["history"].best_epoch
    assert new["rng"] == old["rng"]
    assert len(new["weights"]) == len(old["weights"])
    for a, b in zip(new["weights"], old["weights"]):
        assert a.dtype == b.dtype and a.shape == b.shape
        assert a.tobytes() == b.tobytes()


# Small problems: 40 objects of 2 rows and 12 features; a schedule that stops early and one
# that does not validate; batches of 32 leave a last, smaller batch (200 pairs, ~60 rows).
STOPPING = Schedule(epochs=60, batch_size=32, learning_rate=3e-2, validation_fraction=0.25,
                    patience=4)
PLAIN = Schedule(epochs=4, batch_size=32, learning_rate=1e-2)
#: PLAIN's layout (no validation, batches of 32) at another learning rate: one program for both.
FASTER = replace(PLAIN, learning_rate=1e-1)
SCHEDULES = {"fast": STOPPING, "paper": PLAIN, "faster": FASTER}
DUAL = replace(SHAPE_DUAL, hidden=(16, 8), pairs_per_epoch=200, schedules=SCHEDULES,
               dropout=0.2, l2_base=1e-3)
SIMPLE = replace(SHAPE_SIMPLE, hidden=(16, 8), schedules=SCHEDULES, dropout=0.2)


@pytest.fixture(scope="module")
def toy():
    rng = np.random.default_rng(5)
    n_objects, per_object = 40, 2
    centres = rng.normal(scale=2.0, size=(5, 12))
    kinds = rng.integers(0, 5, n_objects)
    X = np.repeat(centres[kinds], per_object, axis=0) + rng.normal(size=(n_objects * per_object,
                                                                           12))
    kinds = np.repeat(kinds, per_object)
    groups = np.repeat([f"object_{i}" for i in range(n_objects)], per_object)
    return X, kinds, groups


# Early stopping (the dual network with a last, smaller batch of pairs, and the simple one),
# and a dual network that redraws its pairs before each epoch (before_epoch draws from the
# generator between the loop's permutations) without validation.
CASES = {
    "dual": lambda: DualScorer(DUAL, schedule="fast", random_state=1),
    "simple": lambda: SimpleScorer(SIMPLE, schedule="fast", random_state=4),
    "dual-redraw-no-validation": lambda: DualScorer(replace(DUAL, redraw_pairs=True),
                                                    schedule="paper", random_state=2),
}


@pytest.mark.parametrize("case", list(CASES))
def test_training_is_bit_identical_to_the_reference_loop(monkeypatch, toy, case):
    from toolsub.models import training

    X, kinds, groups = toy
    fit_args = (X, (kinds <= 1).astype(int), {"groups": groups})
    training.forget_programs()     # a program of its own (reuse: the test below)
    new = fit_with(monkeypatch, training.train, CASES[case], fit_args)
    old = fit_with(monkeypatch, reference_with_data, CASES[case], fit_args)
    assert_identical(new, old)
    history, schedule = new["history"], SCHEDULES["paper" if "no-validation" in case else "fast"]
    if schedule.patience:
        # The cases exercise early stopping and the restore of earlier, better weights.
        assert len(history.train_loss) < schedule.epochs
        assert history.best_epoch < len(history.train_loss) - 1
        assert len(history.val_loss) == len(history.train_loss)
    else:
        assert len(history.train_loss) == schedule.epochs and history.val_loss == []


def test_adam_matches_keras_adam_bit_for_bit():
    import tensorflow as tf

    from toolsub.models import training
    from toolsub.models.networks import keras

    keras_adam = keras.optimizers.Adam(learning_rate=1e-3)
    assert (keras_adam.beta_1, keras_adam.beta_2, keras_adam.epsilon, keras_adam.amsgrad) == \
        (training._Adam.beta_1, training._Adam.beta_2, training._Adam.epsilon, False)
    rng = np.random.default_rng(0)
    start = [rng.normal(size=(7, 3)).astype(np.float32), rng.normal(size=(3,)).astype(np.float32)]
    ours = [keras.Variable(w) for w in start]
    theirs = [keras.Variable(w) for w in start]
    adam = training._Adam(ours, 1e-3)
    keras_adam.build(theirs)
    for _ in range(5):
        grads = [tf.constant(rng.normal(size=w.shape).astype(np.float32)) for w in start]
        adam.apply(grads)
        keras_adam.apply(grads, theirs)
    for a, b in zip(ours, theirs):
        assert a.numpy().tobytes() == b.numpy().tobytes()


def test_a_reused_program_trains_what_a_program_of_its_own_trains(toy):
    """Fits of one layout share a compiled epoch; a fit gives the same bytes whether it
    compiled its own or came after fits of other seeds and other numbers of rows."""
    from toolsub.models import training

    X, kinds, groups = toy
    y = (kinds <= 1).astype(int)

    def trained(scorer) -> dict:
        arrays, meta = scorer._arrays()
        history = {k: v for k, v in meta["history"].items() if k != "seconds"}
        return {"arrays": {k: np.asarray(v).tobytes() for k, v in arrays.items()},
                "history": history}

    alone = {}
    for case, make in CASES.items():
        training.forget_programs()
        alone[case] = trained(make().fit(X, y, groups=groups))
    training.forget_programs()
    # Other seeds and fewer rows first (70 of 80: still a batch's worth of pair rows, so the
    # same layout), so that the cases below reuse programs that other fits left behind.
    DualScorer(DUAL, schedule="fast", random_state=7).fit(X[10:], y[10:], groups=groups[10:])
    SimpleScorer(SIMPLE, schedule="fast", random_state=9).fit(X[10:], y[10:],
                                                              groups=groups[10:])
    assert training.kept_programs() == 2
    for case, make in CASES.items():
        assert trained(make().fit(X, y, groups=groups)) == alone[case], case
    # The dual and simple layouts were reused; the paper schedule (no validation) is a third.
    assert training.kept_programs() == 3
    # The same layout at another learning rate reuses that third program, and its optimiser
    # starts afresh at the new rate.
    faster = DualScorer(replace(DUAL, redraw_pairs=True), schedule="faster", random_state=2)
    reused = trained(faster.fit(X, y, groups=groups))
    assert training.kept_programs() == 3
    training.forget_programs()
    faster = DualScorer(replace(DUAL, redraw_pairs=True), schedule="faster", random_state=2)
    assert trained(faster.fit(X, y, groups=groups)) == reused
    assert reused != alone["dual-redraw-no-validation"]
