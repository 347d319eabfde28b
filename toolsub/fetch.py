"""Fetch the authors' released data into ``data/`` and verify every file against a manifest.

>>> report = fetch(data_root())            # what `make data` and `toolsub data` run
>>> report.ok, report.copied, report.repaired

Sources, in order: the ``source`` argument, ``$TOOLSUB_DATA_SOURCE``, ``../shared/toolsub-data``
beside the checkout, else the authors' repository at the pinned commit (downloaded as one
archive). A source is a folder laid out like the authors' repository, or an archive URL.

The manifest (``toolsub/resources/data_manifest.tsv``) lists every file with its SHA-256. Paths
in ``data/`` drop the repository's leading ``data/`` (``data/point_clouds/CUT/cut_1.ply`` stays
``data/point_clouds/CUT/cut_1.ply``; ``models/shape/...`` becomes ``data/models/shape/...``).

Training clouds exist in two valid forms: reduced to at most 8192 points (the shared copy; their
checksum is in the manifest) or the authors' full-size originals (upstream). An original is
accepted when it is a readable PLY with the original point count the manifest records; its
checksum is then remembered in ``data/.originals.sha256`` so that later runs catch corruption.

Every file is written to a temporary name and renamed into place only once verified, so an
interrupted run never leaves half a file. A second run with everything valid copies nothing and
does not even look at the source.
"""

from __future__ import annotations

import hashlib
import os
import stat
import sys
import tarfile
import tempfile
import urllib.request
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from toolsub.io.text import uncommented_lines
from toolsub.errors import DataFormatError, ToolsubError
from toolsub.io.files import sha256_file, write_atomically
from toolsub.io.ply import parse_header, parse_points
from toolsub.io.text import read_bytes
from toolsub.progress import iterate, progress_bar

UPSTREAM_REPOSITORY = ("NithinShrivatsav/Tool-Substitution-with-Shape-and-Material-"
                       "ReasoningUsing-Dual-Neural-Networks")
UPSTREAM_COMMIT = "1f3d650"
UPSTREAM_ARCHIVE = f"https://github.com/{UPSTREAM_REPOSITORY}/archive/{UPSTREAM_COMMIT}.tar.gz"
ORIGINALS_LEDGER = ".originals.sha256"


@dataclass(frozen=True)
class ManifestEntry:
    path: str                      # path inside the authors' repository
    sha256: str
    original_points: int | None    # set for training clouds the shared copy holds reduced

    @property
    def local(self) -> str:
        """Path under ``data/``."""
        return self.path[len("data/"):] if self.path.startswith("data/") else self.path


@dataclass
class FetchReport:
    checked: int = 0
    copied: list[str] = field(default_factory=list)            # absent before, now valid
    repaired: list[tuple[str, str]] = field(default_factory=list)  # (path, what was wrong)
    failed: list[tuple[str, str]] = field(default_factory=list)    # (path, why no valid copy)
    source: str | None = None                                  # None: the source was not needed

    @property
    def ok(self) -> bool:
        return not self.failed


def read_manifest(path: str | os.PathLike | None = None) -> list[ManifestEntry]:
    """The project's manifest: one entry per released file."""
    if path is None:
        text = resources.files("toolsub.resources").joinpath("data_manifest.tsv").read_text()
    else:
        text = Path(path).read_text()
    entries = []
    for lineno, line in uncommented_lines(text):
        cells = line.split("\t")
        if len(cells) != 3 or len(cells[1]) != 64:
            raise DataFormatError(path or "data_manifest.tsv", "expected path, sha256, "
                                  "original_points", line=lineno)
        entries.append(ManifestEntry(cells[0], cells[1].lower(),
                                     int(cells[2]) if cells[2] else None))
    return entries


def default_source() -> str:
    """``$TOOLSUB_DATA_SOURCE``, else ``../shared/toolsub-data`` if present, else upstream."""
    from toolsub.datasets import project_root

    if os.environ.get("TOOLSUB_DATA_SOURCE"):
        return os.environ["TOOLSUB_DATA_SOURCE"]
    root = project_root() or Path.cwd()
    shared = root.parent / "shared" / "toolsub-data"
    return str(shared) if shared.is_dir() else UPSTREAM_ARCHIVE


def fetch(dest: str | os.PathLike, source: str | os.PathLike | None = None, *,
          manifest: list[ManifestEntry] | None = None, progress: bool | None = None
          ) -> FetchReport:
    """Make ``dest`` hold a valid copy of every manifest file; see the module docstring."""
    dest = Path(dest)
    entries = manifest if manifest is not None else read_manifest()
    show = sys.stderr.isatty() if progress is None else progress
    ledger = _read_ledger(dest)
    report = FetchReport(checked=len(entries))

    needed: list[tuple[ManifestEntry, str]] = []
    for entry in iterate(entries, show=show, unit="file", desc="verifying data/"):
        problem = _problem(dest / entry.local, entry, ledger)
        if problem is not None:
            needed.append((entry, problem))
    if not needed:
        return report
    check_not_a_users_data_set(dest, entries)

    source = os.fspath(source) if source is not None else default_source()
    report.source = source
    with _OpenedSource(source, show) as root:
        for entry, problem in iterate(needed, show=show, unit="file", desc="copying"):
            if (dest / entry.local).is_dir():
                report.failed.append((entry.local, "a folder stands where this file belongs: "
                                                   "move it away and run again"))
                continue
            try:
                # A FIFO or a device in the source would block or never end: looked at first.
                if not stat.S_ISREG(os.stat(root / entry.path).st_mode):
                    report.failed.append((entry.local, f"not a regular file in the source "
                                                       f"{source}"))
                    continue
                data = (root / entry.path).read_bytes()
            except OSError:
                report.failed.append((entry.local, f"not in the source {source}"))
                continue
            digest = hashlib.sha256(data).hexdigest()
            if digest != entry.sha256:
                why = _original_problem(data, entry)
                if why is not None:
                    report.failed.append((entry.local, f"the source's copy is {why}"))
                    continue
                ledger[entry.local] = digest
            write_atomically(dest / entry.local, data)
            if problem == "missing":
                report.copied.append(entry.local)
            else:
                report.repaired.append((entry.local, problem))
    _write_ledger(dest, ledger)
    return report


#: Files that only a data set of one's own holds (the release has none of them): a folder
#: with one is a researcher's data set, which a fetch must not write into.
USER_DATA_FILES = ("shape_labels.csv", "actions.csv", "material_labels.csv",
                   "real_objects.csv")
#: How many of a user's files the refusal names.
NAMED_USER_FILES = 5


def users_data_files(dest: Path, entries: list[ManifestEntry]) -> list[str]:
    """The files in ``dest`` that make it a data set of one's own: labels tables, and clouds
    at paths the release does not hold (relative paths, sorted)."""
    dest = Path(dest)
    if not dest.is_dir():
        return []
    released = {e.local for e in entries}
    found = [name for name in USER_DATA_FILES if (dest / name).exists()]
    found += sorted(rel for path in dest.rglob("*.ply") if path.is_file()
                    and (rel := path.relative_to(dest).as_posix()) not in released)
    return found


def check_not_a_users_data_set(dest: Path, entries: list[ManifestEntry]) -> None:
    """Refuse (a ToolsubError, before anything is written) to fetch the release into a folder
    that holds a data set of one's own: a fetch would add the authors' files to it and replace
    any of its clouds whose path is one of the release's."""
    found = users_data_files(dest, entries)
    if not found:
        return
    named = ", ".join(found[:NAMED_USER_FILES]) + (
        f" and {len(found) - NAMED_USER_FILES} more" if len(found) > NAMED_USER_FILES else "")
    raise ToolsubError(
        f"{dest}: holds a data set of your own ({named}); the authors' release is not fetched "
        f"into it, since that would mix their files with yours and replace any of your clouds "
        f"at one of their paths. Fetch it into a folder of its own (`toolsub data --dest "
        f"DIR`, or `make data` without TOOLSUB_DATA_DIR) and point TOOLSUB_DATA_DIR at your "
        f"folder to run on your data")


def _problem(path: Path, entry: ManifestEntry, ledger: dict[str, str]) -> str | None:
    """None when ``path`` is a valid copy of ``entry``, else what is wrong with it."""
    if not path.is_file():
        return "missing"
    digest = sha256_file(path)
    if digest == entry.sha256 or (entry.original_points and ledger.get(entry.local) == digest):
        return None
    return "checksum mismatch (corrupt or edited)"


def _original_problem(data: bytes, entry: ManifestEntry) -> str | None:
    """None when ``data`` is the full-size original of a reduced training cloud."""
    if entry.original_points is None:
        return "different from the released file (checksum mismatch)"
    try:
        header = parse_header(data, entry.path)
        counts = {e.name: e.count for e in header.elements}
        if counts.get("vertex") != entry.original_points:
            return (f"neither the reduced cloud nor the original: {counts.get('vertex')} "
                    f"points, the original has {entry.original_points}")
        parse_points(data, entry.path)  # the points themselves, not just a header saying so
    except DataFormatError as exc:
        return f"not a readable PLY ({exc.problem})"
    return None


class _OpenedSource:
    """A context giving the root folder of a source: the folder itself, or an extracted archive."""

    def __init__(self, source: str, show: bool):
        self.source, self.show, self.tmp = source, show, None

    def __enter__(self) -> Path:
        if "://" not in self.source:
            root = Path(self.source)
            if not root.is_dir():
                raise ToolsubError(f"data source {self.source} is not a folder; set "
                                   f"TOOLSUB_DATA_SOURCE to a copy of the released data")
            return root
        self.tmp = tempfile.TemporaryDirectory(prefix="toolsub-fetch-")
        archive = Path(self.tmp.name) / "release.tar.gz"
        _download(self.source, archive, self.show)
        try:
            with tarfile.open(archive) as tar:
                tar.extractall(Path(self.tmp.name) / "x", filter="data")
        except (tarfile.TarError, OSError) as exc:
            raise ToolsubError(f"cannot unpack {self.source}: {exc}") from None
        tops = [p for p in (Path(self.tmp.name) / "x").iterdir() if p.is_dir()]
        return tops[0] if len(tops) == 1 else Path(self.tmp.name) / "x"

    def __exit__(self, *exc) -> None:
        if self.tmp is not None:
            self.tmp.cleanup()


def _download(url: str, target: Path, show: bool) -> None:
    try:
        with urllib.request.urlopen(url, timeout=60) as response, open(target, "wb") as out:
            total = int(response.headers.get("Content-Length") or 0) or None
            bar = progress_bar(total, show=show, unit="B", desc="downloading")
            while chunk := response.read(1 << 20):
                out.write(chunk)
                bar.update(len(chunk))
            bar.close()
    except OSError as exc:
        raise ToolsubError(f"cannot download {url} ({exc}); set TOOLSUB_DATA_SOURCE to a local "
                           f"copy of the released data") from None


def _read_ledger(dest: Path) -> dict[str, str]:
    path = dest / ORIGINALS_LEDGER
    if not path.is_file():
        return {}
    try:   # a damaged ledger only costs a check: the originals are verified again
        text = read_bytes(path, max_bytes=16 << 20).decode("utf-8", "replace")
    except DataFormatError:
        return {}
    ledger = {}
    for line in text.splitlines():
        digest, _, name = line.partition("  ")
        if len(digest) == 64 and name:
            ledger[name] = digest
    return ledger


def _write_ledger(dest: Path, ledger: dict[str, str]) -> None:
    if ledger or (dest / ORIGINALS_LEDGER).exists():
        text = "".join(f"{d}  {n}\n" for n, d in sorted(ledger.items()))
        write_atomically(dest / ORIGINALS_LEDGER, text.encode())
