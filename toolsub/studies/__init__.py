"""Studies beyond the paper, each a folder of its own with its own make target; each reads the
paper runs' results where it needs them and writes ``results/<study>/``.

- :mod:`toolsub.studies.real_objects` (``make real-objects``): shape scorers for partial,
  noisy clouds (stable ESF, simulated views, views from above, descriptor blocks, neighbour
  votes), a chemometric material classifier, and the variant for the 30 real objects chosen
  on training-side data only (criterion, selection, decomposition, scans; ``make models``
  ships it).
- :mod:`toolsub.studies.ablation` (``make ablation``): which training factor moves a retrained
  shape or material network.

A study registers its methods in a module the registry imports
(:data:`toolsub.experiments.methods.STUDY_MODULES`) and runs the paper's cell functions on
them; it never edits the paper's drivers.
"""
