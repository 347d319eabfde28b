"""Where a run's results live, as :mod:`toolsub.datasets` says where the data lives.

>>> from toolsub import results
>>> results.run_file("results", "exp1", results.SUMMARY)   # results/exp1/summary.csv
>>> results.read_table("results", "exp3")                  # results/exp3/summary.csv, read
>>> results.read_run("results", "exp2")                    # results/exp2/run.json, read
>>> results.models_folder("results", "exp1")               # results/exp1/models
>>> results.figures_folder("results")                      # results/figures

A results folder (``make exp1`` writes ``results/``; ``RESULTS`` names another) holds one folder
per run, named as the run (``exp1``, ``exp2``, ``exp3``, a study's folder), each with its
``run.json`` (what made it), its ``summary.csv`` and, where the run fits models, ``models/``;
the notebooks' figures go to ``figures/`` beside the runs. Every reader and writer of that
layout asks this module, so that the layout is written down once.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

RUN_RECORD = "run.json"
SUMMARY = "summary.csv"
MODELS = "models"
FIGURES = "figures"


def run_folder(results: str | os.PathLike, name: str) -> Path:
    """The folder of run ``name`` (``"exp1"``, a study's folder) in the results folder."""
    return Path(results) / name


def run_file(results: str | os.PathLike, name: str, *parts: str) -> Path:
    """A file of run ``name``: ``run_file(results, "exp1", "summary.csv")``; ``parts`` may name
    a sub-folder first (``run_file(results, "real_objects", "shape", "summary.csv")``)."""
    return run_folder(results, name).joinpath(*parts)


def models_folder(results: str | os.PathLike, name: str) -> Path:
    """The fitted models of run ``name`` (its model index and one file per model)."""
    return run_file(results, name, MODELS)


def read_run(results: str | os.PathLike, name: str) -> dict:
    """Run ``name``'s ``run.json``, read (FileNotFoundError when the run has not been made)."""
    return json.loads(run_file(results, name, RUN_RECORD).read_text())


def read_table(results: str | os.PathLike, name: str, *parts: str):
    """A CSV table of run ``name`` as a DataFrame: its ``summary.csv`` unless ``parts`` name
    another (``read_table(results, "exp2", "scores.csv")``)."""
    import pandas as pd  # here: the layout's other functions are used where pandas is not

    return pd.read_csv(run_file(results, name, *(parts or (SUMMARY,))))


def figures_folder(results: str | os.PathLike) -> Path:
    """Where ``make figures`` puts the notebooks' figures: ``<results>/figures`` (a notebook run
    by hand may name another with ``$TOOLSUB_FIGURES``: :func:`toolsub.plots.notebook_paths`)."""
    return Path(results) / FIGURES
