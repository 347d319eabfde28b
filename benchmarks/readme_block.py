"""Benchmark output that goes to the terminal and into the docs, never copied by hand.

>>> report = Report("esf-speed")
>>> report.line("| points | ms |")
>>> report.write()          # prints nothing more; rewrites the marked block

``docs/benchmarks.md`` holds, for each benchmark, a block between ``<!-- benchmark:NAME -->``
and ``<!-- /benchmark:NAME -->`` (the README may hold one too); :meth:`Report.write` replaces
what is between the markers, in every such file, with the lines the benchmark printed (and adds
the block at the end of docs/benchmarks.md if no file has it).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAGES = (ROOT / "docs" / "benchmarks.md", ROOT / "README.md")


class Report:
    def __init__(self, name: str, pages=PAGES):
        self.name = name
        self.pages = tuple(Path(p) for p in pages)
        self.lines: list[str] = []

    def line(self, text: str = "") -> None:
        """Print ``text`` and keep it for the docs."""
        print(text, flush=True)
        self.lines.append(text)

    def write(self) -> None:
        body = "\n".join(self.lines).strip("\n")
        start, end = f"<!-- benchmark:{self.name} -->", f"<!-- /benchmark:{self.name} -->"
        block = f"{start}\n{body}\n{end}"
        pattern = re.compile(re.escape(start) + r".*?" + re.escape(end), re.S)
        written = []
        for page in self.pages:
            text = page.read_text(encoding="utf-8") if page.is_file() else ""
            if pattern.search(text):
                page.write_text(pattern.sub(lambda _: block, text), encoding="utf-8")
                written.append(page)
        if not written:
            page = self.pages[0]
            text = page.read_text(encoding="utf-8") if page.is_file() else ""
            page.write_text(text.rstrip("\n") + f"\n\n## {self.name}\n\n{block}\n",
                            encoding="utf-8")
            written.append(page)
        print(f"(block {self.name!r} rewritten in {', '.join(p.name for p in written)})",
              file=sys.stderr)
