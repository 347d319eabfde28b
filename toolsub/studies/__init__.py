"""Studies beyond the paper, each a folder of its own with its own make target; each reads the
paper runs' results where it needs them and writes ``results/<study>/``.

- :mod:`toolsub.studies.real_objects` (``make real-objects``): shape scorers for partial,
  noisy clouds (stable ESF, simulated views, views from above, descriptor blocks, neighbour
  votes), a chemometric material classifier, and the variant for the 30 real objects chosen
  on training-side data only (criterion, selection, decomposition, scans; ``make models``
  ships it).
- :mod:`toolsub.studies.ablation` (``make ablation``): which training factor moves a retrained
  shape or material network.

A study imports the paper and the library, never the other way round, and never another study
(import-linter's contracts in ``pyproject.toml``). It registers its methods in a module of its
own, imported by its driver and by the work functions it hands the paper's cell runners, and
is listed in :mod:`toolsub.runs.studies`; it never edits the paper's drivers.
"""
