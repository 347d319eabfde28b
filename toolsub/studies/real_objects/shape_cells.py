"""The study's shape cells: experiment 1's cell function, run where the study's methods are
registered (a worker process imports this module to run a cell, and with it the methods)."""

from __future__ import annotations

from toolsub.experiments import shape_cells
from toolsub.studies.real_objects import methods  # noqa: F401  (registers the study's methods)


def work(cell):
    """One shape cell of the study (:func:`toolsub.experiments.shape_cells.work`)."""
    return shape_cells.work(cell)
