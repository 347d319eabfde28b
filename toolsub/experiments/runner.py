"""Run a grid of cells in parallel, each cached on disk, and describe the run.

>>> settings = Settings.from_env()                    # SEEDS, SCHEDULE, QUICK, JOBS, BACKEND
>>> cells = [Cell("exp1", "dual", {"action": "cut", "seed": 0, ...}), ...]
>>> frame = run_grid(cells, work, cache=results / "exp1" / "cells", settings=settings)

A cell is one fit (or one batch of feature computations): a function of its parameters alone.
Its result, a DataFrame, is written to ``cache/<method>/<key>.csv`` (atomically) as soon as it
is done, so an interrupted run resumes where it stopped and a second run with the same settings
computes nothing. The key is a hash of every parameter, the data's fingerprint included, so a
change of settings or data never reuses a stale cell.

Cells run through joblib (``JOBS`` processes, one thread each); ``BACKEND=dask`` runs the same
grid on a Dask cluster (``SCHEDULER=host:port``, or a local cluster of ``JOBS`` workers).
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import platform
import subprocess
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from toolsub.errors import ToolsubError
from toolsub.io.files import write_atomically


@dataclass(frozen=True)
class Settings:
    """What a run is asked to do; read from the environment by the ``make`` targets."""

    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    schedule: str = "fast"
    quick: bool = False
    jobs: int = 2
    backend: str = "loky"
    scheduler: str | None = None
    results: Path = Path("results")

    @classmethod
    def from_env(cls, environ=None) -> Settings:
        env = os.environ if environ is None else environ
        quick = env.get("QUICK", "") not in ("", "0")
        seeds = env.get("SEEDS")
        if seeds:
            try:
                seed_list = tuple(range(int(seeds))) if seeds.isdigit() else \
                    tuple(int(s) for s in seeds.split(","))
            except ValueError:
                raise ToolsubError(f"SEEDS={seeds!r}: a count (5) or a list (0,3,7)") from None
        else:
            seed_list = (0,) if quick else cls.seeds
        backend = env.get("BACKEND", "loky")
        if backend not in ("loky", "dask"):
            raise ToolsubError(f"BACKEND={backend!r}: use loky (the default) or dask")
        schedule = env.get("SCHEDULE", "fast")
        try:
            jobs = int(env.get("JOBS", "2"))
        except ValueError:
            raise ToolsubError(f"JOBS={env.get('JOBS')!r} is not a number") from None
        return cls(seeds=seed_list, schedule=schedule, quick=quick, jobs=max(1, jobs),
                   backend=backend, scheduler=env.get("SCHEDULER") or None,
                   results=Path(env.get("RESULTS", "results")))

    def to_meta(self) -> dict:
        return {"seeds": list(self.seeds), "schedule": self.schedule, "quick": self.quick,
                "jobs": self.jobs, "backend": self.backend, "scheduler": self.scheduler,
                "results": str(self.results)}


@dataclass(frozen=True)
class Cell:
    """One unit of work: ``method`` of ``experiment`` with ``params`` (JSON-ready values).

    ``params["outputs"]`` may list files the cell writes besides its result (a fitted model):
    the cell counts as done only while they exist.
    """

    experiment: str
    method: str
    params: dict = field(default_factory=dict)

    @property
    def key(self) -> str:
        text = json.dumps({"experiment": self.experiment, "method": self.method,
                           "params": self.params}, sort_keys=True, default=str)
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
    path = Path(folder) / f"{stem}-{cell.key}.npz"
    return Cell(cell.experiment, cell.method,
                {**cell.params, "model": str(path), "model_stem": stem, "outputs": [str(path)]})


def write_model_index(cells: Sequence[Cell], folder: Path) -> dict[str, str]:
    """``folder/index.json``: for each model stem of this run, the file that holds it (what
    experiment 3 reads)."""
    index = {c.params["model_stem"]: Path(c.params["model"]).name
             for c in cells if "model_stem" in c.params}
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
             settings: Settings, stage: str = "cells") -> pd.DataFrame:
    """Results of every cell, concatenated in the order of ``cells`` (cached ones read back,
    missing ones computed in parallel and cached as they finish)."""
    cache = Path(cache)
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
    start = time.perf_counter()
    for done, (i, frame) in enumerate(_execute([cells[i] for i in todo], todo, work, settings),
                                      start=1):
        buffer = io.StringIO()
        frame.to_csv(buffer, index=False)
        write_atomically(cells[i].cache_path(cache), buffer.getvalue().encode())
        results[i] = frame
        print(f"  [{done}/{len(todo)}] {cells[i].label}  {time.perf_counter() - start:.0f} s",
              flush=True)
    frame = pd.concat([results[i] for i in range(len(cells))], ignore_index=True) \
        if cells else pd.DataFrame()
    # How much of the result this run computed (run.json reports it beside the seconds).
    frame.attrs["cells"] = {"total": len(cells), "computed": len(todo)}
    return frame


def _call(work, cell, index):
    return index, work(cell)


def _execute(cells, indices, work, settings: Settings):
    if not cells:
        return
    if settings.jobs == 1 and settings.backend == "loky":
        for cell, i in zip(cells, indices):
            yield i, work(cell)
        return
    from joblib import Parallel, delayed, parallel_config

    tasks = (delayed(_call)(work, cell, i) for cell, i in zip(cells, indices))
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


# --- what a run records ------------------------------------------------------------------------

def run_record(settings: Settings, configs: dict, stages: dict[str, float],
               extra: dict | None = None) -> dict:
    """The content of ``run.json``: settings, resolved configs, commit, versions, timings."""
    from importlib import metadata

    from toolsub import __version__

    versions = {"toolsub": __version__, "python": platform.python_version()}
    # Read from the installed packages' metadata: the workers import TensorFlow, the driver not.
    for name, dist in (("numpy", "numpy"), ("pandas", "pandas"), ("scipy", "scipy"),
                       ("scikit-learn", "scikit-learn"), ("statsmodels", "statsmodels"),
                       ("joblib", "joblib"), ("keras", "keras"),
                       ("tensorflow", "tensorflow-cpu"), ("tensorflow", "tensorflow")):
        if name not in versions:
            try:
                versions[name] = metadata.version(dist)
            except metadata.PackageNotFoundError:
                pass
    return {"settings": settings.to_meta(), "configs": configs, "commit": _commit(),
            "versions": versions, "seconds": {k: round(v, 2) for k, v in stages.items()},
            **(extra or {})}


def _commit() -> str | None:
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


def write_frame(frame: pd.DataFrame, path: Path) -> None:
    """A results CSV, written atomically, floats with 6 significant digits (so the same seed
    gives the same file byte for byte)."""
    buffer = io.StringIO()
    frame.to_csv(buffer, index=False, float_format="%.6g")
    write_atomically(path, buffer.getvalue().encode())


def write_json(data: dict, path: Path) -> None:
    write_atomically(path, (json.dumps(data, indent=1, sort_keys=True, default=str) + "\n")
                     .encode())


class Stopwatch:
    """Seconds per named stage: ``with watch("fit"): ...``; ``watch.seconds``."""

    def __init__(self):
        self.seconds: dict[str, float] = {}

    def __call__(self, stage: str):
        watch = self

        class _Stage:
            def __enter__(self):
                self.start = time.perf_counter()
                print(f"== {stage}", flush=True)

            def __exit__(self, *exc):
                elapsed = time.perf_counter() - self.start
                watch.seconds[stage] = watch.seconds.get(stage, 0.0) + elapsed
                print(f"== {stage}: {elapsed:.1f} s", flush=True)

        return _Stage()
