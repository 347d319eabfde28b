"""Seconds per fit of the learned scorers: the training loop before and after it was made faster.

    python benchmarks/train_loop.py            # shape dual, shape simple, material dual
    python benchmarks/train_loop.py --seeds 0 --actions cut --kinds shape-dual
    python benchmarks/train_loop.py --write                  # also rewrite docs/benchmarks.md
    python benchmarks/train_loop.py --compare first-layer --write

Each fit trains a scorer as the experiments do (schedule "fast": early stopping on a validation
split by object) on the authors' shape training table of an action, or, for the material
network, on the material readings that are here (the experiment-2 pool, grouped by object);
``shape-dual-pooled`` trains the shape dual on the action's table with the other actions'
tables as further unsuitable rows, a table of more rows than a step gathers (as the study's
tables of views are), so that the first layer takes its plain path rather than the shared
product. Two variants take turns, each in a process of its own per network and action that
goes through the seeds' fits as an experiment worker goes through its cells.

``--compare loop`` (the default, block ``train-loop``):

- **old**: the earlier loop (``reference_train`` in tests/test_training_loop.py: Keras' Adam,
  validation and weight copies outside the compiled functions), which traces its functions
  anew for every fit, with Keras' session cleared after each fit as the workers then did;
- **new**: ``toolsub.models.training.train``, whose compiled epoch is kept for the next fit
  of the same layout (``EpochProgram``), with the workers' ``release_tensorflow`` after each
  fit.

``--compare first-layer`` (block ``first-layer``): both with ``training.train``;

- **earlier**: the first layer as it was: Keras' network applied to the gathered rows, or the
  table's product gathered, with TensorFlow's own gradients (the formulations that
  tests/test_row_network.py keeps as references);
- **new**: ``toolsub.models.row_network``, whose kernel gradient multiplies a transposed copy.

A fit is timed whole (``scorer.fit``: building the networks, tracing where it traces,
training, validation), after one untimed warm-up fit of another seed of the same network (a
worker trains dozens of fits of each layout, so the times are those of its later fits).
"identical" means the same trained weights (bytes), train and validation losses, best epoch
and state of the random generator afterwards. Each process runs one thread per operation, as the experiments run their
cells (the networks module sets it).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from readme_block import Report  # noqa: E402

KINDS = ("shape-dual", "shape-simple", "material-dual", "shape-dual-pooled")
#: The Simple NN keeps TensorFlow's own gradient (its batches of 32 rows are too few for the
#: copy to pay: toolsub.models.row_network), so the first-layer comparison leaves it out.
DEFAULT_KINDS = {"loop": KINDS[:3],
                 "first-layer": ("shape-dual", "material-dual", "shape-dual-pooled")}
#: Each comparison: its two variants (before, after), its block, and what the block says.
COMPARISONS = {
    "loop": (("old", "new"), "train-loop",
             "the earlier training loop (old: traced anew every fit, Keras' session cleared "
             "after it) against `toolsub.models.training.train` (new: one compiled epoch per "
             "layout, kept between fits)"),
    "first-layer": (("earlier", "new"), "first-layer",
                    "the first layer as it was (earlier: Keras' network on the gathered rows, "
                    "or the table's product gathered, with TensorFlow's own gradients) against "
                    "`toolsub.models.row_network` (new: the kernel's gradient from a "
                    "transposed copy), both in `toolsub.models.training.train`; "
                    "shape-dual-pooled: the action's table with the other actions' tables as "
                    "further unsuitable rows, more rows than a step gathers"),
}


def shape_data(action: str):
    from toolsub import datasets

    table = datasets.shape_train(action)
    return table.features, table.labels, table.objects


def pooled_shape_data(action: str):
    """The action's training table, the other actions' training tables as unsuitable rows."""
    from toolsub import datasets
    from toolsub.actions import ACTIONS

    tables = [datasets.shape_train(a) for a in [action, *(a for a in ACTIONS if a != action)]]
    labels = [tables[0].labels, *(np.zeros(len(t.labels), int) for t in tables[1:])]
    objects = [np.char.add(f"{i}:", np.asarray(t.objects, str)) for i, t in enumerate(tables)]
    return (np.vstack([t.features for t in tables]), np.concatenate(labels),
            np.concatenate(objects))



def material_data(action: str):
    """The material readings that are here, first derivative, suitability for ``action``."""
    from toolsub import datasets
    from toolsub.actions import default_table
    from toolsub.features.spectra import first_derivative

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", datasets.MaterialDataWarning)
        readings = datasets.material_training_set().readings
    X = first_derivative(readings.spectra, readings.wavelengths)
    y = np.isin(readings.materials, list(default_table().suits[action])).astype(int)
    return X, y, np.asarray(readings.objects)


DATA = {"shape-dual": shape_data, "shape-simple": shape_data, "material-dual": material_data,
        "shape-dual-pooled": pooled_shape_data}


def scorer_for(kind: str, seed: int):
    from toolsub.models import MATERIAL_DUAL, SHAPE_DUAL, SHAPE_SIMPLE, DualScorer, SimpleScorer

    if kind in ("shape-dual", "shape-dual-pooled"):
        return DualScorer(SHAPE_DUAL, schedule="fast", random_state=seed)
    if kind == "shape-simple":
        return SimpleScorer(SHAPE_SIMPLE, schedule="fast", random_state=seed)
    return DualScorer(MATERIAL_DUAL, schedule="fast", random_state=seed)


def timed_fit(loop, release, kind: str, seed: int, data) -> tuple[float, float, dict]:
    """Seconds (wall clock, and this process's CPU time) of one ``fit`` with the training loop
    ``loop``, then ``release()``, and what it trained."""
    from test_training_loop import recording

    from toolsub.models import training

    log: dict = {}
    original = training.train
    training.train = recording(loop, log)
    try:
        X, y, groups = data
        start, cpu = time.perf_counter(), time.process_time()
        scorer_for(kind, seed).fit(X, y, groups=groups)
        seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
    finally:
        training.train = original
        release()
    return seconds, cpu, log


def fingerprint(log: dict) -> str:
    """What a fit trained, as one digest: weights (bytes), losses, best epoch, generator."""
    import hashlib
    import json

    h = hashlib.sha256()
    history = log["history"]
    h.update(json.dumps([history.train_loss, history.val_loss, history.best_epoch,
                         log["rng"]], default=str).encode())
    for w in log["weights"]:
        h.update(f"{w.dtype}{w.shape}".encode())
        h.update(w.tobytes())
    return h.hexdigest()


def earlier_row_network(network, features, features_t=None):
    """The first layer as it was before ``toolsub.models.row_network``."""
    from test_row_network import gathered_product, keras_on_gathered_rows

    return (keras_on_gathered_rows if features_t is None else gathered_product)(network,
                                                                               features)


def run_loop(name: str, fits: list[tuple[str, str, int]]) -> list[dict]:
    """Every fit of ``fits`` with the variant ``name`` in this process, timed."""
    from test_training_loop import reference_with_data

    from toolsub.experiments.common import release_tensorflow
    from toolsub.models import row_network, training
    from toolsub.models.networks import keras

    if name == "old":
        loop, release = reference_with_data, keras.backend.clear_session
    else:
        loop, release = training.train, release_tensorflow
    if name == "earlier":   # the scorers import row_network when they fit
        row_network.row_network = earlier_row_network
    data = {}
    out = []
    for i, (kind, action, seed) in enumerate(fits):
        if (kind, action) not in data:
            data[kind, action] = DATA[kind](action)
        if i == 0:
            timed_fit(loop, release, kind, 99, data[kind, action])   # warm-up
        seconds, cpu, log = timed_fit(loop, release, kind, seed, data[kind, action])
        out.append({"kind": kind, "action": action, "seed": seed, "seconds": seconds,
                    "cpu": cpu, "epochs": len(log["history"].train_loss),
                    "fingerprint": fingerprint(log)})
        print(f"{name}: {kind} {action} seed {seed}: {seconds:.2f} s (CPU {cpu:.2f} s), "
              f"{out[-1]['epochs']} epochs", file=sys.stderr, flush=True)
    return out


def interleaved_epochs(kinds, action: str, rounds: int = 16, epochs: int = 4) -> dict:
    """Milliseconds per epoch of the two first-layer formulations, measured in one process so
    that the machine's drift falls on both alike: for each network, one fit of seed 0 with
    each formulation leaves its compiled epoch behind; the two then run ``epochs`` epochs in
    turn, ``rounds`` times, the first of each turn alternating. The median of each."""
    import tensorflow as tf

    from toolsub.models import row_network, training

    new = row_network.row_network
    out = {}
    for kind in kinds:
        programs = {}
        for name, formulation in (("earlier", earlier_row_network), ("new", new)):
            row_network.row_network = formulation
            training.forget_programs()
            X, y, groups = DATA[kind](action)
            scorer_for(kind, 0).fit(X, y, groups=groups)
            # The program the fit compiled (a benchmark may look inside the cache).
            programs[name] = next(iter(training._PROGRAMS._programs().values()))
        row_network.row_network = new
        slots = programs["new"].slots
        n_items = int(tf.shape(slots["pairs" if "pairs" in slots else "train_rows"])[0])
        rng = np.random.default_rng(0)
        times = {name: [] for name in programs}
        for r in range(rounds):
            for name in (("earlier", "new") if r % 2 == 0 else ("new", "earlier")):
                order = tf.constant(rng.permutation(n_items).astype(np.int32))
                start = time.perf_counter()
                for _ in range(epochs):
                    programs[name].run_epoch(order, tf.constant(-np.inf, tf.float64),
                                             tf.constant(float(n_items))).numpy()
                times[name].append((time.perf_counter() - start) / epochs * 1000)
        out[kind] = {name: statistics.median(t) for name, t in times.items()}
        print(f"{kind} {action}: {out[kind]['earlier']:.1f} against {out[kind]['new']:.1f} "
              f"ms an epoch", file=sys.stderr, flush=True)
    return out


def main() -> None:
    import json
    import subprocess
    import tempfile

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--compare", choices=list(COMPARISONS), default="loop")
    parser.add_argument("--kinds", nargs="+", choices=KINDS,
                        help="default: every network the comparison covers")
    parser.add_argument("--actions", nargs="+", default=["cut", "scoop"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--write", action="store_true",
                        help="rewrite the comparison's block of docs/benchmarks.md")
    parser.add_argument("--loop", choices=("old", "new", "earlier"), help=argparse.SUPPRESS)
    parser.add_argument("--out", help=argparse.SUPPRESS)
    args = parser.parse_args()
    args.kinds = args.kinds or list(DEFAULT_KINDS[args.compare])
    (before, after), block, what = COMPARISONS[args.compare]
    fits = [(kind, action, seed) for kind in args.kinds for action in args.actions
            for seed in args.seeds]
    if args.loop:          # one process's part: run the fits, write what they gave
        Path(args.out).write_text(json.dumps(run_loop(args.loop, fits)))
        return

    # The machine's speed drifts by tens of per cent over minutes: the two loops take turns,
    # a process each per network and action, the first of each pair alternating.
    got = {before: [], after: []}
    groups = [(kind, action) for kind in args.kinds for action in args.actions]
    with tempfile.TemporaryDirectory() as folder:
        for i, (kind, action) in enumerate(groups):
            for name in (before, after) if i % 2 == 0 else (after, before):
                out = Path(folder) / f"{name}.json"
                subprocess.run([sys.executable, __file__, "--loop", name, "--out", str(out),
                                "--kinds", kind, "--actions", action,
                                "--seeds", *map(str, args.seeds)], check=True)
                got[name] += json.loads(out.read_text())

    report = Report(block)
    report.line(f"Seconds per `fit` (schedule \"fast\", early stopping), {what}, the variants "
                f"taking turns in processes of their own (one per "
                f"network and action, after an untimed warm-up fit of that network, so that "
                f"the times are those of a worker's later fits), one thread per operation, "
                f"{os.cpu_count()} cores; actions {', '.join(args.actions)}, seeds "
                f"{', '.join(map(str, args.seeds))}; mean per "
                f"fit, wall clock and (in brackets) the process's CPU time. Identical: the "
                f"same weights (bytes), losses, best epoch and generator state, fit by fit.")
    report.line()
    report.line(f"| network | fits | epochs (mean) | {before} s/fit | {after} s/fit | speed-up | "
                "identical |")
    report.line("|---|---:|---:|---:|---:|---:|---|")
    for kind in args.kinds:
        old = [r for r in got[before] if r["kind"] == kind]
        new = [r for r in got[after] if r["kind"] == kind]
        same = [a["fingerprint"] == b["fingerprint"] for a, b in zip(old, new)]
        wall = [statistics.mean(r["seconds"] for r in rows) for rows in (old, new)]
        cpu = [statistics.mean(r["cpu"] for r in rows) for rows in (old, new)]
        epochs = statistics.mean(r["epochs"] for r in new)
        verdict = "yes" if all(same) else f"no ({same.count(False)} of {len(same)} differ)"
        report.line(f"| {kind} | {len(new)} | {epochs:.0f} | {wall[0]:.2f} ({cpu[0]:.2f}) | "
                    f"{wall[1]:.2f} ({cpu[1]:.2f}) | {wall[0] / wall[1]:.2f}x "
                    f"({cpu[0] / cpu[1]:.2f}x) | {verdict} |")
    if args.compare == "first-layer":
        # Whole fits, each in its process, drift with the machine by more than the change:
        # epochs of the two compiled programs, in turn in one process, tell it apart.
        action = args.actions[0]
        per_epoch = interleaved_epochs(args.kinds, action)
        report.line()
        report.line(f"Milliseconds per epoch (action {action}; a fit of seed 0 with each "
                    f"formulation leaves its compiled epoch behind, and the two then run four "
                    f"epochs in turn, 16 times, in one process: the median):")
        report.line()
        report.line("| network | earlier ms/epoch | new ms/epoch | speed-up |")
        report.line("|---|---:|---:|---:|")
        for kind, times in per_epoch.items():
            report.line(f"| {kind} | {times['earlier']:.1f} | {times['new']:.1f} | "
                        f"{times['earlier'] / times['new']:.2f}x |")
    if args.write:
        report.write()


if __name__ == "__main__":
    main()
