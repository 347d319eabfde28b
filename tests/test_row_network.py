"""The first layer's faster gradient (``toolsub.models.row_network``) changes no number: at the
paper's shape widths, with dropout on, its outputs and gradients are bit for bit those of the
formulations it replaced (Keras' network applied to gathered rows; the table's product
gathered, for small tables), and the shared product agrees with the plain path."""

import numpy as np
import pytest

pytestmark = pytest.mark.slow

WIDTHS = (100, 100, 25)     # the paper's shape network on 640 ESF features


def network(seed: int = 3):
    from toolsub.models import networks

    # Built anew for each formulation: the same weights and the same dropout seed states.
    return networks.build_stack(640, WIDTHS, "tanh", 0.5, seed, "base")


def outputs_and_gradients(embed_of, n_rows: int, n_gathered: int):
    """What one training step's loss gives through ``embed_of(base, features)``."""
    import tensorflow as tf

    rng = np.random.default_rng(n_rows)
    features = tf.Variable(rng.normal(size=(n_rows, 640)).astype(np.float32), trainable=False)
    rows = tf.constant(rng.integers(0, n_rows, n_gathered).astype(np.int32))
    base = network()
    embed = embed_of(base, features)

    @tf.function
    def step():
        with tf.GradientTape() as tape:
            h = embed(rows, True)
            loss = tf.reduce_mean(tf.square(h - 0.1))
        return h, tape.gradient(loss, base.trainable_variables)

    h, grads = step()
    return [h.numpy(), *(g.numpy() for g in grads)]


def keras_on_gathered_rows(base, features):
    import tensorflow as tf

    return lambda rows, training: base(tf.gather(features, rows), training=training)


def gathered_product(base, features):
    """The earlier shortcut: ``features @ W1`` for the table, rows gathered, TensorFlow's own
    gradient."""
    import tensorflow as tf

    from toolsub.models.networks import dense_layers

    first = dense_layers(base)[0]
    rest = base.layers[base.layers.index(first) + 1:]

    def embed(rows, training):
        h = tf.gather(tf.matmul(features, first.kernel), rows) + first.bias
        for layer in rest:
            h = layer(h, training=training)
        return h
    return embed


def row_network_plain(base, features):
    from toolsub.models.row_network import row_network

    return row_network(base, features)


def row_network_shared(base, features):
    import tensorflow as tf

    from toolsub.models.row_network import row_network

    return row_network(base, features, tf.transpose(features))


def assert_same_bits(new, old):
    assert len(new) == len(old)
    for a, b in zip(new, old):
        assert a.dtype == b.dtype and a.shape == b.shape
        assert a.tobytes() == b.tobytes()


@pytest.mark.parametrize("n_gathered", [200, 136])     # a full batch of pairs, a last batch
def test_gathered_rows_give_keras_numbers_bit_for_bit(n_gathered):
    assert_same_bits(outputs_and_gradients(row_network_plain, 355, n_gathered),
                     outputs_and_gradients(keras_on_gathered_rows, 355, n_gathered))


def test_the_shared_product_gives_the_earlier_shortcuts_numbers_bit_for_bit():
    assert_same_bits(outputs_and_gradients(row_network_shared, 121, 200),
                     outputs_and_gradients(gathered_product, 121, 200))


def test_the_shared_product_agrees_with_the_plain_path():
    """Another order of sums, so close rather than equal (on a table larger than two batches,
    where the plain path is the one used)."""
    shared = outputs_and_gradients(row_network_shared, 250, 200)
    plain = outputs_and_gradients(row_network_plain, 250, 200)
    for a, b in zip(shared, plain):
        np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-6)
