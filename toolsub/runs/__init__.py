"""Everything that runs: the paper's experiments, the studies beyond it, and what assembles
the README's and the docs' results from every run. It stands above both
:mod:`toolsub.experiments` and :mod:`toolsub.studies`, which never import it.

    python -m toolsub.runs exp1          # or: make exp1   (exp2, exp3)
    python -m toolsub.runs real-objects  # a study beyond the paper (make real-objects)
    python -m toolsub.runs report        # README results block, docs/reproduction.md
    python -m toolsub.runs figures       # execute the notebooks -> results/figures/

:mod:`~toolsub.runs.studies` is the one list of the studies; :mod:`~toolsub.runs.report` the
README's and docs' results; :mod:`~toolsub.runs.results_page` a results page for any data set;
:mod:`~toolsub.runs.notebooks` executes the notebooks.
"""
