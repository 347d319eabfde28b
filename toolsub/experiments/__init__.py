"""The paper's three experiments (and the ablation) as grids of independent, cached cells.

    python -m toolsub.experiments exp1          # or: make exp1   (exp2, exp3, exp1-ablation)
    python -m toolsub.experiments report        # README results block, docs/reproduction.md
    python -m toolsub.experiments figures       # execute the notebooks -> results/figures/

Layout: :mod:`~toolsub.experiments.methods` (the registry: every method and score source),
:mod:`~toolsub.experiments.settings` (what a run is asked to do), :mod:`~toolsub.experiments.
runner` (cells, cache, workers), :mod:`~toolsub.experiments.fingerprint` (which code made a
result); per experiment a module of cell functions (``shape``, ``material``, ``combined``,
``ablation``) and a driver (``exp1``, ``exp2``, ``exp3``, ``exp1_ablation``) that builds the
grid, runs it and writes ``results/<experiment>/``; ``summary`` and ``report`` turn results
files into tables. The cell functions live in the package so that any worker process
(joblib's, or a Dask cluster's) can import them.
"""
