"""The notebooks, executed headless (``make figures``), and what each one reads.

>>> ready_notebooks(Path("results"))                        # (runnable, {name: what to run})
>>> run_notebooks(Path("results"), Path("results/figures"))  # executes them, returns the PNGs

The notebooks live in the folder :func:`notebook_folder` names: ``$TOOLSUB_NOTEBOOKS``, else
``notebooks/`` under the current folder (the checkout's root, where ``make`` runs). Each one
reads ``$TOOLSUB_RESULTS`` and saves its PNGs in ``$TOOLSUB_FIGURES``
(:func:`toolsub.plots.notebook_paths`).
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import NamedTuple

from toolsub.errors import ToolsubError
from toolsub.results import figures_folder

#: The notebooks ``make figures`` and the tests execute, in order.
FIGURE_NOTEBOOKS = ("fig5_shape_accuracy", "fig6_hardest_easiest", "fig7_material_accuracy",
                    "fig8_material_shares", "table1_combined", "fig10_rankings",
                    "robust_shape", "real_objects", "ablation", "household", "superquadrics")


class NotebookInputs(NamedTuple):
    """What a notebook reads: files under the results folder, paths under the data folder
    (:func:`toolsub.datasets.data_root`), and the target that writes them."""

    results: tuple[str, ...]
    target: str
    data: tuple[str, ...] = ()


#: What each notebook reads, and the target that writes it.
NOTEBOOK_INPUTS = {
    "fig5_shape_accuracy": NotebookInputs(("exp1/scores.csv",), "make exp1"),
    "fig6_hardest_easiest": NotebookInputs(("exp1/scores.csv",), "make exp1"),
    "fig7_material_accuracy": NotebookInputs(("exp2/scores.csv",), "make exp2"),
    "fig8_material_shares": NotebookInputs(("exp2/shares.csv",), "make exp2"),
    "table1_combined": NotebookInputs(("exp3/summary.csv",), "make exp3"),
    "fig10_rankings": NotebookInputs(("exp3/scores.csv", "exp3/thumbnails.npz"), "make exp3"),
    "robust_shape": NotebookInputs(("exp1/scores.csv", "real_objects/shape/scores.csv",
                                    "real_objects/summary.csv"), "make real-objects"),
    "real_objects": NotebookInputs(("real_objects/variants.csv",
                                    "real_objects/decomposition.csv",
                                    "real_objects/scan_statistics.csv"), "make real-objects"),
    "ablation": NotebookInputs(("ablation/variants.csv",), "make ablation"),
    "household": NotebookInputs(("household/summary.csv", "household/label_shares.csv",
                                 "household/views.csv"), "make household"),
    "superquadrics": NotebookInputs((), "make data", data=("point_clouds",)),
}


def notebook_folder() -> Path:
    """Where the notebooks are: ``$TOOLSUB_NOTEBOOKS`` if set, else ``notebooks/`` under the
    current folder (the checkout's root, where ``make`` runs). A ToolsubError says what to set
    when it is missing."""
    configured = os.environ.get("TOOLSUB_NOTEBOOKS")
    folder = Path(configured) if configured else Path.cwd() / "notebooks"
    if not folder.is_dir():
        where = "$TOOLSUB_NOTEBOOKS" if configured else "the current folder"
        raise ToolsubError(f"no notebooks folder at {folder} (from {where}): run from the "
                           "checkout's root, or set TOOLSUB_NOTEBOOKS to the folder that "
                           "holds the .ipynb files")
    return folder


def ready_notebooks(results: Path, names=FIGURE_NOTEBOOKS) -> tuple[list[str], dict[str, str]]:
    """``(runnable, missing)``: the notebooks whose inputs are in ``results`` (and the data
    folder), and for the others what to run first."""
    from toolsub.datasets import data_root

    runnable, missing = [], {}
    for name in names:
        inputs = NOTEBOOK_INPUTS.get(name, NotebookInputs((), ""))
        absent = [f for f in inputs.results if not (Path(results) / f).is_file()]
        absent += [str(data_root() / d) for d in inputs.data if not (data_root() / d).exists()]
        if absent:
            missing[name] = f"needs {', '.join(absent)}: run `{inputs.target}`"
        else:
            runnable.append(name)
    return runnable, missing


@contextmanager
def _environment(**values: str):
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def run_notebooks(results: Path, figures: Path, names=FIGURE_NOTEBOOKS, timeout: int = 300,
                  folder: Path | None = None) -> list[Path]:
    """Execute each named notebook of ``folder`` (default :func:`notebook_folder`) in that
    folder, on ``results``, saving its PNGs in ``figures``; returns the PNG files there. A
    failing cell raises a ToolsubError with the notebook's name."""
    import nbformat
    from jupyter_client import KernelManager
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    results, figures = Path(results).resolve(), Path(figures).resolve()
    folder = Path(folder).resolve() if folder is not None else notebook_folder().resolve()
    figures.mkdir(parents=True, exist_ok=True)
    before = set(figures.glob("*.png"))
    with _environment(TOOLSUB_RESULTS=str(results), TOOLSUB_FIGURES=str(figures),
                      MPLBACKEND="Agg"), tempfile.TemporaryDirectory() as sockets:
        for name in names:
            path = folder / f"{name}.ipynb"
            if not path.is_file():
                raise ToolsubError(f"{path}: no such notebook in {folder}")
            notebook = nbformat.read(path, as_version=4)
            # IPC transport: the kernel talks over local sockets in a private folder, not TCP.
            manager = KernelManager(kernel_name="python3", transport="ipc",
                                    ip=str(Path(sockets) / name))
            client = NotebookClient(notebook, timeout=timeout, km=manager,
                                    resources={"metadata": {"path": str(folder)}})
            try:
                client.execute()
            except CellExecutionError as exc:
                raise ToolsubError(f"{path}: a cell failed:\n{exc}") from None
            finally:
                if manager.has_kernel:
                    manager.shutdown_kernel(now=True)
            print(f"executed {path.name}", flush=True)
    return sorted(set(figures.glob("*.png")) | before)


def main(argv=None) -> None:
    """``python -m toolsub.runs figures [--docs]`` (``make figures``): execute the
    notebooks (:func:`notebook_folder`) on ``results/`` and save their PNGs in
    ``results/figures/`` (with ``--docs``, copy the README's key figures to ``docs/figures/``
    under the current folder)."""
    import argparse
    import shutil

    from toolsub.experiments.settings import Settings
    from toolsub.runs.report import key_figures

    parser = argparse.ArgumentParser(prog="python -m toolsub.runs figures",
                                     description="execute the notebooks on results/")
    parser.add_argument("--docs", action="store_true",
                        help="copy the README's key figures to docs/figures")
    args = parser.parse_args(argv)
    settings = Settings.from_env()
    figures = figures_folder(settings.results)
    folder = notebook_folder()
    names, missing = ready_notebooks(settings.results)
    for name, why in missing.items():
        print(f"skipped {name}.ipynb: it {why}")
    written = run_notebooks(settings.results, figures, names, folder=folder)
    print(f"{len(written)} figures in {figures}")
    if args.docs:
        docs = Path("docs") / "figures"
        docs.mkdir(parents=True, exist_ok=True)
        for name in key_figures():
            if (figures / name).is_file():
                shutil.copyfile(figures / name, docs / name)
        print(f"key figures copied to {docs}")
