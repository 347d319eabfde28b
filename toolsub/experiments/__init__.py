"""The paper's three experiments as grids of independent, cached cells.

The drivers in ``experiments/`` (``make exp1 exp2 exp3``) build a grid, run it with
:func:`toolsub.experiments.runner.run_grid` and write ``results/expN/``. The cell functions
live here, in the package, so that any worker process (joblib's, or a Dask cluster's) can
import them.
"""
