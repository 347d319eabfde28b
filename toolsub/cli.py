"""The ``toolsub`` command.

    toolsub data [--source DIR_OR_URL] [--dest DIR]   fetch, verify and convert the released data
    toolsub data check [DIR]                         every problem of a data folder, at once
    toolsub data example DIR                         write a small made-up data set of one's own
    toolsub esf FILE_OR_DIR... [--seed N] [--jobs N] -o OUT.csv
                                                     ESF descriptors of PLY clouds, as a CSV
    toolsub rank --action A CLOUD_OR_DIR... [--spectra SCANS.csv] [--models published|DIR]
                 [--top K] [--format table|json|html] [-o OUT]
                                                     rank candidate objects for an action
    toolsub train --action A --suitable DIR... --unsuitable DIR... [--spectra SCANS.csv
                  --materials m1,m2] [--schedule fast|paper|scaled|quick] [--method NAME]
                  [--esf-draws K (with --method paper)] [--no-estimate]
                  [--pool DIR... | --no-pool] -o MODELS
                                                     add an action's tool model to a model set,
                                                     with a cross-validated estimate of it

Errors caused by input (a malformed file, missing data, an unknown action) print one line that
says what is wrong and what to do, and exit with code 2; there is no traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from pathlib import Path

from toolsub.errors import ToolsubError
from toolsub.io.limits import check_draws, check_seed
from toolsub.io.text import printable

EXIT_BAD_INPUT = 2


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "run"):
        parser.print_help()
        return EXIT_BAD_INPUT
    _safe_streams()
    try:
        # numpy's floating-point warnings are not the user's concern: the commands check
        # their inputs and say what is wrong in their own words. toolsub's own warnings
        # (a cloud stored too coarsely, say) are one line each.
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            warnings.showwarning = _show_warning
            return args.run(args)
    except ToolsubError as exc:
        for line in error_lines(exc, "toolsub"):
            _err(line)
        return EXIT_BAD_INPUT
    except UnicodeDecodeError as exc:  # a text file that is not text, read by a reader
        _err(f"toolsub: error: a file is not UTF-8 text ({exc.reason})")
        return EXIT_BAD_INPUT
    except BrokenPipeError:            # `toolsub rank ... | head -1`: the reader has gone
        _silence_stdout()
        return 0
    except OSError as exc:             # the last net: a file that could not be written or read
        where = printable(os.fsdecode(exc.filename)) if exc.filename is not None else "a file"
        _err(f"toolsub: error: {where}: {exc.strerror or exc}; check the path and its "
             f"permissions")
        return EXIT_BAD_INPUT
    except MemoryError:
        _err("toolsub: error: an input is too large for this machine's memory")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        _err("toolsub: interrupted")
        return 130


def error_lines(exc: ToolsubError, prefix: str) -> list[str]:
    """The lines a command prints for ``exc``: one per problem it lists, then its message."""
    return [*(f"{prefix}: {printable(str(source))}: {printable(str(problem))}"
              for source, problem in getattr(exc, "problems", ())),
            f"{prefix}: error: {printable(str(exc))}"]


def _safe_streams() -> None:
    """Standard output and error that never fail on a character they cannot encode (a file
    name that is not UTF-8, printed to a strict or ASCII terminal)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.reconfigure(errors="backslashreplace")
        except (AttributeError, ValueError, OSError):
            pass


def _err(line: str) -> None:
    try:
        print(line, file=sys.stderr)
    except (BrokenPipeError, ValueError):
        pass


def _out(text: str) -> None:
    """``text`` on standard output; a reader that has gone (``| head``) ends the output, not
    the command."""
    try:
        print(text)
        sys.stdout.flush()
    except BrokenPipeError:
        _silence_stdout()


def _silence_stdout() -> None:
    # Later writes (and the interpreter's flush at exit) go nowhere instead of failing.
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    _err(f"toolsub: warning: {printable(str(message))}")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="toolsub", description="Tool substitution with shape "
                                     "and material reasoning (dual neural networks).")
    commands = parser.add_subparsers(title="commands", metavar="COMMAND")

    data = commands.add_parser("data", help="fetch, verify and convert the released data; "
                               "`data check DIR`: every problem of a data folder",
                               description="Fill the data folder from a source and verify every "
                               "file's checksum; convert the released models to .npz. `toolsub "
                               "data check [DIR]` instead reads a data folder (yours or the "
                               "authors') as the experiments would and lists every problem, "
                               "with file, line and field; exit 2 if there is any.")
    data.add_argument("task", nargs="?", choices=["check", "example"],
                      help="check: list every problem of the data folder, write nothing; "
                      "example: write a small made-up data set (two new actions, four "
                      "materials: docs/own-data.md) into a new folder")
    data.add_argument("folder", nargs="?", type=Path,
                      help="with check: the data folder (default: $TOOLSUB_DATA_DIR or data/); "
                      "with example: the new folder")
    data.add_argument("--source", help="folder or archive URL of the release (default: "
                      "$TOOLSUB_DATA_SOURCE, ../shared/toolsub-data, else the authors' repository)")
    data.add_argument("--dest", type=Path, help="data folder (default: $TOOLSUB_DATA_DIR or data/)")
    data.add_argument("--sets", type=int, default=None, metavar="N",
                      help="with check: experiment 3's sets per action the real objects must "
                      "allow (default: $SETS, as the experiments read it, else the paper's 6)")
    data.add_argument("--set-size", type=int, default=None, metavar="K",
                      help="with check: objects per set (default: $SET_SIZE, else the paper's 10)")
    data.set_defaults(run=_run_data)

    esf = commands.add_parser("esf", help="ESF descriptors of PLY clouds, in the authors' CSV "
                              "layout", description="Compute PCL's ESF (640 floats) of each PLY "
                              "file and write Object,Feature1..Feature640. A file that fails is "
                              "reported and skipped; the exit code is then 2.")
    esf.add_argument("inputs", nargs="+", type=Path, metavar="FILE_OR_DIR",
                     help="PLY files, or folders whose *.ply files are taken (sorted)")
    esf.add_argument("-o", "--output", required=True, help="CSV file to write")
    esf.add_argument("--seed", type=_seed, default=0, help="random seed of the point triples "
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
    rank.add_argument("--spectra", type=Path, help="SCiO CSV export or a plain spectra table "
                      "(reading,<nm>,...: docs/own-data.md), one reading per candidate, "
                      "matched by name to the clouds' file stems")
    rank.add_argument("--models", default="published", help="'published' (the authors' "
                      "networks, from make data), 'toolsub' (the variant selected for real "
                      "objects, from make models) or a model-set folder from toolsub train")
    rank.add_argument("--top", type=int, help="show only the best K candidates")
    rank.add_argument("--format", choices=("table", "json", "html"), default="table")
    rank.add_argument("-o", "--output", help="write here instead of the terminal")
    rank.add_argument("--jobs", type=int, default=1, help="ESF threads (default 1)")
    rank.add_argument("--esf-draws", type=_draws, metavar="K", help="average K seeded ESF "
                      "draws per cloud (default: what the model set says; more draws, a "
                      "ranking that depends less on the draw, K times the ESF time)")
    rank.set_defaults(run=_run_rank)

    train = commands.add_parser(
        "train", help="train an action's tool model from folders of clouds",
        description="Fit the shape model of ACTION on the clouds of the --suitable and "
        "--unsuitable folders (by default the shape method of the variant make models ships; "
        "--method paper: the paper's dual network on ESF, cached on disk) and, with --spectra, "
        "the material network on the export's readings; add the action to the model set "
        "MODELS.")
    train.add_argument("--action", required=True, help="name of the action (new or known)")
    train.add_argument("--suitable", nargs="+", type=Path, metavar="DIR",
                       help="clouds (folders or files) of tools that suit the action")
    train.add_argument("--unsuitable", nargs="+", type=Path, metavar="DIR",
                       help="clouds of tools that do not")
    train.add_argument("--data", type=Path, metavar="DIR",
                       help="instead of --suitable, --unsuitable and --spectra: train from a "
                       "data set of one's own (its shape_labels.csv training rows for the "
                       "action, its material_labels.csv train readings, its actions.csv; "
                       "docs/own-data.md)")
    train.add_argument("--spectra", type=Path, help="SCiO export with a Material column")
    train.add_argument("--materials", help="comma-separated materials that suit the action "
                       "(default: its row of the action table)")
    train.add_argument("--schedule", default=None, help="the networks' schedule (the shape "
                       "network of --method paper and the material network): fast (default), "
                       "paper, scaled, or quick (a few epochs: checks in seconds that the data "
                       "goes through; not a model to rank with; the default when the "
                       "environment sets QUICK=1)")
    train.add_argument("--seed", type=_seed, default=0, help="random seed of the training "
                       "(0 to 2**32 - 1)")
    train.add_argument("--esf-draws", type=_draws, metavar="K", default=None,
                       help="with --method paper: average K seeded ESF draws per cloud, in "
                       "training and when the model scores (default: "
                       "toolsub.train.DEFAULT_ESF_DRAWS)")
    from toolsub.train import DEFAULT_METHOD

    train.add_argument("--method", metavar="NAME",
                       help="the registered shape method to train: its scorer, features and "
                       f"views (default: {DEFAULT_METHOD}, toolsub.train.DEFAULT_METHOD, "
                       "of the methods it trains the one the real-object study ranks first; "
                       "paper: the paper's dual "
                       "network on ESF; "
                       "shipped: the method of the model set make models wrote; for example "
                       "linear+cues); an unknown name lists the methods that can be trained")
    train.add_argument("--no-estimate", dest="estimate", action="store_false",
                       help="skip the cross-validated estimate of the new shape model (up to 5 "
                       "more fits, each as long as the training's)")
    train.add_argument("--pool", nargs="+", type=Path, metavar="DIR",
                       help="other shapes the estimate ranks held-out suitable clouds among "
                       "(folders or files; default: the data set's training clouds not given)")
    train.add_argument("--no-pool", dest="no_pool", action="store_true",
                       help="estimate against the given unsuitable clouds only")
    train.add_argument("-o", "--output", required=True, metavar="MODELS",
                       help="model-set folder (created, or extended)")
    train.set_defaults(run=_run_train)
    return parser


def _draws(text: str) -> int:
    """An argparse type: a number of ESF draws (:func:`toolsub.io.limits.check_draws`)."""
    return _whole_number_argument(text, check_draws, "draws")


def _seed(text: str) -> int:
    """An argparse type: a random seed (:func:`toolsub.io.limits.check_seed`)."""
    return _whole_number_argument(text, check_seed, "seed")


def _whole_number_argument(text: str, check, what: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    try:
        return check(value, what)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _load_models(spec: str):
    from toolsub import datasets, modelset, published
    from toolsub.errors import MissingDataError

    if spec == "published":
        return published.model_set()
    if spec == "toolsub":
        folder = datasets.toolsub_models_dir()
        if not (folder / "manifest.json").is_file():
            raise MissingDataError(f"{folder}: no model set there: run `make models` (it runs "
                                   f"`make real-objects` first) to write the variant "
                                   f"selected for real objects")
        return modelset.ModelSet.load(folder)
    return modelset.ModelSet.load(spec)


def _run_rank(args) -> int:
    from toolsub.io.files import check_output, ply_files
    from toolsub.substitution import load_candidates, rank

    files = ply_files(args.inputs)
    output = None
    if args.output is not None:
        inputs = files + ([args.spectra] if args.spectra is not None else []) + \
            _model_files(args.models)
        output = check_output(args.output, inputs=inputs)
    models = _load_models(args.models)
    loaded = load_candidates(files, args.spectra)
    ranking = rank(models, args.action, loaded, top=args.top, n_jobs=args.jobs,
                   models_name=args.models, esf_draws=args.esf_draws)
    text = {"table": ranking.to_table, "json": ranking.to_json,
            "html": ranking.to_html}[args.format]()
    if output is not None:
        _write_output(output, text)
        _err(f"wrote {printable(str(args.output))}: {len(ranking.rows())} candidates for "
             f"{printable(ranking.action)}")
    else:
        _out(text.rstrip("\n"))
    # Under the table (standard error, so the table stays a table): ties at the top and
    # how good the model is; the JSON and the page carry the same lines.
    for kind, line in ranking.summary():
        _err(f"toolsub: {kind}: {printable(line)}")
    for source, note in ranking.notes:
        _err(f"toolsub: note: {printable(source)}: {printable(note)}")
    for source, problem in ranking.problems:
        _err(f"toolsub: {printable(source)}: {printable(problem)}")
    if ranking.problems:
        _err(f"toolsub: {len(ranking.problems)} of "
             f"{len(ranking.problems) + len(loaded.candidates)} candidates could not be read "
             f"(listed above); the others are ranked")
        return EXIT_BAD_INPUT
    return 0


def _model_files(spec: str) -> list[Path]:
    """The files of the model set ``spec`` names (an output must not overwrite them)."""
    from toolsub import datasets

    folder = datasets.published_dir() if spec == "published" else Path(spec)
    try:
        return [p for p in folder.iterdir() if p.is_file()] if folder.is_dir() else []
    except OSError:
        return []


def _run_train(args) -> int:
    from toolsub.train import (DATA_SET_POOL, DEFAULT_METHOD, QUICK, SHIPPED,
                               check_esf_draws_for, default_schedule, shipped_method,
                               train_action)

    from toolsub import datasets
    from toolsub.train import data_set_inputs

    materials = args.materials.split(",") if args.materials is not None else None
    # Before --method shipped is read: a refusal that does not need the shipped set.
    check_esf_draws_for(args.method or DEFAULT_METHOD, args.esf_draws)
    if args.no_pool and args.pool:
        raise ToolsubError("--pool names the other shapes and --no-pool asks for none: give "
                           "one or the other")
    if args.pool and not args.estimate:
        raise ToolsubError("--pool is the estimate's, and --no-estimate skips it: give one or "
                           "the other")
    pool = None if args.no_pool else args.pool if args.pool else DATA_SET_POOL
    if args.method == SHIPPED:
        # The shipped set is the repository's (data/toolsub-models), not a --data set's.
        args.method = shipped_method()
    schedule = default_schedule() if args.schedule is None else args.schedule
    options = dict(materials=materials, schedule=schedule, seed=args.seed, pool=pool,
                   progress=sys.stderr.isatty(), estimate=args.estimate, method=args.method,
                   esf_draws=args.esf_draws)
    if args.data is not None:
        if args.suitable or args.unsuitable or args.spectra:
            raise ToolsubError("--data takes the clouds and readings from the data set: give "
                               "it without --suitable, --unsuitable and --spectra")
        if not args.data.is_dir():
            raise ToolsubError(f"--data {printable(str(args.data))}: no such folder")
        with datasets.using_data_root(args.data):
            suitable, unsuitable, more = data_set_inputs(args.action)
            model = train_action(args.action, suitable, unsuitable, args.output, **more,
                                 **options)
    else:
        if not args.suitable or not args.unsuitable:
            raise ToolsubError("give --suitable and --unsuitable (folders of clouds), or "
                               "--data DIR (a data set of one's own)")
        model = train_action(args.action, args.suitable, args.unsuitable, args.output,
                             spectra=args.spectra, **options)
    quick = [m for m in ("shape", "material") if getattr(model, m) is not None and
             getattr(model, m).training_data.get("schedule") == QUICK]
    if quick and args.schedule is None:
        _err(f"toolsub: note: QUICK is set: the {' and '.join(quick)} network trained with the "
             f"quick schedule (a few epochs, not a model to rank with); unset QUICK or give "
             f"--schedule fast for one")
    parts = " and ".join(m for m in ("shape", "material") if getattr(model, m) is not None)
    _out(f"trained {model.action!r} ({parts}); model set {printable(str(args.output))} now has "
         f"{', '.join(_load_models(str(args.output)).actions)}")
    # Said after the save succeeded, so a failed save stays a one-line error.
    for line in _estimate_lines(model):
        _out(line)
    for line in _estimate_warnings(model):
        _err(f"toolsub: warning: {line}")
    return 0


def _estimate_lines(model) -> list[str]:
    """The estimate of each modality of a trained ``model``, one sentence each."""
    from toolsub.estimate import ESTIMATE_KEY, summary_line

    lines = []
    for modality in ("shape", "material"):
        part = getattr(model, modality)
        if part is not None:
            line = summary_line(part.training_data.get(ESTIMATE_KEY), modality)
            lines += [f"estimate: {line}"] if line else []
    return lines


def _estimate_warnings(model) -> list[str]:
    """One warning per modality whose estimate is weak or could not be made."""
    from toolsub.estimate import ESTIMATE_KEY, warning_line

    found = []
    for modality in ("shape", "material"):
        part = getattr(model, modality)
        if part is not None:
            line = warning_line(part.training_data.get(ESTIMATE_KEY), modality, model.action)
            found += [line] if line else []
    return found


def _write_output(path: Path, text: str) -> None:
    from toolsub.io.files import write_atomically

    try:
        write_atomically(path, text.encode("utf-8", "backslashreplace"))
    except OSError as exc:
        raise ToolsubError(f"{printable(str(path))}: cannot write ({exc.strerror or exc})") \
            from None


def _without_path(path: str, problem: str) -> str:
    """A reader's message without the file name it starts with (printed before it)."""
    for lead in (f"{path}: ", f"{path}, "):
        if problem.startswith(lead):
            return problem[len(lead):] if lead.endswith(": ") else problem[len(path) + 2:]
    return problem


def _run_esf(args) -> int:
    from toolsub.features.extract import extract_files
    from toolsub.io.files import check_output, ply_files

    files = ply_files(args.inputs)
    output = check_output(args.output, inputs=files)
    # A name that is not UTF-8 cannot be written into the CSV's Object column: reported like
    # any other bad file, and the others are described.
    named = [f for f in files if _utf8(f.name)]
    unnamed = [(str(f), "the file name is not valid UTF-8, so it cannot be written into the "
                        "CSV; rename the file") for f in files if not _utf8(f.name)]
    try:
        result = extract_files(named, seed=args.seed, n_jobs=args.jobs, output=output,
                               progress=sys.stderr.isatty())
    except OSError as exc:
        raise ToolsubError(f"{printable(str(output))}: cannot write "
                           f"({exc.strerror or exc})") from None
    failed = unnamed + list(result.failed)
    for path, problem in failed:
        _err(f"toolsub: {printable(path)}: {printable(_without_path(path, problem))}")
    if result.objects:
        _out(f"wrote {printable(str(output))}: {len(result.objects)} descriptors")
    if failed:
        kept = f"{printable(str(output))} holds the other {len(result.objects)}" \
            if result.objects else f"{printable(str(output))} not written"
        _err(f"toolsub: {len(failed)} of {len(files)} files failed (listed above); {kept}")
        return EXIT_BAD_INPUT
    return 0


def _utf8(name: str) -> bool:
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def _run_data(args) -> int:
    from toolsub import datasets

    if args.task == "check":
        from toolsub.datacheck import check_data_folder
        from toolsub.environment import set_plan, whole_number

        # The experiments' SETS and SET_SIZE, unless the options say otherwise: the check
        # then asks of the real objects what `make exp3` will.
        plan = set_plan(*(given if given is not None else whole_number(os.environ, name, None)
                          for given, name in ((args.sets, "SETS"),
                                              (args.set_size, "SET_SIZE"))),
                        names=("--sets" if args.sets is not None else "SETS",
                               "--set-size" if args.set_size is not None else "SET_SIZE"))
        report = check_data_folder(args.folder or args.dest or datasets.data_root(), plan)
        for line in report.text().splitlines():
            _out(printable(line))
        return 0 if report.ok else EXIT_BAD_INPUT
    if args.task == "example":
        from toolsub.example_dataset import write_example_dataset

        if args.folder is None:
            raise ToolsubError("toolsub data example: name the new folder to write the example "
                               "data set into (toolsub data example mine)")
        root = write_example_dataset(args.folder)
        _out(f"wrote the example data set into {printable(str(root))}; check it with "
             f"`toolsub data check {printable(str(root))}` (docs/own-data.md)")
        return 0

    if args.dest is not None and args.dest.exists() and not args.dest.is_dir():
        raise ToolsubError(f"--dest {args.dest}: is a file, not a folder")
    if args.dest is None:
        return _fetch_and_convert(datasets.data_root(), args.source)
    with datasets.using_data_root(args.dest):
        return _fetch_and_convert(args.dest, args.source)


def _fetch_and_convert(dest: Path, source: str | None) -> int:
    from toolsub import datasets, fetch, published

    try:
        report = fetch.fetch(dest, source)
    except OSError as exc:
        where = printable(os.fsdecode(exc.filename)) if exc.filename is not None else str(dest)
        raise ToolsubError(f"{where}: cannot write the data ({exc.strerror or exc}); make "
                           f"{printable(str(dest))} writable and run again") from None
    for path, problem in report.repaired:
        _out(f"repaired {printable(str(dest / path))}: {problem}")
    if 0 < len(report.copied) <= 20:  # a few: name them (restored after a deletion, say)
        for path in report.copied:
            _out(f"fetched {printable(str(dest / path))} (it was missing)")
    elif report.copied:
        _out(f"copied {len(report.copied)} files from {printable(str(report.source))}")
    for path, why in report.failed:
        _err(f"toolsub: {printable(str(dest / path))}: {printable(why)}")
    if not report.ok:
        raise ToolsubError(f"{len(report.failed)} of {report.checked} files have no valid copy "
                           f"in {report.source}; the files listed above are missing or corrupt")
    try:
        converted = published.convert_all()
    except OSError as exc:
        folder = datasets.published_dir()
        raise ToolsubError(f"{printable(str(folder))}: cannot write the converted models "
                           f"({exc.strerror or exc}); make the folder writable and run "
                           f"`toolsub data` again") from None
    _out(f"{printable(str(dest))}: all {report.checked} files valid ({len(report.copied)} "
         f"copied, {len(report.repaired)} repaired); {len(converted)} released models converted")
    return 0


if __name__ == "__main__":
    sys.exit(main())
