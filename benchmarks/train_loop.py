"""Seconds per fit of the learned scorers: the training loop before and after it was made faster.

    OMP_NUM_THREADS=1 TF_NUM_INTEROP_THREADS=1 TF_NUM_INTRAOP_THREADS=1 \\
        python benchmarks/train_loop.py            # shape dual, shape simple, material dual
    python benchmarks/train_loop.py --seeds 0 --actions cut --kinds shape-dual
    python benchmarks/train_loop.py --write                  # also rewrite docs/benchmarks.md

Each fit trains a scorer as the experiments do (schedule "fast": early stopping on a validation
split by object) on the authors' shape training table of an action, or, for the material
network, on the material readings that are here (the experiment-2 pool, grouped by object),
once with the earlier loop (``reference_train`` in tests/test_training_loop.py, Keras' Adam,
validation and weight copies outside the compiled function) and once with
``toolsub.models.training.train``, alternating which goes first. A fit is timed whole
(``scorer.fit``: building the networks, tracing, training, validation), in this one process,
after one untimed warm-up fit, with Keras' session cleared after each fit as the experiment
workers do. "identical" means the same trained weights (bytes), train and validation losses,
best epoch and state of the random generator afterwards. Run it with one thread per operation
(the variables above), as the experiments run their cells.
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

KINDS = ("shape-dual", "shape-simple", "material-dual")


def shape_data(action: str):
    from toolsub import datasets

    table = datasets.shape_train(action)
    return table.features, table.labels, table.objects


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


def scorer_for(kind: str, seed: int):
    from toolsub.models import MATERIAL_DUAL, SHAPE_DUAL, SHAPE_SIMPLE, DualScorer, SimpleScorer

    if kind == "shape-dual":
        return DualScorer(SHAPE_DUAL, schedule="fast", random_state=seed)
    if kind == "shape-simple":
        return SimpleScorer(SHAPE_SIMPLE, schedule="fast", random_state=seed)
    return DualScorer(MATERIAL_DUAL, schedule="fast", random_state=seed)


def timed_fit(loop, kind: str, seed: int, data) -> tuple[float, float, dict]:
    """Seconds (wall clock, and this process's CPU time) of one ``fit`` with the training loop
    ``loop``, and what it trained."""
    from test_training_loop import recording

    from toolsub.models import training
    from toolsub.models.networks import keras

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
        keras.backend.clear_session()
    return seconds, cpu, log


def identical(a: dict, b: dict) -> bool:
    ha, hb = a["history"], b["history"]
    return (ha.train_loss == hb.train_loss and ha.val_loss == hb.val_loss
            and ha.best_epoch == hb.best_epoch and a["rng"] == b["rng"]
            and len(a["weights"]) == len(b["weights"])
            and all(x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()
                    for x, y in zip(a["weights"], b["weights"])))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--kinds", nargs="+", default=list(KINDS), choices=KINDS)
    parser.add_argument("--actions", nargs="+", default=["cut", "scoop"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--write", action="store_true",
                        help="rewrite the train-loop block of docs/benchmarks.md")
    args = parser.parse_args()

    from test_training_loop import reference_train

    from toolsub.models import training

    loops = {"old": reference_train, "new": training.train}
    data = {(kind, action): (material_data if kind.startswith("material") else shape_data)(action)
            for kind in args.kinds for action in args.actions}
    timed_fit(training.train, args.kinds[0], 99, data[args.kinds[0], args.actions[0]])  # warm-up

    rows = []
    for kind in args.kinds:
        for action in args.actions:
            for i, seed in enumerate(args.seeds):
                order = ("old", "new") if i % 2 == 0 else ("new", "old")
                got = {name: timed_fit(loops[name], kind, seed, data[kind, action])
                       for name in order}
                same = identical(got["new"][2], got["old"][2])
                epochs = len(got["new"][2]["history"].train_loss)
                rows.append((kind, action, seed, got["old"], got["new"], epochs, same))
                print(f"{kind} {action} seed {seed}: old {got['old'][0]:.2f} s "
                      f"(CPU {got['old'][1]:.2f} s), new {got['new'][0]:.2f} s "
                      f"(CPU {got['new'][1]:.2f} s), {epochs} epochs, identical: {same}",
                      flush=True)

    threads = os.environ.get("TF_NUM_INTRAOP_THREADS", "unset")
    report = Report("train-loop")
    report.line(f"Seconds per `fit` (schedule \"fast\", early stopping), earlier training loop "
                f"(old) against `toolsub.models.training.train` (new), one process, "
                f"TF_NUM_INTRAOP_THREADS={threads}, {os.cpu_count()} cores; actions "
                f"{', '.join(args.actions)}, seeds {', '.join(map(str, args.seeds))}; mean per "
                f"fit, wall clock and (in brackets) the process's CPU time, which other jobs "
                f"on the machine disturb less. Identical: the same weights (bytes), losses, "
                f"best epoch and generator state, for every fit.")
    report.line()
    report.line("| network | fits | epochs (mean) | old s/fit | new s/fit | speed-up | "
                "identical |")
    report.line("|---|---:|---:|---:|---:|---:|---|")
    for kind in args.kinds:
        mine = [r for r in rows if r[0] == kind]
        old = [statistics.mean(r[3][i] for r in mine) for i in (0, 1)]
        new = [statistics.mean(r[4][i] for r in mine) for i in (0, 1)]
        epochs = statistics.mean(r[5] for r in mine)
        same = "yes" if all(r[6] for r in mine) else \
            f"no ({sum(not r[6] for r in mine)} of {len(mine)} differ)"
        report.line(f"| {kind} | {len(mine)} | {epochs:.0f} | {old[0]:.2f} ({old[1]:.2f}) | "
                    f"{new[0]:.2f} ({new[1]:.2f}) | {old[0] / new[0]:.2f}x "
                    f"({old[1] / new[1]:.2f}x) | {same} |")
    if args.write:
        report.write()


if __name__ == "__main__":
    main()
