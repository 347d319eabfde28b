"""Write the README's results section and docs/reproduction.md from ``results/`` (``make
report``): nothing in them is typed by hand.
"""

from __future__ import annotations

import re
from pathlib import Path

from toolsub.experiments.report import build
from toolsub.experiments.runner import Settings
from toolsub.io.files import write_atomically

ROOT = Path(__file__).resolve().parent.parent
START, END = "<!-- results -->", "<!-- /results -->"


def main() -> None:
    report = build(Settings.from_env().results)
    readme = ROOT / "README.md"
    text = readme.read_text(encoding="utf-8")
    block = f"{START}\n{report.readme}\n{END}"
    pattern = re.compile(re.escape(START) + ".*?" + re.escape(END), re.S)
    if not pattern.search(text):
        raise SystemExit(f"{readme} has no {START} ... {END} block to fill")
    write_atomically(readme, pattern.sub(lambda _: block, text).encode())
    write_atomically(ROOT / "docs" / "reproduction.md", report.reproduction.encode())
    print(f"rewrote the results block of {readme} and docs/reproduction.md")


if __name__ == "__main__":
    main()
