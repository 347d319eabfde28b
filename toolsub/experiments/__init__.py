"""The paper's three experiments as grids of independent, cached cells (``make exp1 exp2
exp3``, which run ``python -m toolsub.runs exp1`` and the others: :mod:`toolsub.runs`).

Layout: :mod:`~toolsub.experiments.methods` (the registry: every method and score source),
:mod:`~toolsub.experiments.shape_features` (what a shape method trains and scores on, one
object per method), :mod:`~toolsub.experiments.settings` (what a run is asked to do),
:mod:`~toolsub.experiments.runner` (the engine: cells, cache, workers),
:mod:`~toolsub.experiments.record` (what a run records), :mod:`~toolsub.experiments.fingerprint`
(which code made a result); per experiment a module of cell functions (``shape_cells``,
``material_cells``; experiment 3's sets in ``exp3_sets``) and a thin driver (``exp1``,
``exp2``, ``exp3``) that builds the grid, runs it and writes ``results/<experiment>/``;
``summary`` turns results files into tables and ``figures`` draws the paper's figures. The cell
functions live in the package so that any worker process (joblib's, or a Dask cluster's) can
import them. Nothing here imports a study: the studies beyond the paper
(:mod:`toolsub.studies`) import these modules, run the same cell functions on methods of their
own and read the paper runs' results.
"""
