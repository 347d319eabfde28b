"""What a run of the experiments is asked to do: the one place settings are read.

>>> settings = Settings.from_env()             # SEEDS, SCHEDULE, QUICK, JOBS, ... (below)
>>> settings = Settings(quick=True, jobs=1)    # or built in code (tests, notebooks)
>>> seeds, folds = settings.material_plan(default_count=2)

Environment variables (all optional; ``make exp1`` and ``python -m toolsub.runs exp1``
read them):

==================  ========================================================================
``SEEDS``           a count (``5``: seeds 0-4) or a list (``0,3,7``); default 5, one with QUICK
``SCHEDULE``        ``fast`` (default) or ``paper`` (the paper's 4000 epochs)
``QUICK``           ``1``: a few epochs, one seed, small views: every code path in minutes
``JOBS``            worker processes (default 2)
``BACKEND``         ``loky`` (default) or ``dask``; ``SCHEDULER=host:port`` for a cluster
``RESULTS``         the results folder (default ``results``)
``METHODS``         experiment 1: the methods to run, comma-separated (default all)
``VARIANTS``        the ablation: the variants to run, comma-separated (default all)
``DRAWS``           experiment 3: extra draws of sets for the spread (default 20, 2 QUICK)
``MATERIAL_SEEDS``  material networks: seeds (default: the experiment's own count)
``FOLDS``           material networks: folds by object (default 3, 2 QUICK)
``SETS``            experiment 3: sets per action in a draw (default 6, the paper's)
``SET_SIZE``        experiment 3: objects per set, one correct (default 10, the paper's)
==================  ========================================================================
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

from toolsub.errors import ToolsubError
from toolsub.io.limits import check_seed
from toolsub.environment import check_at_least, quick_requested, set_plan, whole_number

BACKENDS = ("loky", "dask")


@dataclass(frozen=True)
class Settings:
    """Resolved settings of a run (frozen: a cell can never change them)."""

    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    schedule: str = "fast"
    quick: bool = False
    jobs: int = 2
    backend: str = "loky"
    scheduler: str | None = None
    results: Path = Path("results")
    methods: tuple[str, ...] = ()
    variants: tuple[str, ...] = ()
    draws: int | None = None
    material_seeds: int | None = None
    folds: int | None = None
    sets: int | None = None
    set_size: int | None = None
    #: Whether ``seeds`` was asked for (SEEDS) or is the default (the ablation has its own).
    seeds_given: bool = field(default=False, compare=False)

    def __post_init__(self):
        if self.backend not in BACKENDS:
            raise ToolsubError(f"BACKEND={self.backend!r}: use loky (the default) or dask")
        if not self.seeds:
            raise ToolsubError("SEEDS: give a count or a list of seeds, not none")
        for seed in self.seeds:
            try:
                check_seed(seed, "SEEDS")
            except ValueError as exc:
                raise ToolsubError(str(exc)) from None
        for name, least in (("draws", 0), ("material_seeds", 1), ("folds", 2)):
            check_at_least(getattr(self, name), least, name.upper())
        self.set_plan()  # SETS and SET_SIZE, checked as everywhere else

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None) -> Settings:
        """Settings from environment variables (``os.environ`` unless given)."""
        env = os.environ if environ is None else environ
        quick = quick_requested(env)
        seeds_text = env.get("SEEDS", "").strip()
        seeds = _seeds(seeds_text) if seeds_text else ((0,) if quick else cls.seeds)
        return cls(seeds=seeds, schedule=env.get("SCHEDULE", "fast"), quick=quick,
                   jobs=max(1, whole_number(env, "JOBS", 2)),
                   backend=env.get("BACKEND", "loky"), scheduler=env.get("SCHEDULER") or None,
                   results=Path(env.get("RESULTS", "results")),
                   methods=_names(env.get("METHODS", "")),
                   variants=_names(env.get("VARIANTS", "")),
                   draws=whole_number(env, "DRAWS", None),
                   material_seeds=whole_number(env, "MATERIAL_SEEDS", None),
                   folds=whole_number(env, "FOLDS", None), sets=whole_number(env, "SETS", None),
                   set_size=whole_number(env, "SET_SIZE", None), seeds_given=bool(seeds_text))

    def with_default_seeds(self, count: int) -> Settings:
        """These settings with ``count`` seeds unless SEEDS named them or QUICK is set (the
        ablation's default is 10)."""
        if self.seeds_given or self.quick:
            return self
        return replace(self, seeds=tuple(range(count)))

    def material_plan(self, default_count: int) -> tuple[tuple[int, ...], int]:
        """``(seeds, folds)`` of a material-network study, one rule for every experiment:
        the first ``MATERIAL_SEEDS`` (default ``default_count``; one with QUICK) of the run's
        seeds, continued 0, 1, 2, ... when there are fewer; ``FOLDS`` folds (3, 2 QUICK)."""
        count = self.material_seeds or (1 if self.quick else default_count)
        seeds = self.seeds[:count] if count <= len(self.seeds) else tuple(range(count))
        folds = self.folds or (2 if self.quick else 3)
        return tuple(seeds), folds

    def extra_draws(self) -> int:
        """Experiment 3's extra draws of sets (beside draw 0)."""
        return self.draws if self.draws is not None else (2 if self.quick else 20)

    def set_plan(self) -> tuple[int, int]:
        """Experiment 3's ``(sets per action, objects per set)``: SETS and SET_SIZE, else the
        paper's 6 sets of 10."""
        return set_plan(self.sets, self.set_size)

    def to_meta(self) -> dict:
        return {"seeds": list(self.seeds), "schedule": self.schedule, "quick": self.quick,
                "jobs": self.jobs, "backend": self.backend, "scheduler": self.scheduler,
                "results": str(self.results), "methods": list(self.methods),
                "variants": list(self.variants), "draws": self.draws,
                "material_seeds": self.material_seeds, "folds": self.folds, "sets": self.sets,
                "set_size": self.set_size}


def _seeds(text: str) -> tuple[int, ...]:
    try:
        return tuple(range(int(text))) if text.isdigit() else \
            tuple(int(s) for s in text.split(","))
    except ValueError:
        raise ToolsubError(f"SEEDS={text!r}: a count (5) or a list (0,3,7)") from None


def _names(text: str) -> tuple[str, ...]:
    return tuple(n.strip() for n in text.split(",") if n.strip())
