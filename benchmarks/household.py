"""What the household study's objects cost, one core: meshes made, labelled, seen and described.

    python benchmarks/household.py            # 20 objects a family; writes docs/benchmarks.md
    python benchmarks/household.py --per-family 5

Each stage is timed alone on the same objects, in this process (one core), as the study runs
them: making the meshes (:func:`toolsub.studies.household.generate.make_object`), their stable
poses on a table (found once; the tests and the views rest on them), the six tests of function
(:func:`~toolsub.studies.household.labels.label_object`), one view through a rig
(:func:`~toolsub.studies.household.rig.view`; the rig's numbers are those the study reads
from the real scans, rounded) and the view's features (the study's ``view_row``). Objects a
minute are per stage; the last row is the whole of an object with one view.
"""

from __future__ import annotations

import argparse
import time

from readme_block import Report
from toolsub.studies.household.containment import resting_poses
from toolsub.studies.household.families import FAMILIES
from toolsub.studies.household.generate import make_object
from toolsub.studies.household.labels import label_object
from toolsub.studies.household.rig import Rig, view
from toolsub.studies.household.run import view_row

RIG = Rig(up=(0.018, -0.068, -0.998), centre=(0.0, -0.18, 1.15), pixel=0.0019, noise=0.0007)


def timed(function, items) -> tuple[list, float]:
    start = time.perf_counter()
    out = [function(item) for item in items]
    return out, time.perf_counter() - start


def main(argv=None) -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--per-family", type=int, default=20)
    args = parser.parse_args(argv)
    tasks = [(family, k) for k in range(args.per_family) for family in FAMILIES]
    meshes, made = timed(lambda t: make_object(*t, seed=0).mesh, tasks)
    poses, posed = timed(resting_poses, meshes)
    _, labelled = timed(lambda k: label_object(meshes[k], poses[k]), range(len(meshes)))
    views, seen = timed(lambda k: view(meshes[k], RIG, seed=0, poses=poses[k]),
                        range(len(meshes)))
    _, described = timed(lambda v: view_row(v, RIG.up), views)
    report = Report("household")
    report.line(f"The household study's stages on {len(tasks)} objects ({args.per_family} of "
                f"each of the {len(FAMILIES)} families), one core, each stage timed alone:")
    report.line()
    report.line("| stage | seconds | objects a minute |")
    report.line("|---|---:|---:|")
    for stage, seconds in (("mesh made", made), ("stable poses", posed),
                           ("six tests of function", labelled),
                           ("one view through the rig", seen), ("the view's features", described),
                           ("all of it, one view", made + posed + labelled + seen + described)):
        report.line(f"| {stage} | {seconds:.1f} | {60 * len(tasks) / seconds:,.0f} |")
    report.write()


if __name__ == "__main__":
    main()
