"""Progress bars for long work, shown only on a terminal (tqdm on stderr)."""

from __future__ import annotations


class _Silent:
    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass


def progress_bar(total: int | None, *, show: bool, unit: str, desc: str):
    """A tqdm bar when ``show``, else an object with the same ``update``/``close`` that does
    nothing."""
    if not show:
        return _Silent()
    from tqdm import tqdm  # imported here: `import toolsub` stays light

    return tqdm(total=total, unit=unit, unit_scale=unit == "B", desc=desc, leave=False)


def iterate(items, *, show: bool, unit: str, desc: str):
    """``items``, wrapped in a progress bar when ``show``."""
    if not show:
        return items
    from tqdm import tqdm

    return tqdm(items, unit=unit, desc=desc, leave=False)


class Stopwatch:
    """Seconds per named stage of a run, printed as each starts and ends.

    >>> watch = Stopwatch()
    >>> with watch("fit"): ...
    >>> watch.seconds                     # {"fit": 12.3}
    """

    def __init__(self):
        self.seconds: dict[str, float] = {}

    def __call__(self, stage: str):
        import time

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
