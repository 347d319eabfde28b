"""The study's material cells: experiment 2's cell function, run where the study's methods are
registered (a worker process imports this module to run a cell, and with it the methods)."""

from __future__ import annotations

from toolsub.experiments import material_cells
from toolsub.studies.real_objects import methods  # noqa: F401  (registers the study's methods)


def work(cell):
    """One material cell of the study (:func:`toolsub.experiments.material_cells.work`)."""
    return material_cells.work(cell)
