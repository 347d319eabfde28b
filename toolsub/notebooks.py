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
                    "fig8_material_shares", "table1_combined", "fig10_rankings")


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
