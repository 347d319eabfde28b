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
