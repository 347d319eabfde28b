"""How much a shape score depends on the ESF seed, and what averaging K draws buys
(``make bench-stability``).

On the 30 real-object clouds (single views), for K = 1, 2, 4, 8, 16 draws and six base seeds,
the released shape networks score every object; the table gives, per K, the spread of a score
across base seeds (SD per object, averaged; and the worst object), the lowest correlation of
one seed's scores with another's over the 30 objects, how often the top-ranked object of a
ten-object set changes with the seed, and the ESF time per cloud. The docs/benchmarks.md block
``esf-stability`` is rewritten with the table.
"""

from __future__ import annotations

import itertools
import time

import numpy as np

from readme_block import Report
from toolsub import datasets, published
from toolsub.actions import ACTIONS
from toolsub.experiments import combined
from toolsub.features.esf import esf
from toolsub.features.steps import EsfStep, Features
from toolsub.io.ply import read_points

DRAWS = (1, 2, 4, 8, 16)
BASE_SEEDS = range(6)


def main() -> None:
    real = datasets.real_objects()
    clouds = [read_points(p) for p in real.cloud_paths]
    # One single-draw ESF per (base seed, draw): EsfStep(seed, K) is the mean of the first K.
    single = {}
    start = time.perf_counter()
    for seed in BASE_SEEDS:
        for k, draw_seed in enumerate(EsfStep(seed, max(DRAWS)).draw_seeds()):
            single[seed, k] = np.array([esf(c, seed=draw_seed) for c in clouds])
    per_draw = (time.perf_counter() - start) / (len(single) * len(clouds))
    networks = {a: published.load("shape", a) for a in ACTIONS}
    sets = combined.sets_from_frame(combined.committed_sets())
    position = {n: i for i, n in enumerate(real.names)}

    report = Report("esf-stability")
    report.line("| draws K | ESF ms per cloud | score SD across seeds (mean) | worst object SD "
                "| scoop: lowest seed-to-seed correlation | other actions: lowest correlation "
                "| sets whose top object changes with the seed |")
    report.line("|---:|---:|---:|---:|---:|---:|---:|")
    for draws in DRAWS:
        features = {s: np.mean([single[s, k] for k in range(draws)], axis=0) for s in BASE_SEEDS}
        scores = {a: np.array([net.score(Features("esf", features[s])) for s in BASE_SEEDS])
                  for a, net in networks.items()}                    # (seeds, objects)
        sd = np.concatenate([s.std(axis=0, ddof=1) for s in scores.values()])
        correlations = {a: min(np.corrcoef(s[i], s[j])[0, 1]
                               for i, j in itertools.combinations(range(len(s)), 2))
                        for a, s in scores.items()}
        changed = 0
        for s in sets:
            rows = [position[m] for m in s.members]
            tops = {int(np.argmax(scores[s.action][seed, rows])) for seed in
                    range(len(BASE_SEEDS))}
            changed += len(tops) > 1
        report.line(f"| {draws} | {draws * per_draw * 1000:.0f} | {sd.mean():.4f} | "
                    f"{sd.max():.3f} | {correlations['scoop']:.3f} | "
                    f"{min(v for a, v in correlations.items() if a != 'scoop'):.3f} | "
                    f"{changed} of {len(sets)} |")
    report.line()
    report.line(f"Released shape networks on the 30 real-object clouds, {len(BASE_SEEDS)} base "
                f"seeds per K (draw k of seed s uses seed s + 7919 k), the {len(sets)} sets "
                f"of experiment 3's draw 0; one core.")
    report.write()


if __name__ == "__main__":
    main()
