"""Benchmark output that goes to the terminal and into the README, never copied by hand.

>>> report = Report("esf-speed")
>>> report.line("| points | ms |")
>>> report.write()          # prints nothing more; rewrites the README's marked block

The README holds, for each benchmark, a block between ``<!-- benchmark:NAME -->`` and
``<!-- /benchmark:NAME -->``; :meth:`Report.write` replaces what is between the markers with
the lines the benchmark printed (and adds the block at the end if it is missing).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


class Report:
    def __init__(self, name: str, readme: Path = README):
        self.name = name
        self.readme = readme
        self.lines: list[str] = []

    def line(self, text: str = "") -> None:
        """Print ``text`` and keep it for the README."""
        print(text, flush=True)
        self.lines.append(text)

    def write(self) -> None:
        body = "\n".join(self.lines).strip("\n")
        start, end = f"<!-- benchmark:{self.name} -->", f"<!-- /benchmark:{self.name} -->"
        block = f"{start}\n{body}\n{end}"
        text = self.readme.read_text(encoding="utf-8")
        pattern = re.compile(re.escape(start) + r".*?" + re.escape(end), re.S)
        if pattern.search(text):
            text = pattern.sub(lambda _: block, text)
        else:
            text = text.rstrip("\n") + f"\n\n{block}\n"
        self.readme.write_text(text, encoding="utf-8")
        print(f"(README.md block {self.name!r} rewritten)", file=sys.stderr)
