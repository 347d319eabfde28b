"""The ``toolsub`` command.

    toolsub data [--source DIR_OR_URL] [--dest DIR]   fetch, verify and convert the released data
    toolsub esf FILE_OR_DIR... [--seed N] [--jobs N] -o OUT.csv
                                                     ESF descriptors of PLY clouds, as a CSV

Errors caused by input (a malformed file, missing data, an unknown action) print one line that
says what is wrong and what to do, and exit with code 2; there is no traceback.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from toolsub.errors import ToolsubError

EXIT_BAD_INPUT = 2


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "run"):
        parser.print_help()
        return EXIT_BAD_INPUT
    try:
        return args.run(args)
    except ToolsubError as exc:
        print(f"toolsub: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("toolsub: interrupted", file=sys.stderr)
        return 130


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="toolsub", description="Tool substitution with shape "
                                     "and material reasoning (dual neural networks).")
    commands = parser.add_subparsers(title="commands", metavar="COMMAND")

    data = commands.add_parser("data", help="fetch, verify and convert the released data",
                               description="Fill the data folder from a source and verify every "
                               "file's checksum; convert the released models to .npz.")
    data.add_argument("--source", help="folder or archive URL of the release (default: "
                      "$TOOLSUB_DATA_SOURCE, ../shared/toolsub-data, else the authors' repository)")
    data.add_argument("--dest", type=Path, help="data folder (default: $TOOLSUB_DATA_DIR or data/)")
    data.set_defaults(run=_run_data)

    esf = commands.add_parser("esf", help="ESF descriptors of PLY clouds, in the authors' CSV "
                              "layout", description="Compute PCL's ESF (640 floats) of each PLY "
                              "file and write Object,Feature1..Feature640. A file that fails is "
                              "reported and skipped; the exit code is then 2.")
    esf.add_argument("inputs", nargs="+", type=Path, metavar="FILE_OR_DIR",
                     help="PLY files, or folders whose *.ply files are taken (sorted)")
    esf.add_argument("-o", "--output", type=Path, required=True, help="CSV file to write")
    esf.add_argument("--seed", type=int, default=0, help="random seed of the point triples "
                     "(default 0; the same seed gives the same descriptors)")
    esf.add_argument("--jobs", type=int, default=-1, help="threads (default: all cores)")
    esf.set_defaults(run=_run_esf)
    return parser


def _run_esf(args) -> int:
    from toolsub.features.extract import extract_files, ply_files

    files = ply_files(args.inputs)
    result = extract_files(files, seed=args.seed, n_jobs=args.jobs, output=args.output,
                           progress=sys.stderr.isatty())
    if result.objects:
        print(f"wrote {args.output}: {len(result.objects)} descriptors")
    else:
        print(f"no descriptors computed: {args.output} not written", file=sys.stderr)
    for path, problem in result.failed:
        print(f"FAILED {path}: {problem}", file=sys.stderr)
    if result.failed:
        print(f"toolsub: error: {len(result.failed)} of {len(files)} files failed (listed above)",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    return 0


def _run_data(args) -> int:
    from toolsub import datasets

    if args.dest is None:
        return _fetch_and_convert(datasets.data_root(), args.source)
    with datasets.using_data_root(args.dest):
        return _fetch_and_convert(args.dest, args.source)


def _fetch_and_convert(dest: Path, source: str | None) -> int:
    from toolsub import fetch, published

    report = fetch.fetch(dest, source)
    for path, problem in report.repaired:
        print(f"repaired {dest / path}: {problem}")
    if report.copied:
        print(f"copied {len(report.copied)} files from {report.source}")
    for path, why in report.failed:
        print(f"FAILED {dest / path}: {why}", file=sys.stderr)
    if not report.ok:
        raise ToolsubError(f"{len(report.failed)} of {report.checked} files have no valid copy "
                           f"in {report.source}; the files listed above are missing or corrupt")
    converted = published.convert_all()
    print(f"{dest}: all {report.checked} files valid ({len(report.copied)} copied, "
          f"{len(report.repaired)} repaired); {len(converted)} released models converted")
    return 0


if __name__ == "__main__":
    sys.exit(main())
