"""The paper's three experiments as grids of independent, cached cells.

    python -m toolsub.experiments exp1          # or: make exp1   (exp2, exp3)
    python -m toolsub.experiments real-objects  # a study beyond the paper (toolsub.studies)
    python -m toolsub.experiments report        # README results block, docs/reproduction.md
    python -m toolsub.experiments figures       # execute the notebooks -> results/figures/

Layout: :mod:`~toolsub.experiments.methods` (the registry: every method and score source),
:mod:`~toolsub.experiments.shape_features` (what a shape method trains and scores on, one
object per method), :mod:`~toolsub.experiments.settings` (what a run is asked to do),
:mod:`~toolsub.experiments.runner` (cells, cache, workers),
:mod:`~toolsub.experiments.fingerprint` (which code made a result); per experiment a module of
cell functions (``shape_cells``, ``material_cells``; experiment 3's sets in ``exp3_sets``) and
a thin driver (``exp1``, ``exp2``, ``exp3``) that builds the grid, runs it and writes
``results/<experiment>/``; ``summary`` and ``report`` turn results files into tables. The
cell functions live in the package so that any worker process (joblib's, or a Dask
cluster's) can import them. The studies beyond the paper (:mod:`toolsub.studies`) run the same
cell functions on methods of their own and read the paper runs' results.
"""
