"""Run a grid of cells in parallel, each cached on disk, and describe the run.

>>> settings = Settings.from_env()                    # toolsub.experiments.settings
>>> code = code_fingerprint(work.__module__)            # the code the cells run
>>> cells = [Cell("exp1", "dual", {"action": "cut", "seed": 0, ...}, code=code), ...]
>>> frame = run_grid(cells, work, cache=results / "exp1" / "cells", settings=settings)

A cell is one fit (or one batch of feature computations): a function of its parameters and of
the code it runs. Its result, a DataFrame, is written to ``cache/<method>/<key>.csv``
(atomically) as soon as it is done, beside ``<key>.json`` (the parameters, the commit and the
code fingerprint that made it), so an interrupted run resumes where it stopped and a second run
with the same settings and code computes nothing. The key hashes every parameter, the data's
fingerprint and the code fingerprint (:mod:`toolsub.experiments.fingerprint`), so a change of
settings, data or code never serves a stale cell.

Cells run through joblib (``JOBS`` processes, one thread each); ``BACKEND=dask`` runs the same
grid on a Dask cluster (``SCHEDULER=host:port``, or a local cluster of ``JOBS`` workers).
"""

from __future__ import annotations

import hashlib
import io
import json
import subprocess
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from toolsub.errors import ToolsubError
from toolsub.experiments.settings import Settings
from toolsub.io.files import inside, write_atomically
from toolsub.workers import adopt_environment, task_environment
from toolsub.io.writers import write_json


@dataclass(frozen=True)
class Cell:
    """One unit of work: ``method`` of ``experiment`` with ``params`` (JSON-ready values),
    run by the code of fingerprint ``code`` (:func:`~toolsub.experiments.fingerprint.
    code_fingerprint` of the work function's module: :func:`run_grid` refuses a cell without).

    ``params["outputs"]`` may list files the cell writes besides its result (a fitted model):
    the cell counts as done only while they exist.
    """

    experiment: str
    method: str
    params: dict = field(default_factory=dict)
    code: str = ""

    @property
    def key(self) -> str:
        text = json.dumps({"experiment": self.experiment, "method": self.method,
                           "params": self.params, "code": self.code}, sort_keys=True,
                          default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @property
    def label(self) -> str:
        shown = ", ".join(f"{k}={v}" for k, v in self.params.items()
                          if k in ("protocol", "action", "seed", "fold", "chunk", "variant"))
        return f"{self.experiment} {self.method} ({shown})"

    def cache_path(self, cache: Path) -> Path:
        return cache / self.method / f"{self.key}.csv"


def with_model(cell: Cell, folder: Path, stem: str) -> Cell:
    """``cell`` that also saves its fitted model as ``folder/<stem>-<key>.npz``: the key of the
    cell's own parameters names the file, so a model trained under other settings is never
    taken for this one."""
    path = inside(folder, f"{stem}-{cell.key}.npz")
    return Cell(cell.experiment, cell.method,
                {**cell.params, "model": str(path), "model_stem": stem, "outputs": [str(path)]},
                code=cell.code)


@dataclass(frozen=True)
class Sharing:
    """Cells of a grid that compute the same thing under different labels (the same fit
    reported for two protocols, or for two actions whose labels are the same): ``key(cell)``
    names what a cell computes (None: nothing it shares); of the cells of one key only the
    first runs, and each other one's rows are ``relabel(rows of the first, cell)``."""

    key: Callable[[Cell], object]
    relabel: Callable[[pd.DataFrame, Cell], pd.DataFrame]

    @staticmethod
    def params_key(cell: Cell, drop: Sequence[str] = (), extra=None) -> str:
        """What a cell computes, as text: its method and parameters without ``drop`` (the
        labels it is reported under) and without where it saves its model, plus ``extra``."""
        ignored = set(drop) | {"model", "model_stem", "outputs"}
        return json.dumps({"experiment": cell.experiment, "method": cell.method, "extra": extra,
                           "params": {k: v for k, v in cell.params.items() if k not in ignored}},
                          sort_keys=True, default=str)

    @classmethod
    def across(cls, label: str, shares: Callable[[Cell], bool],
               extra: Callable[[Cell], object] = lambda cell: None) -> Sharing:
        """Cells that differ only in the parameter ``label`` (and in ``extra(cell)``, what
        else decides the fit) compute the same where ``shares(cell)``; each keeps its own
        ``label`` on its rows."""
        return cls(key=lambda c: cls.params_key(c, drop=(label,), extra=extra(c))
                   if shares(c) else None,
                   relabel=lambda rows, c: rows.assign(**{label: c.params[label]}))

    def twins(self, cells: Sequence[Cell]) -> dict[int, int]:
        """``{index of a cell that does not run: index of the cell that runs for it}``."""
        first, twins = {}, {}
        for i, cell in enumerate(cells):
            key = self.key(cell)
            if key is None:
                continue
            if key in first:
                twins[i] = first[key]
            else:
                first[key] = i
        return twins


def write_model_index(cells: Sequence[Cell], folder: Path,
                      twins: dict[int, int] | None = None) -> dict[str, str]:
    """``folder/index.json``: for each model stem of this run, the file that holds it (what
    experiment 3 reads); the stem of a cell that shared another's fit (``twins``, from
    :func:`run_grid`'s ``frame.attrs["twins"]``) names the other's file."""
    twins = twins or {}
    index = {c.params["model_stem"]: Path(cells[twins.get(i, i)].params["model"]).name
             for i, c in enumerate(cells) if "model_stem" in c.params}
    write_json(index, Path(folder) / "index.json")
    return index


def read_model_index(folder: Path) -> dict[str, Path]:
    path = Path(folder) / "index.json"
    try:
        index = json.loads(path.read_text())
    except FileNotFoundError:
        return {}
    except (OSError, ValueError) as exc:
        raise ToolsubError(f"{path}: unreadable model index ({exc})") from None
    return {stem: Path(folder) / name for stem, name in index.items()}


def run_grid(cells: Sequence[Cell], work: Callable[[Cell], pd.DataFrame], cache: Path,
             settings: Settings, stage: str = "cells", sharing: Sharing | None = None
             ) -> pd.DataFrame:
    """Results of every cell, concatenated in the order of ``cells`` (cached ones read back,
    missing ones computed in parallel and cached as they finish). With ``sharing``, a cell
    that computes what an earlier one does is not run: its rows are the earlier one's,
    relabelled (``frame.attrs["twins"]`` says which served which)."""
    twins = sharing.twins(cells) if sharing is not None else {}
    if twins:
        print(f"{stage}: {len(twins)} cells share the fit of another (the same training data "
              f"and seed)", flush=True)
    cells, everything = [c for i, c in enumerate(cells) if i not in twins], cells
    position = [i for i in range(len(everything)) if i not in twins]
    ran, computed = _run_cells(cells, work, Path(cache), settings, stage)
    parts = dict(zip(position, ran))
    for i, first in twins.items():
        parts[i] = sharing.relabel(parts[first], everything[i])
    frame = pd.concat([parts[i] for i in range(len(everything))], ignore_index=True) \
        if everything else pd.DataFrame()
    # How much of the result this run computed (run.json reports it beside the seconds).
    frame.attrs["cells"] = {"total": len(everything), "computed": computed,
                            **({"shared": len(twins)} if twins else {})}
    if twins:
        frame.attrs["twins"] = twins
    return frame


def _run_cells(cells: Sequence[Cell], work, cache: Path, settings: Settings, stage: str
               ) -> tuple[list[pd.DataFrame], int]:
    """``(rows of each cell, how many were computed)``: cached ones read back, missing ones
    computed in parallel and cached as they finish."""
    unversioned = [c.label for c in cells if not c.code]
    if unversioned:
        raise ToolsubError(f"{stage}: {len(unversioned)} cell(s) carry no code fingerprint "
                           f"(first: {unversioned[0]}); build them with code=code_fingerprint(...)")
    results: dict[int, pd.DataFrame] = {}
    todo = []
    for i, cell in enumerate(cells):
        path = cell.cache_path(cache)
        outputs = [Path(p) for p in cell.params.get("outputs", ())]
        if path.is_file() and all(p.is_file() for p in outputs):
            results[i] = pd.read_csv(path)
        else:
            todo.append(i)
    print(f"{stage}: {len(cells)} cells, {len(cells) - len(todo)} cached, {len(todo)} to run "
          f"on {settings.jobs} {settings.backend} worker(s)", flush=True)
    # The longest cells first, so that the last ones to finish are short and no worker waits
    # long for another at the end (the results keep the order of ``cells``).
    todo.sort(key=lambda i: expected_cost(cells[i]), reverse=True)
    start = time.perf_counter()
    commit = current_commit() if todo else None
    for done, (i, frame) in enumerate(_execute([cells[i] for i in todo], todo, work, settings),
                                      start=1):
        buffer = io.StringIO()
        frame.to_csv(buffer, index=False)
        path = cells[i].cache_path(cache)
        write_json({"experiment": cells[i].experiment, "method": cells[i].method,
                    "params": cells[i].params, "code": cells[i].code, "commit": commit},
                   path.with_suffix(".json"))
        write_atomically(path, buffer.getvalue().encode())
        results[i] = frame
        print(f"  [{done}/{len(todo)}] {cells[i].label}  {time.perf_counter() - start:.0f} s",
              flush=True)
    return [results[i] for i in range(len(cells))], len(todo)


def cell_totals(*grids: dict | None) -> dict:
    """Several grids' cell counts (each ``run_grid``'s ``frame.attrs["cells"]``) added up:
    ``{"total", "computed"}``, and ``"shared"`` where any grid shared fits."""
    out = {"total": 0, "computed": 0}
    for cells in grids:
        for key, value in (cells or {}).items():
            out[key] = out.get(key, 0) + int(value)
    return out


#: The order in which networks take longest to fit, by their config's class.
NETWORK_COST = {"DualConfig": 2, "SimpleConfig": 1}


def expected_cost(cell: Cell) -> tuple[int, int]:
    """How long a cell is expected to run, for ordering only: cells that fit a dual network
    first, then a Simple NN, then the rest (scoring, features), wider networks first."""
    config = cell.params.get("config")
    if not isinstance(config, dict):
        return (0, 0)
    return (NETWORK_COST.get(config.get("class"), 0), sum(config.get("hidden") or ()))


def _call(work, cell, index, tensorflow_first=False, environment=None):
    if environment is not None:
        # The driver's TOOLSUB_* variables (its data folder, a user's TOOLSUB_METHODS): a
        # loky worker may have been started, and kept, under another environment.
        adopt_environment(environment)
    if tensorflow_first:
        # A loky worker imports TensorFlow before its first cell too: loky measures a worker's
        # memory after its first task and replaces the worker once it has grown by 300 MB. A
        # worker whose first cell computed features (no TensorFlow) grew by that much at its
        # first fit, was replaced after it and its successor imported TensorFlow again (at
        # every stage that follows a feature stage). Other backends keep their workers: there
        # a cell that needs no network spares the import.
        import toolsub.models.networks  # noqa: F401

    return index, work(cell)


def _execute(cells, indices, work, settings: Settings):
    if not cells:
        return
    if settings.jobs == 1 and settings.backend == "loky":
        for cell, i in zip(cells, indices):
            yield i, work(cell)
        return
    from joblib import Parallel, delayed, parallel_config

    # A worker knows the methods its cells run by importing the work function's module (a
    # study's cells run a work function of its own, whose module registers its methods) and
    # those of TOOLSUB_METHODS, which the registry reads from the environment: a local worker
    # takes the driver's with each cell (a dask worker keeps its own machine's).
    loky = settings.backend == "loky"
    environment = task_environment() if loky else None
    tasks = (delayed(_call)(work, cell, i, loky, environment) for cell, i in zip(cells, indices))
    if settings.backend == "dask":
        client = _dask_client(settings)
        try:
            with parallel_config(backend="dask"):
                yield from Parallel(return_as="generator_unordered")(tasks)
        finally:
            client.close()
        return
    # One thread per worker: the networks are small, and the other cores run other cells.
    # loky restarts a worker whose memory has grown by a few hundred MB (TensorFlow's
    # allocator does, over dozens of fits) and warns that it did; the cell is not lost.
    with parallel_config(backend="loky", n_jobs=settings.jobs, inner_max_num_threads=1), \
            warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="A worker stopped while some jobs")
        yield from Parallel(return_as="generator_unordered")(tasks)


def _dask_client(settings: Settings):
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ToolsubError("BACKEND=dask needs dask.distributed: pip install "
                           "'toolsub[dask]'") from None
    if settings.scheduler:
        return Client(settings.scheduler)
    cluster = LocalCluster(n_workers=settings.jobs, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    return Client(cluster)


def current_commit() -> str | None:
    """The checked-out commit (``-dirty`` when tracked files differ from it), or None."""
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                             cwd=Path(__file__).resolve().parent, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True,
                               cwd=Path(__file__).resolve().parent, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    return out.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
