"""Execute the figure notebooks on ``results/`` and save the PNGs (``make figures``).

    python -m experiments.figures            # results/figures/*.png
    python -m experiments.figures --docs     # ... and copy the key ones to docs/figures
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from toolsub.experiments.report import KEY_FIGURES
from toolsub.experiments.runner import Settings
from toolsub.notebooks import ready_notebooks, run_notebooks

DOCS_FIGURES = Path(__file__).resolve().parent.parent / "docs" / "figures"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--docs", action="store_true",
                        help="copy the README's key figures to docs/figures")
    args = parser.parse_args()
    settings = Settings.from_env()
    figures = settings.results / "figures"
    names, missing = ready_notebooks(settings.results)
    for name, why in missing.items():
        print(f"skipped {name}.ipynb: it {why}")
    written = run_notebooks(settings.results, figures, names)
    print(f"{len(written)} figures in {figures}")
    if args.docs:
        DOCS_FIGURES.mkdir(parents=True, exist_ok=True)
        for name in KEY_FIGURES:
            if (figures / name).is_file():
                shutil.copyfile(figures / name, DOCS_FIGURES / name)
        print(f"key figures copied to {DOCS_FIGURES}")


if __name__ == "__main__":
    main()
