"""The ``toolsub`` command.

    toolsub data [--source DIR_OR_URL] [--dest DIR]   fetch, verify and convert the released data
    toolsub esf FILE_OR_DIR... [--seed N] [--jobs N] -o OUT.csv
                                                     ESF descriptors of PLY clouds, as a CSV
    toolsub rank --action A CLOUD_OR_DIR... [--spectra SCANS.csv] [--models published|DIR]
                 [--top K] [--format table|json|html] [-o OUT]
                                                     rank candidate objects for an action
    toolsub train --action A --suitable DIR... --unsuitable DIR... [--spectra SCANS.csv
                  --materials m1,m2] [--schedule fast|paper] -o MODELS
                                                     add an action's tool model to a model set

Errors caused by input (a malformed file, missing data, an unknown action) print one line that
says what is wrong and what to do, and exit with code 2; there is no traceback.
"""

from __future__ import annotations

import argparse
import sys
import warnings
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
        # numpy's floating-point warnings are not the user's concern: the commands check
        # their inputs and say what is wrong in their own words.
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return args.run(args)
    except ToolsubError as exc:
        print(f"toolsub: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except UnicodeDecodeError as exc:  # a text file that is not text, read by a reader
        print(f"toolsub: error: a file is not UTF-8 text ({exc.reason})", file=sys.stderr)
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

    rank = commands.add_parser(
        "rank", help="rank candidate objects for an action",
        description="Score each candidate's shape (its PLY cloud) and material (its reading "
        "in a SCiO export, matched by the cloud file's stem) for ACTION and print the "
        "ranking. A cloud that cannot be read is reported and the others ranked (exit code "
        "2); a candidate without a reading is ranked on shape alone.")
    rank.add_argument("inputs", nargs="+", type=Path, metavar="CLOUD_OR_DIR",
                      help="PLY files, or folders whose *.ply files are taken")
    rank.add_argument("--action", required=True, help="the action to substitute a tool for")
    rank.add_argument("--spectra", type=Path, help="SCiO CSV export, one reading per candidate")
    rank.add_argument("--models", default="published", help="'published' (the authors' "
                      "networks, from make data) or a model-set folder from toolsub train")
    rank.add_argument("--top", type=int, help="show only the best K candidates")
    rank.add_argument("--format", choices=("table", "json", "html"), default="table")
    rank.add_argument("-o", "--output", type=Path, help="write here instead of the terminal")
    rank.add_argument("--jobs", type=int, default=1, help="ESF threads (default 1)")
    rank.add_argument("--esf-draws", type=_draws, metavar="K", help="average K seeded ESF "
                      "draws per cloud (default: what the model set says; more draws, a "
                      "ranking that depends less on the draw, K times the ESF time)")
    rank.set_defaults(run=_run_rank)

    train = commands.add_parser(
        "train", help="train an action's tool model from folders of clouds",
        description="Fit the shape dual network of ACTION on the clouds of the --suitable and "
        "--unsuitable folders (ESF cached on disk) and, with --spectra, the material network "
        "on the export's readings; add the action to the model set MODELS.")
    train.add_argument("--action", required=True, help="name of the action (new or known)")
    train.add_argument("--suitable", nargs="+", type=Path, required=True, metavar="DIR",
                       help="clouds (folders or files) of tools that suit the action")
    train.add_argument("--unsuitable", nargs="+", type=Path, required=True, metavar="DIR",
                       help="clouds of tools that do not")
    train.add_argument("--spectra", type=Path, help="SCiO export with a Material column")
    train.add_argument("--materials", help="comma-separated materials that suit the action "
                       "(default: its row of the action table)")
    train.add_argument("--schedule", default="fast", help="fast (default) or paper")
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--esf-draws", type=_draws, metavar="K", default=None,
                       help="average K seeded ESF draws per cloud, in training and when the "
                       "model scores (default: toolsub.train.DEFAULT_ESF_DRAWS)")
    train.add_argument("-o", "--output", type=Path, required=True, metavar="MODELS",
                       help="model-set folder (created, or extended)")
    train.set_defaults(run=_run_train)
    return parser


def _draws(text: str) -> int:
    """An argparse type: a number of ESF draws, 1 to 1000."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if not 1 <= value <= 1000:
        raise argparse.ArgumentTypeError(f"{value}: give 1 to 1000 draws")
    return value


def _load_models(spec: str):
    from toolsub import modelset, published

    return published.model_set() if spec == "published" else modelset.ModelSet.load(spec)


def _run_rank(args) -> int:
    from toolsub.substitution import load_candidates, rank

    models = _load_models(args.models)
    loaded = load_candidates(args.inputs, args.spectra)
    ranking = rank(models, args.action, loaded, top=args.top, n_jobs=args.jobs,
                   models_name=args.models, esf_draws=args.esf_draws)
    text = {"table": ranking.to_table, "json": ranking.to_json,
            "html": ranking.to_html}[args.format]()
    if args.output is not None:
        _write_output(args.output, text)
        print(f"wrote {args.output}: {len(ranking.rows())} candidates for {ranking.action}",
              file=sys.stderr)
    else:
        print(text.rstrip("\n"))
    for source, note in ranking.notes:
        print(f"toolsub: note: {source}: {note}", file=sys.stderr)
    for source, problem in ranking.problems:
        print(f"toolsub: {source}: {problem}", file=sys.stderr)
    if ranking.problems:
        print(f"toolsub: {len(ranking.problems)} of "
              f"{len(ranking.problems) + len(loaded.candidates)} candidates could not be read "
              f"(listed above); the others are ranked", file=sys.stderr)
        return EXIT_BAD_INPUT
    return 0


def _run_train(args) -> int:
    from toolsub.train import train_action

    materials = args.materials.split(",") if args.materials else None
    model = train_action(args.action, args.suitable, args.unsuitable, args.output,
                         spectra=args.spectra, materials=materials, schedule=args.schedule,
                         seed=args.seed, progress=sys.stderr.isatty(),
                         **({"esf_draws": args.esf_draws} if args.esf_draws else {}))
    parts = " and ".join(m for m in ("shape", "material") if getattr(model, m) is not None)
    print(f"trained {model.action!r} ({parts}); model set {args.output} now has "
          f"{', '.join(_load_models(str(args.output)).actions)}")
    return 0


def _write_output(path: Path, text: str) -> None:
    from toolsub.io.files import check_output, write_atomically

    check_output(path)
    try:
        write_atomically(path, text.encode("utf-8"))
    except OSError as exc:
        raise ToolsubError(f"{path}: cannot write ({exc.strerror or exc})") from None


def _run_esf(args) -> int:
    from toolsub.features.extract import extract_files, ply_files
    from toolsub.io.files import check_output

    output = check_output(args.output)
    files = ply_files(args.inputs)
    result = extract_files(files, seed=args.seed, n_jobs=args.jobs, output=output,
                           progress=sys.stderr.isatty())
    for path, problem in result.failed:
        print(f"toolsub: {path}: {problem}", file=sys.stderr)
    if result.objects:
        print(f"wrote {output}: {len(result.objects)} descriptors")
    if result.failed:
        kept = f"{output} holds the other {len(result.objects)}" if result.objects \
            else f"{output} not written"
        print(f"toolsub: {len(result.failed)} of {len(files)} files failed (listed above); "
              f"{kept}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return 0


def _run_data(args) -> int:
    from toolsub import datasets

    if args.dest is not None and args.dest.exists() and not args.dest.is_dir():
        raise ToolsubError(f"--dest {args.dest}: is a file, not a folder")
    if args.dest is None:
        return _fetch_and_convert(datasets.data_root(), args.source)
    with datasets.using_data_root(args.dest):
        return _fetch_and_convert(args.dest, args.source)


def _fetch_and_convert(dest: Path, source: str | None) -> int:
    from toolsub import fetch, published

    report = fetch.fetch(dest, source)
    for path, problem in report.repaired:
        print(f"repaired {dest / path}: {problem}")
    if 0 < len(report.copied) <= 20:  # a few: name them (restored after a deletion, say)
        for path in report.copied:
            print(f"fetched {dest / path} (it was missing)")
    elif report.copied:
        print(f"copied {len(report.copied)} files from {report.source}")
    for path, why in report.failed:
        print(f"toolsub: {dest / path}: {why}", file=sys.stderr)
    if not report.ok:
        raise ToolsubError(f"{len(report.failed)} of {report.checked} files have no valid copy "
                           f"in {report.source}; the files listed above are missing or corrupt")
    converted = published.convert_all()
    print(f"{dest}: all {report.checked} files valid ({len(report.copied)} copied, "
          f"{len(report.repaired)} repaired); {len(converted)} released models converted")
    return 0


if __name__ == "__main__":
    sys.exit(main())
