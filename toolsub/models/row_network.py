"""A built network applied to rows of a feature table inside a training step, with a faster
gradient for its first layer's kernel.

>>> embed = row_network(base, slots["features"])                     # rows gathered, then base
>>> embed = row_network(base, slots["features"], slots["features_t"])  # table @ W1 once a step
>>> h = embed(rows, training=True)

The first layer's kernel gradient is ``x^T @ dy`` (``x`` the rows, ``dy`` the gradient at the
layer's output). TensorFlow computes it as a product with a transposed left operand, which its
CPU kernels (the tensorflow-cpu wheel's Eigen) run slowly at the shape networks' widths: one
thread, 640 features and 100 units, 0.42 against 0.25 ms for the 121 rows of a table and, with
the copy of the rows counted, 0.72 against 0.51 ms for the 200 rows of a batch of 100 pairs.
So the gradient is taken from a transposed copy: of the whole table, made once per fit by the
caller (``features_t``), or of the gathered rows, once per step. Each element of either product
is the same sum in the same order, so the numbers are the same bit for bit
(``tests/test_row_network.py`` checks the gradients against Keras' own at these widths, and
the training-loop tests the trained weights). The dual networks use it (``make
bench-first-layer``: the shape network's epochs 1.11x to 1.13x as fast, the material
network's 1.01x). Where the step gathers few rows the copy costs more than it saves
(32 rows: 0.19 against 0.14 ms; at 769 features even 200 rows lose, 0.63 against 0.55 ms), so
the Simple NN, trained on batches of 32 rows, keeps TensorFlow's own gradient.

With ``features_t`` (use it when the table has fewer rows than a step gathers), the product of
the first layer is computed once for every row of the table and its rows gathered: the same
numbers as the layer applied to gathered rows (the layer is linear before its bias and
activation, and dropout still draws a mask per row), for less work.
"""

from __future__ import annotations

from collections.abc import Callable

import tensorflow as tf

from toolsub.models.networks import dense_layers


def row_network(network, features, features_t=None) -> Callable:
    """``apply(rows, training)``: ``network`` applied to ``features[rows]``.

    ``network`` is a stack built by :func:`toolsub.models.networks.build_stack` (a Dense layer
    first); ``features`` a 2-D tensor or variable of the table's rows; ``features_t``, when
    given, its transpose (``tf.transpose(features)``, computed once by the caller): the first
    layer's product is then taken over the whole table and gathered. Call it inside the
    training step's ``GradientTape``.
    """
    first = dense_layers(network)[0]
    rest = network.layers[network.layers.index(first) + 1:]
    if features_t is not None:
        def first_layer(rows):
            return tf.gather(_product(features, first.kernel, features_t), rows) + first.bias
    else:
        # The transposition's order is read from a variable: with a constant order,
        # TensorFlow's graph optimiser folds the transposition back into the product as a
        # transposed operand, the slow kernel this module avoids.
        order = tf.Variable([1, 0], dtype=tf.int32, trainable=False, name="transposition")

        def first_layer(rows):
            x = tf.gather(features, rows)
            return _product(x, first.kernel, lambda: tf.transpose(x, order), first.bias)

    def apply(rows, training):
        h = first_layer(rows)
        for layer in rest:
            h = layer(h, training=training)
        return h

    return apply


def _product(x, kernel, x_t, bias=None):
    """``x @ kernel`` (``+ bias`` when given), its gradient with respect to ``kernel`` computed
    as ``x_t @ dy`` (``x_t`` the transpose of ``x``, or a callable making it); ``x`` gets no
    gradient (a table's rows are data, not weights).

    With ``bias``, the sum is a Dense layer's: TensorFlow's graph optimiser fuses a product and
    the addition of a bias into one operation and sums the bias's gradient with
    ``BiasAddGrad``, so this gradient does too (a plain sum over the rows rounds differently).
    """
    x = tf.convert_to_tensor(x)   # a variable read inside would need custom_gradient's variables
    kernel = tf.convert_to_tensor(kernel)

    if bias is None:
        @tf.custom_gradient
        def product(w):
            def gradient(dy):
                return tf.matmul(x_t() if callable(x_t) else x_t, dy)
            return tf.matmul(x, w), gradient

        return product(kernel)

    @tf.custom_gradient
    def dense(w, b):
        def gradient(dy):
            return (tf.matmul(x_t() if callable(x_t) else x_t, dy),
                    tf.raw_ops.BiasAddGrad(out_backprop=dy))
        return tf.matmul(x, w) + b, gradient

    return dense(kernel, tf.convert_to_tensor(bias))
