"""Execute the figure notebooks headless, on a results folder (``make figures``, the tests).

>>> run_notebooks(Path("results"), Path("results/figures"))     # every notebook under notebooks/

Each notebook reads ``$TOOLSUB_RESULTS`` and saves its PNGs in ``$TOOLSUB_FIGURES``; it is run
with nbclient in its own folder, and a failing cell raises with the notebook's name.
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

from toolsub.errors import ToolsubError

FIGURE_NOTEBOOKS = ("fig5_shape_accuracy", "fig6_hardest_easiest", "fig7_material_accuracy",
                    "fig8_material_shares", "table1_combined", "fig10_rankings",
                    "robust_shape", "exp1_ablation")
#: What each notebook reads under the results folder, and the target that writes it.
NOTEBOOK_INPUTS = {
    "fig5_shape_accuracy": (("exp1/scores.csv",), "make exp1"),
    "fig6_hardest_easiest": (("exp1/scores.csv",), "make exp1"),
    "fig7_material_accuracy": (("exp2/scores.csv",), "make exp2"),
    "fig8_material_shares": (("exp2/shares.csv",), "make exp2"),
    "table1_combined": (("exp3/summary.csv",), "make exp3"),
    "fig10_rankings": (("exp3/scores.csv", "exp3/thumbnails.npz"), "make exp3"),
    "robust_shape": (("exp1/scores.csv", "exp3/summary.csv"), "make exp1 exp3"),
    "exp1_ablation": (("exp1_ablation/variants.csv",), "make exp1-ablation"),
}


def ready_notebooks(results: Path, names=FIGURE_NOTEBOOKS) -> tuple[list[str], dict[str, str]]:
    """``(runnable, missing)``: the notebooks whose inputs are in ``results``, and for the
    others what to run first."""
    runnable, missing = [], {}
    for name in names:
        files, target = NOTEBOOK_INPUTS.get(name, ((), ""))
        absent = [f for f in files if not (Path(results) / f).is_file()]
        if absent:
            missing[name] = f"needs {', '.join(absent)}: run `{target}`"
        else:
            runnable.append(name)
    return runnable, missing


def notebook_folder() -> Path:
    return Path(__file__).resolve().parent.parent / "notebooks"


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


def run_notebooks(results: Path, figures: Path, names=FIGURE_NOTEBOOKS,
                  timeout: int = 300) -> list[Path]:
    """Execute each named notebook; returns the PNG files they wrote."""
    import nbformat
    from jupyter_client import KernelManager
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    results, figures = Path(results).resolve(), Path(figures).resolve()
    figures.mkdir(parents=True, exist_ok=True)
    before = set(figures.glob("*.png"))
    folder = notebook_folder()
    with _environment(TOOLSUB_RESULTS=str(results), TOOLSUB_FIGURES=str(figures),
                      MPLBACKEND="Agg"), tempfile.TemporaryDirectory() as sockets:
        for name in names:
            path = folder / f"{name}.ipynb"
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
