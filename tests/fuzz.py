"""A fuzz harness for every reader, loader and command that takes a file.

    python tests/fuzz.py --seconds 600          # make fuzz: the long run
    python tests/fuzz.py --seconds 30 --seed 1  # what the tests run (CI-sized)

Each *target* takes the bytes of one file (a PLY cloud, a SCiO export, an ESF table, a scaler
pickle, a saved scorer, a model-set manifest) or runs a command on it (`toolsub esf`,
`toolsub rank`). Inputs are the seed files, mutated by a seeded byte mutator: bit flips, cut,
doubled and inserted chunks, numbers replaced by extremes, and tokens that readers trip on
(``end_header`` in a comment, a stray CR, a quote). The rules checked for every input:

* only :class:`~toolsub.errors.ToolsubError` (``DataFormatError``) escapes a reader, and a
  command returns 0 or 2 and never leaves a ``.part`` file;
* no input takes more than ``--max-seconds`` (default 5);
* memory stays bounded: the run has an address-space limit (``--max-memory-mb``, default
  2048), so an attempt to allocate what a file merely announces fails the run; each input's
  own peak resident memory is measured (the peak is reset before it) and must stay under
  1 GB; the worst input's memory and time are reported.

Beside the mutated files, *semantic generators* (the ``gen_*`` targets, issue 19) build whole
scenarios of one class each from 8 seeded bytes: an output that is an input, clouds far from
the origin, wrong element counts, valid meshes and long headers, SCiO exports without their
type row or with a NaN resolution, train's argument and input checks, file names that are not
UTF-8 or hold control characters, outputs that cannot be written, a closed pipe, hostile model
sets (deep JSON, Infinity, huge numbers, FIFOs, links outside the set, too many draws, members
that inflate too far), header and face loads, large ASCII clouds and exports, sparse files.
Each checks its class's own rule (no input overwritten, no silent wrong answer, one line per
message, no raw control character on the terminal). Those building large inputs run once in
``BIG_EVERY`` rounds.

The generators of issue 39 start from a copy of the example data set (``toolsub data example``,
written once per process) and check a data set of one's own: a table made hostile byte by byte
or replaced by a FIFO, folder, dangling link, device or oversized file
(``gen_hostile_table_bytes``: one problem per bad line or file, with file and line, no hang, no
false problem elsewhere); independent problems planted across the files, often on one reading
in two of them (``gen_every_problem_listed``: each listed once, none hidden, none false); names
that break the one name rule in every table's name columns (``gen_name_rule``: refused with
file, line and field, and an experiment or ``train --data`` on them stops writing nothing);
outputs that must stay inside what was named (``gen_outputs_stay_inside``,
``gen_model_set_kept``: a climbing action name, ``train -o`` a folder of other files or a model
set holding a user's files, ``data example`` on a full disk, HOME left empty); formula-like
names in results' CSVs (``gen_formula_names``).

An input that breaks a rule is written to ``tests/fuzz_corpus/<target>/<sha>.bin``; the files
there are replayed by ``tests/test_fuzz.py`` as regression tests, and commited with the fix.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import json
import os
import random
import re
import resource
import shutil
import stat
import sys
import tempfile
import time
import traceback
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
CORPUS = HERE / "fuzz_corpus"

from factories import joblib_scaler_bytes, scio_text, write_ply  # noqa: E402

from toolsub.errors import ToolsubError  # noqa: E402

#: With --keep-last, each input is written here before it runs (to find what crashed).
LAST_INPUT: Path | None = None

EXTREMES = [b"0", b"-1", b"4294967295", b"18446744073709551616", b"1e309", b"nan", b"-0",
            b"2147483648", b"99999999999"]
TOKENS = [b"end_header", b"\r", b"\n", b'"', b",", b"\x00", b"comment end_header\n",
          b"element vertex 99999999\n", b"property list uint int v\n", b"property float x\n",
          b"\xff\xfe", b"+AF8-"]


# --- seeds -------------------------------------------------------------------------------------

def seed_files(folder: Path) -> dict[str, list[bytes]]:
    """Seed inputs per target, made here (no data needed)."""
    from toolsub.models import SuperquadricNeighbourVoteScorer

    rng = np.random.default_rng(0)
    cloud = rng.normal(size=(40, 3)).astype(np.float32)
    plys = []
    for fmt in ("ascii", "binary_little_endian", "binary_big_endian"):
        path = write_ply(folder / f"seed_{fmt}.ply", cloud, fmt=fmt, camera=True,
                         faces=[[0, 1, 2], [1, 2, 3]])
        plys.append(path.read_bytes())
    scio = scio_text(["a", "b"], ["wood", "foam"], rng.uniform(0, 1, (2, 331))).encode()
    names = [f"obj_{i}.ply" for i in range(3)]
    esf_rows = "Object,Label," + ",".join(f"Feature{i}" for i in range(1, 6)) + "\n" + \
        "".join(f"{n},{i % 2}," + ",".join(f"{v:.6f}" for v in rng.uniform(size=5)) + "\n"
                for i, n in enumerate(names))
    scorer = SuperquadricNeighbourVoteScorer(k=2).fit(rng.normal(size=(6, 4)), np.arange(6) % 2)
    scorer.save(folder / "seed.npz")
    var = rng.uniform(0.5, 2, 6)
    scaler = joblib_scaler_bytes({"with_mean": True, "with_std": True, "copy": True,
                                  "mean_": rng.normal(size=6), "var_": var,
                                  "scale_": np.sqrt(var), "n_samples_seen_": np.int64(42)})
    return {"ply": plys, "scio": [scio], "esf_csv": [esf_rows.encode()], "scaler": [scaler],
            "pickle": [pickle_seed()], "npz": [(folder / "seed.npz").read_bytes()],
            "cli_esf": plys, "cli_rank_cloud": plys[:2], "cli_rank_spectra": [scio]}


def pickle_seed() -> bytes:
    import pickle

    return pickle.dumps([np.arange(6.0).reshape(2, 3), ["a", "b"], {"k": 1}], protocol=2)


# --- the mutator -------------------------------------------------------------------------------

def mutate(data: bytes, rng: random.Random) -> bytes:
    """One to four seeded edits of ``data``."""
    out = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        op = rng.randrange(7)
        if not out:
            out = bytearray(rng.choice(TOKENS))
            continue
        i = rng.randrange(len(out))
        if op == 0:                                     # flip bits
            out[i] ^= 1 << rng.randrange(8)
        elif op == 1:                                   # cut a chunk
            del out[i:i + rng.randint(1, max(1, len(out) // 8))]
        elif op == 2:                                   # double a chunk
            j = min(len(out), i + rng.randint(1, 64))
            out[i:i] = out[i:j] * rng.randint(1, 4)
        elif op == 3:                                   # truncate
            del out[i:]
        elif op == 4:                                   # a number becomes an extreme
            numbers = list(re.finditer(rb"-?\d+(\.\d+)?", bytes(out[:4096])))
            if numbers:
                m = rng.choice(numbers)
                out[m.start():m.end()] = rng.choice(EXTREMES)
        elif op == 5:                                   # a token readers trip on
            out[i:i] = rng.choice(TOKENS)
        else:                                           # random bytes
            out[i:i] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 16)))
    return bytes(out)


# --- the targets -------------------------------------------------------------------------------

def _reader(function, suffix):
    def target(data: bytes, tmp: Path) -> None:
        path = tmp / f"input{suffix}"
        path.write_bytes(data)
        function(path)
    return target


def _esf_csv(path):
    from toolsub.io.esf_csv import read_esf_csv

    read_esf_csv(path, n_features=None)


def _scorer(path):
    from toolsub.models import load_scorer

    load_scorer(path).score(np.zeros((2, 4)))


def _command(args_of, suffix):
    from toolsub.cli import main

    def target(data: bytes, tmp: Path) -> None:
        path = tmp / f"input{suffix}"
        path.write_bytes(data)
        with redirect_stdout(io.StringIO()), redirect_stderr(io.StringIO()):
            code = main(args_of(path, tmp))
        if code not in (0, 2):
            raise AssertionError(f"exit code {code}")
        leftovers = [p.name for p in tmp.rglob("*.part")]
        if leftovers:
            raise AssertionError(f"half-written files left: {leftovers}")
    return target


def targets(models: Path, good_cloud: Path, good_scans: Path) -> dict:
    from toolsub.io.legacy import read_legacy_pickle, read_legacy_scaler
    from toolsub.io.ply import read_points
    from toolsub.io.scio import read_scio

    return {
        "ply": _reader(read_points, ".ply"),
        "scio": _reader(read_scio, ".csv"),
        "esf_csv": _reader(_esf_csv, ".csv"),
        "scaler": _reader(read_legacy_scaler, ".save"),
        "pickle": _reader(read_legacy_pickle, ".pkl"),
        "npz": _reader(_scorer, ".npz"),
        "cli_esf": _command(lambda p, t: ["esf", str(p), "-o", str(t / "out.csv")], ".ply"),
        "cli_rank_cloud": _command(lambda p, t: [
            "rank", "--action", "stir", "--models", str(models), str(p), str(good_cloud),
            "--spectra", str(good_scans), "--format", "json", "-o", str(t / "r.json")], ".ply"),
        "cli_rank_spectra": _command(lambda p, t: [
            "rank", "--action", "stir", "--models", str(models), str(good_cloud),
            "--spectra", str(p)], ".csv"),
        **semantic_targets(models),
    }


def tiny_model_set(folder: Path) -> Path:
    """A model set whose "stir" tool model needs no training (nearest-neighbour scorers)."""
    from toolsub.features.steps import SCIO_WAVELENGTHS, DerivativeStep, EsfStep, Features
    from toolsub.models import SuperquadricNeighbourVoteScorer
    from toolsub.modelset import ModelSet
    from toolsub.toolmodel import ModalityModel, ToolModel

    rng = np.random.default_rng(1)
    shape = SuperquadricNeighbourVoteScorer(k=1).fit(Features("esf", rng.uniform(size=(4, 640))),
                                        np.array([1, 1, 0, 0]))
    material = SuperquadricNeighbourVoteScorer(k=1).fit(
        Features("spectrum-derivative", rng.normal(size=(4, 331))), np.array([1, 0, 1, 0]))
    model = ToolModel("stir", ModalityModel(shape, EsfStep()),
                      ModalityModel(material, DerivativeStep(SCIO_WAVELENGTHS)))
    return ModelSet([model]).save(folder)


# --- semantic generators (issue 19): one per class of hostile input ---------------------------
#
# A byte mutator does not reach these: each generator builds, from the 8 bytes of its input (a
# seed, so that a recorded case replays), a whole scenario of one class (files, folders, links,
# arguments) and checks that class's rule, raising AssertionError when it is broken. Bad input
# must still end in a ToolsubError or exit code 2; what is checked on top is what the class is
# about: no input overwritten, no silent wrong answer, one line per message, no raw control
# characters on the terminal.

def _rng(data: bytes) -> random.Random:
    return random.Random(int.from_bytes(hashlib.sha256(data).digest()[:8], "little"))


def _cli(argv, stdout=None) -> tuple[int, str, str]:
    """Run the command in this process; its exit code, stdout, stderr (checked for the rules
    every command keeps)."""
    from toolsub.cli import main

    out, err = stdout or io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:            # argparse: a usage error
            code = exc.code
    text = err.getvalue()
    if code not in (0, 2):
        raise AssertionError(f"exit code {code}: {text[-500:]}")
    if "Traceback" in text:
        raise AssertionError(f"a traceback: {text[-500:]}")
    for line in text.splitlines():
        if any(ord(c) < 32 and c != "\t" or c == "\x7f" for c in line):
            raise AssertionError(f"a raw control character on the terminal: {line!r}")
    printed = out.getvalue() if hasattr(out, "getvalue") else ""
    if any(ord(c) < 32 and c not in "\n\t" for c in printed):
        raise AssertionError(f"a raw control character on stdout: {printed[:200]!r}")
    return code, printed, text


def _no_parts(folder: Path) -> None:
    left = [p.name for p in folder.rglob("*.part")]
    if left:
        raise AssertionError(f"half-written files left: {left}")


def _cloud(path: Path, rng: random.Random, n: int | None = None, fmt: str | None = None,
           **kw) -> Path:
    n = n or rng.randint(20, 300)
    points = np.random.default_rng(rng.randrange(2 ** 32)).normal(size=(n, 3)) * \
        [rng.uniform(0.5, 3), 1, rng.uniform(0.2, 1)]
    return write_ply(path, points.astype(np.float32), fmt=fmt or rng.choice(
        ["ascii", "binary_little_endian", "binary_big_endian"]), **kw)


def _must_read(function, *args, **kwargs):
    """``function(*args)`` on a valid input: a refusal breaks the rule."""
    try:
        return function(*args, **kwargs)
    except ToolsubError as exc:
        raise AssertionError(f"a valid input refused: {exc}") from None


def _expect_refusal(function, *args, **kwargs) -> str:
    from toolsub.errors import ToolsubError

    try:
        function(*args, **kwargs)
    except ToolsubError as exc:
        return str(exc)
    raise AssertionError("accepted an input it must refuse")


def gen_output_is_input(data: bytes, tmp: Path, ctx: dict) -> None:
    rng = _rng(data)
    a, b = _cloud(tmp / "a.ply", rng), _cloud(tmp / "b.ply", rng)
    before = a.read_bytes()
    how = rng.choice(["same", "symlink", "hardlink", "dotted"])
    out = {"same": a, "dotted": tmp / "." / "a.ply"}.get(how, tmp / "o.ply")
    if how == "symlink":
        out.symlink_to(a)
    elif how == "hardlink":
        os.link(a, out)
    if rng.random() < 0.5:
        argv = ["esf", a, b, "-o", out]
    else:
        argv = ["rank", "--action", "stir", "--models", ctx["models"], a, b, "-o", out]
    code, _, err = _cli(argv)
    if code != 2 or "is also an input" not in err or a.read_bytes() != before:
        raise AssertionError(f"an output that is an input ({how}) was not refused: {err!r}")


def gen_far_cloud(data: bytes, tmp: Path, ctx: dict) -> None:
    import warnings

    from toolsub.io.ply import PrecisionWarning, read_points

    rng = _rng(data)
    size = 10 ** rng.uniform(-2, 2)
    offset = np.array([rng.choice([-1, 1]) * 10 ** rng.uniform(0, 9) for _ in range(3)])
    truth = np.random.default_rng(rng.randrange(2 ** 32)).uniform(0, size, (200, 3))
    dtype = rng.choice(["f8", "f4"])
    fmt = rng.choice(["binary_little_endian", "binary_big_endian", "ascii"])
    path = write_ply(tmp / "far.ply", truth + offset, fmt=fmt, dtype=dtype)
    # The file's own numbers: what a perfect reader would return (up to centring).
    written = (truth + offset).astype(dtype).astype(np.float64) if fmt != "ascii" else \
        truth + offset
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            points = read_points(path).astype(np.float64)
        except ToolsubError as exc:
            if "from the origin" not in str(exc):
                raise AssertionError(f"a far cloud refused for another reason: {exc}") from None
            return
    warned = any(issubclass(w.category, PrecisionWarning) for w in caught)
    extent = np.ptp(written, axis=0).max()
    centred = written - (written.min(0) + written.max(0)) / 2
    error = min(np.abs(points - written).max(), np.abs(points - centred).max())
    if error > 1e-4 * extent and not warned:
        raise AssertionError(f"{error:.3g} error on a cloud of size {extent:.3g} at "
                             f"{np.abs(offset).max():.3g}, no warning")


def gen_count_mismatch(data: bytes, tmp: Path, ctx: dict) -> None:
    from toolsub.io.ply import read_points

    rng = _rng(data)
    n = rng.randint(5, 200)
    points = np.random.default_rng(rng.randrange(2 ** 32)).normal(size=(n, 3))
    announce = n + rng.choice([-1, 1]) * rng.randint(1, min(4, n - 1))
    fmt = rng.choice(["ascii", "binary_little_endian", "binary_big_endian"])
    # Binary faces after a wrong vertex count can happen to parse as a complete face element
    # (then the file is a valid PLY of other points: no reader can tell); ASCII records are
    # lines, so there any wrong count is seen.
    faces = [list(range(rng.randint(3, 5))) for _ in range(rng.randint(0, 5))] \
        if fmt == "ascii" and rng.random() < 0.5 else None
    path = write_ply(tmp / "count.ply", points, fmt=fmt, announce=announce, faces=faces,
                     camera=rng.random() < 0.3)
    try:
        got = read_points(path)
    except ToolsubError:
        return
    raise AssertionError(f"element vertex {announce} over a body of {n}: read {len(got)} points")


def gen_valid_meshes(data: bytes, tmp: Path, ctx: dict) -> None:
    from toolsub.io.ply import read_points

    rng = _rng(data)
    n = rng.randint(4, 100)
    points = np.random.default_rng(rng.randrange(2 ** 32)).normal(size=(n, 3)).astype(np.float32)
    faces = [[rng.randrange(n) for _ in range(rng.choice([3, 4, 4, 5, 8]))]
             for _ in range(rng.randint(1, 300))]
    fmt = rng.choice(["ascii", "binary_little_endian", "binary_big_endian"])
    path = write_ply(tmp / "mesh.ply", points, fmt=fmt, faces=faces, camera=rng.random() < 0.5)
    raw = path.read_bytes()
    if rng.random() < 0.3:   # a long history of comments (over the old 1 MiB)
        comments = b"".join(b"comment step %d of a long history\n" % i
                            for i in range(rng.randint(1000, 60_000)))
        raw = raw.replace(b"comment made by the tests\n", comments, 1)
    path.write_bytes(raw)
    got = _must_read(read_points, path)
    if got.shape != points.shape or np.abs(got - points).max() > 1e-5:
        raise AssertionError("a valid mesh read wrongly")


def gen_scio_semantics(data: bytes, tmp: Path, ctx: dict) -> None:
    from toolsub.io.scio import read_scio

    rng = _rng(data)
    n = rng.randint(1, 6)
    text = scio_text([f"o{i}" for i in range(n)], ["wood"] * n,
                     np.random.default_rng(rng.randrange(2 ** 32)).uniform(0.1, 0.9, (n, 331)))
    damage = rng.choice(["no type row", "resolution", "num_wavelengths", "none"])
    lines = text.splitlines(keepends=True)
    if damage == "no type row":
        text = "".join(lines[:11] + lines[12:])
    elif damage == "resolution":
        value = rng.choice(["nan", "inf", "-inf", "0", "-2", "one", "1e400", "NaN"])
        text = text.replace("wavelengths_resolution, 1", f"wavelengths_resolution, {value}")
    elif damage == "num_wavelengths":
        text = text.replace("num_wavelengths, 331", f"num_wavelengths, "
                                                    f"{rng.choice(['x', '3.5', '-331', '330'])}")
    path = tmp / "scans.csv"
    path.write_text(text)
    if damage == "none":
        if len(_must_read(read_scio, path)) != n:
            raise AssertionError("a valid export lost a reading")
        return
    _expect_refusal(read_scio, path)


def gen_train_checks(data: bytes, tmp: Path, ctx: dict) -> None:
    rng = _rng(data)
    good, bad = tmp / "good", tmp / "bad"
    for i in range(2):
        _cloud(good / f"g{i}.ply", rng)
    _cloud(bad / "b0.ply", rng)
    case = rng.choice(["copy", "link", "materials", "seed", "schedule", "action", "special",
                       "output"])
    extra = []
    if case == "copy":
        (bad / "copy.ply").write_bytes((good / "g1.ply").read_bytes())
    elif case == "link":
        (bad / "link.ply").symlink_to(good / "g0.ply")
    elif case == "materials":
        extra = ["--materials", "metal"]
    elif case == "seed":
        extra = ["--seed", str(rng.choice([-1, 2 ** 32, 2 ** 70]))]
    elif case == "schedule":
        extra = ["--schedule", rng.choice(["slow", "", "PAPER"])]
    elif case == "action":
        extra = ["--action", rng.choice(["a" * rng.randint(65, 400), "a/b", "\x1b", "é"])]
    elif case == "special":
        kind = rng.choice(["fifo", "zero", "dir", "dangling", "loop"])
        target = rng.choice([good, bad]) / f"{kind}.ply"
        if kind == "fifo":
            os.mkfifo(target)
        elif kind == "zero":
            target.symlink_to("/dev/zero")
        elif kind == "dir":
            target.mkdir()
        elif kind == "dangling":
            target.symlink_to(tmp / "nowhere.ply")
        else:
            target.symlink_to(target)
    else:
        extra = ["-o", rng.choice(["/proc/models", str(good / "g0.ply"), ""])]
    argv = ["train", "--action", "ladle", "--suitable", good, "--unsuitable", bad,
            "-o", tmp / "m", *extra]
    start = time.perf_counter()
    code, _, err = _cli(argv)
    if code != 2 or time.perf_counter() - start > 3:
        raise AssertionError(f"train with a bad {case} was not refused before training "
                             f"(exit {code}, {time.perf_counter() - start:.1f} s): {err[-300:]}")
    if case == "special" and "cannot be used" not in err.splitlines()[-1]:
        raise AssertionError(f"no count line: {err!r}")


def gen_odd_names(data: bytes, tmp: Path, ctx: dict) -> None:
    rng = _rng(data)
    folder = tmp / "in"
    folder.mkdir()
    pieces = [b"\xff", b"\xc3(", b"\n", b"\x1b[31m", b"\r", b"=1+2", b"@x", b"-", b"<script>",
              b"&amp;", b'"', b"\x07", b"\xe2\x80\xae", b"\t", b"+AF8-", b",", b";"]
    names = set()
    for i in range(rng.randint(1, 4)):
        raw = b"".join(rng.choice(pieces) for _ in range(rng.randint(1, 3))) + b"%d.ply" % i
        if raw.startswith(b"-"):
            raw = b"x" + raw
        name = os.fsdecode(raw)
        names.add(name)
        _cloud(Path(os.fsdecode(bytes(folder) + b"/" + raw)), rng)
    _cloud(folder / "plain.ply", rng)
    command = rng.choice(["esf", "table", "json", "html"])
    out = tmp / ("out.csv" if command == "esf" else f"out.{command}")
    to_file = command == "esf" or rng.random() < 0.5
    if command == "esf":
        argv = ["esf", folder, "-o", out]
    else:
        argv = ["rank", "--action", "stir", "--models", ctx["models"], folder, "--format",
                command] + (["-o", out] if to_file else [])
    code, printed, err = _cli(argv)
    if command == "esf":
        from toolsub.io.esf_csv import read_esf_csv

        table = read_esf_csv(out)
        kept = [n for n in names if _utf8(n)] + ["plain.ply"]
        if sorted(table.objects) != sorted(kept):
            raise AssertionError(f"the CSV holds {table.objects}, expected {kept}")
        import csv

        for row in list(csv.reader(io.StringIO(out.read_text(encoding="utf-8-sig"),
                                               newline="")))[1:]:
            if row[0].startswith(("=", "+", "-", "@")):   # what a spreadsheet would run
                raise AssertionError(f"a formula cell {row[0]!r}")
        return
    text = out.read_bytes().decode("utf-8") if to_file else printed
    if command == "html":
        if any("<script>" in n for n in names) and "<script>" in text:
            raise AssertionError("a name reached the page unescaped")
    if command == "table" and len(text.strip().splitlines()) != 2 + len(names) + 1:
        raise AssertionError(f"the table has forged rows: {text!r}")


def _utf8(name: str) -> bool:
    try:
        name.encode("utf-8")
        return True
    except UnicodeEncodeError:
        return False


def gen_unwritable_output(data: bytes, tmp: Path, ctx: dict) -> None:
    rng = _rng(data)
    a = _cloud(tmp / "a.ply", rng)
    target = rng.choice(["long", "/proc/x.csv", "fifo", "/dev/null", "", "missing", "folder",
                         "/proc/self/status"])
    output = {"long": str(tmp / ("x" * rng.randint(256, 600))), "missing": str(tmp / "no" / "o"),
              "folder": str(tmp), "fifo": str(tmp / "pipe")}.get(target, target)
    if target == "fifo":
        os.mkfifo(output)
    if rng.random() < 0.5:
        argv = ["esf", a, "-o", output]
    else:
        argv = ["rank", "--action", "stir", "--models", ctx["models"], a, "-o", output]
    code, _, err = _cli(argv)
    lines = err.strip().splitlines()
    if code != 2 or len(lines) != 1 or ".: is a folder" in err:
        raise AssertionError(f"-o {target}: exit {code}, {err!r}")
    _no_parts(tmp)


def gen_broken_pipe(data: bytes, tmp: Path, ctx: dict) -> None:
    rng = _rng(data)
    for i in range(rng.randint(1, 5)):
        _cloud(tmp / f"c{i}.ply", rng)

    class Closed(io.StringIO):
        def write(self, text):
            raise BrokenPipeError(32, "Broken pipe")

    code, _, err = _cli(["rank", "--action", "stir", "--models", ctx["models"], tmp,
                         "--format", rng.choice(["table", "json"])], stdout=Closed())
    if code != 0:
        raise AssertionError(f"a closed pipe gave exit {code}: {err!r}")


def gen_hostile_model_set(data: bytes, tmp: Path, ctx: dict) -> None:
    import json

    from toolsub.io.files import sha256_file

    rng = _rng(data)
    folder = tmp / "set"
    shutil.copytree(ctx["models"], folder)
    manifest_path = folder / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    entry = rng.choice(manifest["models"])
    case = rng.choice(["deep", "infinity", "nan", "huge", "draws", "fifo", "zero", "outside",
                       "meta deep", "meta huge", "members"])
    text = None
    if case in ("deep", "infinity", "nan", "huge"):
        entry[rng.choice(["training_data", "features"])] = "@"
        value = {"infinity": "Infinity", "nan": "NaN",
                 "huge": "1" + "0" * rng.randint(20, 5000)}.get(case)
        if case == "deep":
            depth = rng.randint(65, 200_000)
            value = "[" * depth + "]" * depth
        text = json.dumps(manifest).replace('"@"', value)
    elif case == "draws":
        entry["features"]["draws"] = rng.choice([65, 1000, 10 ** 6])
        entry["features"]["kind"] = "esf"
    elif case in ("fifo", "zero", "outside"):
        manifest_path.unlink()
        if case == "fifo":
            os.mkfifo(manifest_path)
        elif case == "zero":
            manifest_path.symlink_to("/dev/zero")
        else:
            (tmp / "elsewhere.json").write_text(json.dumps(manifest))
            manifest_path.symlink_to(tmp / "elsewhere.json")
        manifest = None
    else:
        target = folder / entry["file"]
        with np.load(target) as npz:
            arrays = {k: npz[k] for k in npz.files}
        if case == "members":
            for i in range(rng.randint(2, 6)):
                arrays[f"pad_{i}"] = np.zeros((rng.randint(20, 60) << 20) // 8)
        else:
            arrays["__meta__"] = np.array("[" * 100_000 + "]" * 100_000 if case == "meta deep"
                                          else '{"format": "toolsub.scorer", "x": 1' +
                                          "0" * 400 + "}")
        with open(target, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        entry["sha256"] = sha256_file(target)
    if manifest is not None:
        manifest_path.write_text(text or json.dumps(manifest))
    start = time.perf_counter()
    code, _, err = _cli(["rank", "--action", entry["action"], "--models", folder,
                         _cloud(tmp / "a.ply", rng)])
    if case != "members" and (code != 2 or len(err.strip().splitlines()) != 1):
        raise AssertionError(f"a hostile model set ({case}) gave exit {code}: {err[-300:]!r}")
    if time.perf_counter() - start > 3:
        raise AssertionError(f"a hostile model set ({case}) took "
                             f"{time.perf_counter() - start:.1f} s")


def gen_header_load(data: bytes, tmp: Path, ctx: dict) -> None:
    from toolsub.io.ply import read_points

    rng = _rng(data)
    vertex = "element vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
    kind = rng.choice(["elements", "properties", "faces before"])
    if kind == "elements":
        count = rng.randint(1000, 99_000)
        head = "".join(f"element e{i} 1\nproperty uchar a\n" for i in range(count)) + vertex
        body = bytes(count) + bytes(24)
    elif kind == "properties":
        count = rng.randint(1000, 60_000)
        head = "element vertex 2\n" + "".join(f"property float p{i}\n" for i in range(count)) + \
            "property float x\nproperty float y\nproperty float z\n"
        body = bytes(4 * (count + 3) * 2)
    else:
        count = rng.randint(100_000, 3_000_000)
        lengths = np.random.default_rng(rng.randrange(2 ** 32)).choice(
            [0, 1, 2, 3], count).astype(np.uint8)
        faces = np.zeros(int(count + lengths.sum()), np.uint8)
        faces[np.concatenate([[0], np.cumsum(1 + lengths[:-1].astype(np.int64))])] = lengths
        head = f"element face {count}\nproperty list uchar uchar v\n" + vertex
        body = faces.tobytes() + bytes(24)
    path = tmp / "load.ply"
    path.write_bytes(("ply\nformat binary_little_endian 1.0\n" + head + "end_header\n").encode()
                     + body)
    if _must_read(read_points, path).shape != (2, 3):
        raise AssertionError("a valid file read wrongly")


def gen_big_ascii(data: bytes, tmp: Path, ctx: dict) -> None:
    from toolsub.io.ply import read_points

    rng = _rng(data)
    block = _ascii_block()
    copies = rng.randint(2, 12)
    n = copies * 100_000
    path = tmp / "big.ply"
    with open(path, "wb") as fh:
        fh.write(f"ply\nformat ascii 1.0\nelement vertex {n}\nproperty float x\n"
                 f"property float y\nproperty float z\nend_header\n".encode())
        if rng.random() < 0.7:
            fh.write(b"\n" * rng.randint(1, 3))
        for _ in range(copies):
            fh.write(block)
    damage = rng.choice(["none", "token", "split"])
    if damage != "none":
        with open(path, "r+b") as fh:
            fh.seek(-rng.randint(100, 1_000_000), os.SEEK_END)
            at = fh.tell() + fh.read(100).index(b" ")
            fh.seek(at)
            # a bad token, or a row split in two (a space become a line break)
            fh.write(b"x" if damage == "token" else b"\n")
    if damage == "none":
        if _must_read(read_points, path).shape != (n, 3):
            raise AssertionError("a valid cloud read wrongly")
        return
    _expect_refusal(read_points, path)


_BLOCK: list[bytes] = []


def _ascii_block() -> bytes:
    """100,000 ASCII vertex rows (made once)."""
    if not _BLOCK:
        buffer = io.BytesIO()
        np.savetxt(buffer, np.random.default_rng(0).normal(size=(100_000, 3)), fmt="%.6f")
        _BLOCK.append(buffer.getvalue())
    return _BLOCK[0]


def gen_big_scio(data: bytes, tmp: Path, ctx: dict) -> None:
    from toolsub.io.scio import read_scio

    rng = _rng(data)
    n = 500
    text = scio_text([f"o{i}" for i in range(n)], ["wood"] * n,
                     np.random.default_rng(rng.randrange(2 ** 32)).uniform(size=(n, 331)))
    head, body = "\n".join(text.split("\n", 12)[:12]) + "\n", text.split("\n", 12)[12]
    path = tmp / "big.csv"
    with open(path, "w") as fh:
        fh.write(head)
        for k in range(rng.randint(1, 4)):
            fh.write(body.replace(",o", f",k{k}o"))
    if len(_must_read(read_scio, path)) % n:
        raise AssertionError("a valid export lost readings")


def gen_sparse(data: bytes, tmp: Path, ctx: dict) -> None:
    from toolsub.io.ply import read_points

    rng = _rng(data)
    fmt = rng.choice(["ascii", "binary_little_endian"])
    path = tmp / "sparse.ply"
    with open(path, "wb") as fh:
        fh.write(f"ply\nformat {fmt} 1.0\nelement vertex {rng.choice([10 ** 6, 10 ** 7, 10 ** 9])}"
                 f"\nproperty float x\nproperty float y\nproperty float z\nend_header\n".encode())
        fh.truncate(rng.randint(500, 1000) << 20)
    start = time.perf_counter()
    _expect_refusal(read_points, path)
    if time.perf_counter() - start > 1:
        raise AssertionError("a sparse file was read")


# --- semantic generators (issue 39): a data set of one's own ---------------------------------
#
# Each starts from a copy of the example data set (`toolsub data example`, written once per
# process), makes of it one scenario of its class and runs `toolsub data check` (or train, an
# experiment, `data example`) on it: hostile bytes in a table or a table that is no file (class
# 1), problems planted across the files that must each be listed once and alone (class 2),
# names that break the one name rule (class 3), outputs that must stay where they are named
# (class 4), formula-like names in results' CSVs (class 5). What every check keeps is
# `_data_check`'s.

_EXAMPLE: list[Path] = []
#: The tables of a data set of one's own.
TABLES = ("actions.csv", "shape_labels.csv", "spectra.csv", "material_labels.csv",
          "real_objects.csv")
#: Experiment 3's sets that the example's 13 real objects allow (4 correct per action).
EXAMPLE_PLAN = (3, 5)
#: The example's real objects that suit no action: spoiling their rows leaves the sets enough.
DISTRACTORS = ("foam_stick", "steel_plate", "plastic_ball", "cloth_ball", "metal_cube")
#: A check that lists every problem takes seconds at most, whatever the input.
CHECK_SECONDS = 3.0
_ANY = object()
_NAME_RULE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}")


def _example(tmp: Path, name: str = "data") -> Path:
    """A copy, in ``tmp``, of the example data set (written once per process)."""
    return Path(shutil.copytree(_example_root(), tmp / name, symlinks=True))


def _example_root() -> Path:
    if not _EXAMPLE:
        import atexit

        from toolsub.example_dataset import write_example_dataset

        home = Path(tempfile.mkdtemp(prefix="toolsub-fuzz-example-"))
        atexit.register(shutil.rmtree, home, True)
        _EXAMPLE.append(write_example_dataset(home / "example"))
    return _EXAMPLE[0]


def _tree(root: Path, content: bool = True) -> dict[str, tuple]:
    """What is under ``root`` (not following links): kind, size and content hash of each."""
    out = {}
    if not os.path.lexists(root):
        return out
    for folder, dirs, files in os.walk(root):
        for name in dirs + files:
            path = os.path.join(folder, name)
            info = os.lstat(path)
            key = os.path.relpath(path, root)
            if stat.S_ISREG(info.st_mode):
                digest = None
                if content and info.st_size <= 16 << 20:
                    with open(path, "rb") as fh:
                        digest = hashlib.sha256(fh.read()).hexdigest()[:16]
                out[key] = ("file", info.st_size, digest)
            elif stat.S_ISLNK(info.st_mode):
                out[key] = ("link", os.readlink(path))
            elif stat.S_ISDIR(info.st_mode):
                out[key] = ("folder",)
            else:
                out[key] = ("other", stat.S_IFMT(info.st_mode))
    return out


def _changed(before: dict, after: dict) -> list[str]:
    return sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))


class _Unblocked:
    """Opens every FIFO under ``root`` for writing, again and again, once ``after`` seconds
    have passed: a reader blocked on one returns (with nothing read), so a check that opens
    a FIFO fails its time limit instead of hanging the run."""

    def __init__(self, root: Path, after: float):
        import threading

        self.fifos = [os.path.join(d, n) for d, _, files in os.walk(root) for n in files
                      if stat.S_ISFIFO(os.lstat(os.path.join(d, n)).st_mode)]
        self.after, self.stop = after, threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        if self.stop.wait(self.after):
            return
        while not self.stop.is_set():
            for fifo in self.fifos:
                try:
                    os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
                except OSError:
                    pass
            self.stop.wait(0.05)

    def __enter__(self):
        if self.fifos:
            self.thread.start()
        return self

    def __exit__(self, *exc):
        self.stop.set()
        if self.fifos:
            self.thread.join()


def _data_check(folder: Path) -> list:
    """`toolsub data check folder` (experiment 3's sets: :data:`EXAMPLE_PLAN`) and the
    problems it found (DataFormatError s, as :func:`~toolsub.datacheck.check_data_folder`
    returns them), checked for the rules every check keeps: exit 2 exactly when there is a
    problem, each problem naming a file (or folder) inside ``folder``, printed on one line of
    its own, a count line that counts them, nothing written, done in :data:`CHECK_SECONDS`."""
    from toolsub.datacheck import check_data_folder

    before = _tree(folder)
    argv = ["data", "check", folder, "--sets", EXAMPLE_PLAN[0], "--set-size", EXAMPLE_PLAN[1]]
    with _Unblocked(folder, CHECK_SECONDS + 1):
        start = time.perf_counter()
        code, printed, err = _cli(argv)
        elapsed = time.perf_counter() - start
        if elapsed > CHECK_SECONDS:
            raise AssertionError(f"the data check took {elapsed:.1f} s")
        try:
            report = check_data_folder(folder, EXAMPLE_PLAN)
        except ToolsubError as exc:
            raise AssertionError(f"the check of a folder raised {exc!r}") from None
    problems = report.problems
    issues = []
    if code != (2 if problems else 0):
        issues.append(f"exit {code} with {len(problems)} problems")
    for p in problems:
        where = os.path.normpath(os.path.abspath(p.path)) if p.path is not None else None
        if where is None or not (where == str(folder) or where.startswith(str(folder) + os.sep)):
            issues.append(f"a problem that names no file of the folder: {p}")
    from toolsub.io.text import printable

    lines = printed.strip().splitlines()
    count = re.fullmatch(r"(\d+) problems? found.*|no problems found", lines[-1] if lines else "")
    # A file two experiments read has its problems printed under both, counted once.
    shown = {line.strip() for line in lines if line.startswith("    ") and
             line.strip().startswith((str(folder), "<input>"))}
    if count is None or int(count.group(1) or 0) != len(problems) or \
            shown != {printable(str(p)) for p in problems}:
        issues.append(f"{len(problems)} problems, {len(shown)} printed, count line "
                      f"{lines[-1] if lines else ''!r}")
    changed = _changed(before, _tree(folder))
    if changed:
        issues.append(f"the check changed {changed[:5]}")
    if issues:
        raise AssertionError("; ".join(issues)[:2000])
    return problems


class _Want:
    """A problem the check must list once: in ``file`` (relative to the data folder), at
    ``line`` and ``field`` (``_ANY``: whatever they are), its text holding ``text``."""

    def __init__(self, file: str, line=_ANY, field=_ANY, text: str = "", what: str = "",
                 many: bool = False):
        self.file, self.line, self.field, self.text = file, line, field, text
        self.what, self.many = what, many

    def matches(self, problem, folder: Path) -> bool:
        return (problem.path is not None and
                os.path.normpath(problem.path) == os.path.normpath(folder / self.file) and
                (self.line is _ANY or problem.line == self.line) and
                (self.field is _ANY or problem.field == self.field) and
                self.text in problem.problem)

    def __repr__(self):
        where = self.file + (f", line {self.line}" if self.line is not _ANY else "") + \
            (f", field {self.field!r}" if self.field is not _ANY else "")
        return f"<{self.what}: {where}{': ' + repr(self.text[:60]) if self.text else ''}>"


def _compare(problems, wants, folder: Path, tolerated=lambda p: False) -> list[str]:
    """What is wrong with ``problems`` for ``wants``: a want not listed, or listed twice
    (two problems for one), a problem no want explains (a false one) unless ``tolerated``."""
    issues, explained = [], set()
    for want in wants:
        hits = [i for i, p in enumerate(problems) if want.matches(p, folder)]
        if not hits:
            issues.append(f"not listed: {want!r}")
        elif len(hits) > 1 and not want.many:
            issues.append(f"listed {len(hits)} times: {want!r}: {str(problems[hits[1]])[:200]}")
        explained.update(hits)
    for i, p in enumerate(problems):
        if i not in explained and not tolerated(p):
            issues.append(f"a false problem: {relative_paths(str(p))[:300]}")
    return issues


def _fail(issues: list[str], scenario: str) -> None:
    if issues:
        raise AssertionError(f"{scenario}: " + " | ".join(relative_paths(i) for i in issues)
                             [:3000])


class _Tables:
    """The tables of a data folder as lists of lines, edited in place (a line keeps its
    number) or added to at their end, then written back (``write``). A line is a str; a
    byte that is not UTF-8 is held as a surrogate escape."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.lines = {t: (folder / t).read_bytes().decode("utf-8", "surrogateescape")
                      .split("\n")[:-1] for t in TABLES}
        self.taken = {t: set() for t in TABLES}

    def header(self, table: str) -> int:
        return next(i for i, line in enumerate(self.lines[table], 1)
                    if line.strip() and not line.startswith("#"))

    def rows(self, table: str, where=lambda cells: True) -> list[int]:
        """Line numbers of the data rows not taken yet whose cells satisfy ``where``."""
        head = self.header(table)
        return [i for i, line in enumerate(self.lines[table], 1)
                if i > head and i not in self.taken[table] and not line.startswith("#")
                and where(self.cells(table, i))]

    def cells(self, table: str, line: int) -> list[str]:
        import csv

        # (a line a plant spoiled with a raw CR is looked at, never edited again)
        return next(csv.reader([self.lines[table][line - 1].replace("\r", "")]))

    def line_of(self, table: str, first: str) -> int:
        return next(i for i in range(self.header(table) + 1, len(self.lines[table]) + 1)
                    if self.cells(table, i)[0] == first)

    def put(self, table: str, line: int, cells) -> int:
        self.lines[table][line - 1] = _csv_line(cells)
        self.taken[table].add(line)
        return line

    def raw(self, table: str, line: int, text: str) -> int:
        self.lines[table][line - 1] = text
        self.taken[table].add(line)
        return line

    def add(self, table: str, cells) -> int:
        self.lines[table].append(_csv_line(cells) if not isinstance(cells, str) else cells)
        line = len(self.lines[table])
        self.taken[table].add(line)
        return line

    def write(self, skip=()) -> None:
        for table, lines in self.lines.items():
            if table not in skip:
                (self.folder / table).write_bytes(
                    ("\n".join(lines) + "\n").encode("utf-8", "surrogateescape"))


def _csv_line(cells) -> str:
    import csv

    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="").writerow(cells)
    return buffer.getvalue()


_HOSTILE_PIECES = ["café", "名前", "a b", "a/b", "..", "../", "x/../../../../escaped", "=cmd",
                   "=1+2", "+1", "-x", "@x", "@SUM(A1)", ".hidden", "a\\b", "C:", "~", "$HOME",
                   "`id`", "a|b", "a;b", "a,b", 'a"b', "\x1b[31m", "\x07", "\u202e", "\u00a0",
                   "a\tb", "é", "%2e%2e%2f", "*", "?", "<x>", "&", "{}", "'", "ǅ", "\u0130"]


def _hostile_name(rng: random.Random, plain: str = "x", usable=lambda name: True) -> str:
    """A seeded name that breaks the name rule (ASCII letters, digits, ``_ - + .``, starting
    with a letter or digit, at most 64 characters), with no line break or NUL (class 1's) and
    no blank at either end (a reader strips cells)."""
    while True:
        draw = rng.random()
        if draw < 0.08:
            name = rng.choice(["a", "x1", plain]) * rng.randint(65, 200)
        elif draw < 0.12:
            name = ""
        else:
            name = "".join(rng.choice([rng.choice(_HOSTILE_PIECES), rng.choice(_HOSTILE_PIECES),
                                       plain, str(rng.randint(0, 99))])
                           for _ in range(rng.randint(1, 3)))
        name = name[:rng.choice([64, 65, 300])]
        if name.strip() == name and not _NAME_RULE.fullmatch(name) and usable(name):
            return name


def _names_refused(name: str, kind: str) -> str:
    """The name rule's text for ``name``; a name that the rule lets pass breaks class 3."""
    from toolsub.io.names import name_problem

    problem = name_problem(name, kind)
    if problem is None:
        raise AssertionError(f"the name rule accepts the {kind} {name!r}")
    return problem


def _known_cloud(folder: Path, name: str) -> Path:
    return next((folder / "point_clouds").glob(f"*/{name}"))


# Class 1 ---------------------------------------------------------------------------------------

def gen_hostile_table_bytes(data: bytes, tmp: Path, ctx: dict) -> None:
    """Class 1: one table of the example made hostile byte by byte (BOM, CRLF, bare CR: all
    accepted; a byte that is not UTF-8, a NUL, a stray CR, an open quote, a long cell or line:
    a problem naming the file and line, the other lines still read), or replaced by what is
    no table (a FIFO, a folder, a link to nothing or to a device, a file over the size limit,
    an empty or binary file): one problem naming it. Never a hang or a traceback, and no
    problem in another file (whose rows name what the broken line held)."""
    rng = _rng(data)
    folder = _example(tmp)
    table = rng.choice(TABLES)
    path = folder / table
    mode = rng.choice(["accepted", "lines", "lines", "lines", "file"])
    if mode == "file":
        return _table_not_a_file(rng, folder, table)
    ending = rng.choice([b"\n", b"\r\n", b"\r"])
    raw = path.read_bytes()
    lines = raw.split(b"\n")[:-1]
    head = next(i for i, line in enumerate(lines) if not line.startswith(b"#"))
    wants = []
    if mode == "accepted":
        for _ in range(rng.randint(0, 3)):         # blank and comment lines are skipped
            at = rng.randint(head + 1, len(lines))
            lines.insert(at, rng.choice([b"", b"# a note, with \"quotes\" and \xc3\xa9", b"  ",
                                         b"\t# indented"]))
    else:
        from toolsub.io.limits import CSV_MAX_CELL_CHARS, TABLE_MAX_LINE_BYTES

        names = _spoilable(folder, table)
        candidates = [i for i in range(head + 1, len(lines))
                      if lines[i].split(b",", 1)[0].decode() in names]
        for i in rng.sample(candidates, min(len(candidates), rng.randint(1, 3))):
            line = lines[i]
            commas = [m.end() for m in re.finditer(b",", line)]
            at = rng.choice(commas)            # after a comma: the line's first cell stays
            how = rng.choice(["byte", "byte", "nul", "cr", "quote", "cell", "bytes"] +
                             (["line"] if rng.random() < 0.1 else []))
            if how == "cr" and ending == b"\r":
                how = "nul"                    # there a CR ends the line
            if how == "byte":
                line = line[:at] + bytes([rng.choice([0xe9, 0xff, 0x80, 0xc3, 0xfe])]) + line[at:]
            elif how == "nul":
                line = line[:at] + b"\x00" + line[at:]
            elif how == "cr":
                line = line[:at] + b"\r" + line[at:]
            elif how == "quote":               # an open quote: the line's only one
                at = rng.choice([0, at])
                line = line[:at] + b'"' + line[at:]
            elif how == "cell":
                end = line.find(b",", at)
                line = line[:at] + b"7" * rng.randint(CSV_MAX_CELL_CHARS + 1, 200_000) + \
                    (line[end:] if end >= 0 else b"")
            elif how == "line":
                line = line + b"," + b"1" * (TABLE_MAX_LINE_BYTES + 1)
            else:                              # seeded bytes, ending in a byte no UTF-8 ends in
                junk = bytes(rng.choice([0, *range(0x80, 0x100)]) for _ in range(rng.randint(0, 7)))
                line = line[:at] + junk + bytes([rng.choice([0, 0xc2, 0xe0, 0xf0, 0xff])]) + \
                    line[at:]
            lines[i] = line
            wants.append(_Want(table, line=i + 1, what=how))
    body = ending.join(lines) + ending
    if rng.random() < 0.4:
        body = b"\xef\xbb\xbf" + body
    path.write_bytes(body)
    problems = _data_check(folder)
    # Line-less problems of the same file follow from its rows that could not be read (too
    # few train rows, a test object without a row for an action): not false ones.
    _fail(_compare(problems, wants, folder, tolerated=lambda p: (
        mode == "lines" and p.line is None and os.path.normpath(p.path) == str(path))),
          f"{table} ({mode}, ending {ending!r})")


def _spoilable(folder: Path, table: str) -> set[str]:
    """First cells of the rows of ``table`` whose loss leaves every other check as it was:
    for the readings, those of material_labels.csv and of the distractors (a correct real
    object's reading lost would leave an action too few sets); real objects: distractors."""
    if table == "spectra.csv":
        labels = (folder / "material_labels.csv").read_text().splitlines()[1:]
        return {line.split(",")[0] for line in labels} | set(DISTRACTORS)
    if table == "real_objects.csv":
        return set(DISTRACTORS)
    return {line.split(",")[0] for line in (folder / table).read_text().splitlines()
            if line and not line.startswith("#")}


def _table_not_a_file(rng: random.Random, folder: Path, table: str) -> None:
    from toolsub.io.limits import TEXT_MAX_BYTES

    path = folder / table
    kind = rng.choice(["fifo", "folder", "dangling", "zero", "null", "loop", "large", "empty",
                       "bom", "comments", "binary", "utf16"])
    original = path.read_bytes()
    path.unlink()
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "folder":
        path.mkdir()
        (path / "inside.csv").write_bytes(original)
    elif kind == "dangling":
        path.symlink_to(folder / "nowhere.csv")
    elif kind in ("zero", "null"):
        path.symlink_to(f"/dev/{kind}")
    elif kind == "loop":
        path.symlink_to(path.name)
    elif kind == "large":
        with open(path, "wb") as fh:
            fh.write(original)
            fh.truncate(TEXT_MAX_BYTES + rng.randint(1, 1 << 20))
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "bom":
        path.write_bytes(b"\xef\xbb\xbf" + rng.choice([b"", b"\r\n", b"\n\n"]))
    elif kind == "comments":
        path.write_bytes(b"# nothing but a note\n" * rng.randint(1, 3))
    elif kind == "binary":
        path.write_bytes(bytes(rng.randrange(256) for _ in range(rng.randint(1, 8192))))
    else:
        path.write_bytes(original.decode().encode("utf-16"))
    problems = _data_check(folder)
    mine = [p for p in problems if p.path and os.path.normpath(p.path) == str(path)]
    issues = []
    if not mine:
        issues.append(f"no problem names {table}")
    if kind not in ("binary", "utf16") and len(mine) > 1:
        issues.append(f"{len(mine)} problems for one file: {[str(p) for p in mine][:3]}")
    if table != "actions.csv":
        # Without actions.csv the paper's actions are the data set's: other tables' rows
        # naming the example's actions are then problems. Any other table lost leaves the
        # other files as they were.
        issues += [f"a false problem: {p}" for p in problems if p not in mine]
    _fail(issues, f"{table} replaced by {kind}")


# Class 2 ---------------------------------------------------------------------------------------

class _Plan:
    """What a scenario of planted problems has used up: tables that are no table, clouds,
    readings and real objects whose rows must stay as they are, readings other plants name."""

    def __init__(self, folder: Path, tables: _Tables):
        self.folder, self.t = folder, tables
        self.gone: set[str] = set()
        self.clouds: set[str] = set()
        self.readings: set[str] = set()
        self.named: list[str] = []
        self.header_used = False
        self.extra = 0


def _train_clouds(folder: Path) -> list[str]:
    lines = (folder / "shape_labels.csv").read_text().splitlines()[1:]
    return sorted({line.split(",")[0] for line in lines if ",train," in line})


def _plant_action_cell(rng, p: _Plan):
    rows = p.t.rows("actions.csv")
    if "actions.csv" in p.gone or not rows:
        return None
    line = rng.choice(rows)
    cells = p.t.cells("actions.csv", line)
    cells[rng.randrange(1, len(cells))] = rng.choice(["2", "yes", "-1", "0.5", "x", "", "1 1"])
    return [_Want("actions.csv", p.t.put("actions.csv", line, cells), what="action cell")]


def _plant_action_row(rng, p: _Plan):
    if "actions.csv" in p.gone:
        return None
    width = len(p.t.cells("actions.csv", p.t.header("actions.csv")))
    name = rng.choice(["mean", "Mean", "MEAN"]) if rng.random() < 0.3 else \
        _hostile_name(rng, "turn")
    text = _names_refused(name.lower(), "action")
    line = p.t.add("actions.csv", [name] + [rng.choice("01") for _ in range(width - 1)])
    return [_Want("actions.csv", line, "action", text, what="action name")]


def _plant_material_column(rng, p: _Plan):
    if "actions.csv" in p.gone or p.header_used or p.t.taken["actions.csv"]:
        return None                      # first of the table's plants: rows get the cell
    p.header_used = True
    head = p.t.header("actions.csv")
    materials = p.t.cells("actions.csv", head)[1:]
    material = rng.choice(["", rng.choice(materials), rng.choice(materials).upper(),
                           _hostile_name(rng, "wood")])
    for line in range(head, len(p.t.lines["actions.csv"]) + 1):
        cells = p.t.cells("actions.csv", line)
        p.t.lines["actions.csv"][line - 1] = _csv_line(cells + [material if line == head
                                                                 else "0"])
    p.t.taken["actions.csv"].add(head)
    return [_Want("actions.csv", head, what=f"material column {material!r}")]


def _plant_action_unreadable(rng, p: _Plan):
    rows = p.t.rows("actions.csv")
    if "actions.csv" in p.gone or not rows:
        return None
    line = rng.choice(rows)
    text = p.t.lines["actions.csv"][line - 1]
    at = text.index(",") + 1
    bad = rng.choice(["\x00", "\udcff", "\r", '"'])
    return [_Want("actions.csv", p.t.raw("actions.csv", line, text[:at] + bad + text[at:]),
                  what=f"actions.csv line {bad!r}")]


def _shape_row(p: _Plan, rng, label: str = "0"):
    rows = p.t.rows("shape_labels.csv", lambda c: c[2] == "train" and c[3] == label and
                    c[0] not in p.clouds)
    if "shape_labels.csv" in p.gone or not rows:
        return None
    line = rng.choice(rows)
    p.clouds.add(p.t.cells("shape_labels.csv", line)[0])
    return line


def _plant_shape_cell(rng, p: _Plan):
    line = _shape_row(p, rng)
    if line is None:
        return None
    cells = p.t.cells("shape_labels.csv", line)
    field = rng.choice(["name", "action", "split", "label"])
    column = ("name", "action", "split", "label").index(field)
    cells[column] = {
        "name": rng.choice([cells[0][:-4], cells[0][:-4] + ".txt", _hostile_name(rng)]),
        "action": rng.choice(["fly", "turns", "mean", _hostile_name(rng)]),
        "split": rng.choice(["valid", "dev", "trian", "t", "train test"]),
        "label": rng.choice(["2", "yes", "", "-1", "1.0", "01", "0 1"])}[field]
    return [_Want("shape_labels.csv", p.t.put("shape_labels.csv", line, cells), field,
                  what=f"shape {field} {cells[column]!r}")]


def _plant_shape_twice(rng, p: _Plan):
    line = _shape_row(p, rng, rng.choice("01"))
    if line is None:
        return None
    p.t.taken["shape_labels.csv"].add(line)
    copy = p.t.add("shape_labels.csv", p.t.cells("shape_labels.csv", line))
    return [_Want("shape_labels.csv", copy, what="shape row twice")]


def _plant_shape_ghost(rng, p: _Plan):
    if "shape_labels.csv" in p.gone:
        return None
    p.extra += 1
    name = f"ghost_{p.extra}.ply"
    line = p.t.add("shape_labels.csv", [name, rng.choice(["turn", "wipe"]), "train", "0"])
    return [_Want("shape_labels.csv", line, "name", what="no such cloud")]


def _cloud_free(p: _Plan, rng, train: bool | None = None):
    if "shape_labels.csv" in p.gone:
        return None
    trained = set(_train_clouds(p.folder))
    names = sorted(n for n in {c[0] for c in (p.t.cells("shape_labels.csv", i) for i in
                                              p.t.rows("shape_labels.csv"))}
                   if n not in p.clouds and (train is None or (n in trained) == train))
    if not names:
        return None
    name = rng.choice(names)
    p.clouds.add(name)
    # Its rows stay as they are: the cloud is looked up.
    for i in p.t.rows("shape_labels.csv", lambda c: c[0] == name):
        p.t.taken["shape_labels.csv"].add(i)
    return name


def _plant_cloud_twice(rng, p: _Plan):
    name = _cloud_free(p, rng, train=rng.random() < 0.5)
    if name is None:
        return None
    source = _known_cloud(p.folder, name)
    other = rng.choice(sorted({"ROD", "PAD", "BALL", "BLOCK", "EXTRA"} - {source.parent.name}))
    (p.folder / "point_clouds" / other).mkdir(exist_ok=True)
    shutil.copyfile(source, p.folder / "point_clouds" / other / name)
    return [_Want(f"point_clouds/{other}/{name}", what="a cloud name in two folders")]


def _plant_cloud_broken(rng, p: _Plan):
    name = _cloud_free(p, rng)
    if name is None:
        return None
    path = _known_cloud(p.folder, name)
    body = path.read_bytes()
    path.write_bytes(rng.choice([
        b"not a ply\n", body[:rng.randint(1, len(body) - 1)].split(b"end_header")[0],
        b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
        b"property float z\nend_header\n0 0 0\n1 1 1\n",
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        b"property float z\nend_header\nnan 0 0\n1 nan 1\n0 0 inf\n"]))
    return [_Want(os.path.relpath(path, p.folder), what="a cloud that cannot be read")]


def _ml_row(p: _Plan, rng, split: str = "test"):
    rows = p.t.rows("material_labels.csv", lambda c: c[3] == split and c[0] not in p.readings)
    if "material_labels.csv" in p.gone or not rows:
        return None
    return rng.choice(rows)


def _plant_ml_cell(rng, p: _Plan):
    line = _ml_row(p, rng)
    if line is None:
        return None
    cells = p.t.cells("material_labels.csv", line)
    field = rng.choice(["material", "split", "object"])
    column = ("reading", "object", "material", "split").index(field)
    cells[column] = {"material": rng.choice(["steel", "", "metal s", _hostile_name(rng)]),
                     "split": rng.choice(["val", "", "dev", "tests"]),
                     "object": _hostile_name(rng, usable=bool)}[field]
    p.named.append(cells[0])
    return [_Want("material_labels.csv", p.t.put("material_labels.csv", line, cells), field,
                  what=f"material_labels {field} {cells[column]!r}")]


def _plant_ml_ghost(rng, p: _Plan):
    if "material_labels.csv" in p.gone or "spectra.csv" in p.gone:
        return None
    p.extra += 1
    line = p.t.add("material_labels.csv", [f"ghost_r{p.extra}", "ghost", "metal", "test"])
    return [_Want("material_labels.csv", line, "reading", what="a reading not in spectra.csv")]


def _plant_ml_twice(rng, p: _Plan):
    line = _ml_row(p, rng)
    if line is None:
        return None
    cells = p.t.cells("material_labels.csv", line)
    p.readings.add(cells[0])
    p.t.taken["material_labels.csv"].add(line)
    return [_Want("material_labels.csv", p.t.add("material_labels.csv", cells), "reading",
                  what="a reading labelled twice")]


def _plant_ml_split_object(rng, p: _Plan):
    if "material_labels.csv" in p.gone:
        return None
    rows = p.t.rows("material_labels.csv", lambda c: c[3] == "train")
    objects = {}
    for i in rows:
        objects.setdefault(p.t.cells("material_labels.csv", i)[1], []).append(i)
    whole = sorted(o for o, lines in objects.items() if len(lines) == 3 and not any(
        p.t.cells("material_labels.csv", i)[0] in p.readings for i in lines))
    if not whole:
        return None
    lines = objects[rng.choice(whole)]
    moved = rng.choice(lines)
    for i in lines:
        p.readings.add(p.t.cells("material_labels.csv", i)[0])
        p.t.taken["material_labels.csv"].add(i)
    cells = p.t.cells("material_labels.csv", moved)
    p.t.put("material_labels.csv", moved, cells[:3] + ["test"])
    line = max(min(i for i in lines if i != moved), moved)
    return [_Want("material_labels.csv", line, "split", what="an object in both splits")]


def _plant_ml_copied(rng, p: _Plan):
    if "spectra.csv" in p.gone:
        return None
    test, train = _ml_row(p, rng, "test"), _ml_row(p, rng, "train")
    if test is None or train is None:
        return None
    copy, source = (p.t.cells("material_labels.csv", i)[0] for i in (test, train))
    p.readings.update((copy, source))
    p.t.taken["material_labels.csv"].update((test, train))
    at, values = (p.t.line_of("spectra.csv", r) for r in (copy, source))
    p.t.put("spectra.csv", at, [copy] + p.t.cells("spectra.csv", values)[1:])
    p.t.taken["spectra.csv"].add(values)
    return [_Want("material_labels.csv", test, "reading", what="a test reading copied")]


def _plant_spectrum(rng, p: _Plan):
    """A bad row of spectra.csv: often that of a reading another plant's row names (each
    problem is the row's own: both are listed)."""
    if "spectra.csv" in p.gone:
        return None
    labelled = {line.split(",")[0] for line in p.t.lines["material_labels.csv"][1:]}
    choices = [r for r in p.named if r not in p.readings] if rng.random() < 0.6 else []
    choices = choices or sorted((labelled | set(DISTRACTORS)) - p.readings)
    reading = rng.choice(choices)
    p.readings.add(reading)
    line = p.t.line_of("spectra.csv", reading)
    text = p.t.lines["spectra.csv"][line - 1]
    cells = p.t.cells("spectra.csv", line)
    how = rng.choice(["value", "value", "cr", "byte", "width"])
    if how == "value":
        cells[rng.randrange(1, len(cells))] = rng.choice(
            ["nan", "inf", "-inf", "1e10", "-2e9", "x", "", "1e400", "0x10", "NaN", "1,5"])
        p.t.put("spectra.csv", line, cells)
    elif how == "width":
        p.t.put("spectra.csv", line, cells[:-1] if rng.random() < 0.5 else cells + ["0.5"])
    else:
        commas = [m.end() for m in re.finditer(",", text)]
        at = rng.choice(commas[:-1])
        p.t.raw("spectra.csv", line, text[:at] + ("\r" if how == "cr" else
                                                  rng.choice(["\x00", "\udce9"])) + text[at:])
    return [_Want("spectra.csv", line, what=f"spectrum {how} of {reading}")]


def _plant_spectrum_name(rng, p: _Plan):
    if "spectra.csv" in p.gone:
        return None
    twice = rng.random() < 0.4
    names = sorted({line.split(",")[0] for line in p.t.lines["material_labels.csv"][1:]}
                   - p.readings)
    name = rng.choice(names) if twice else _hostile_name(rng, "metal_0_r0")
    if twice:
        p.readings.add(name)
    values = p.t.cells("spectra.csv", p.t.header("spectra.csv") + 1)[1:]
    line = p.t.add("spectra.csv", [name] + values)
    return [_Want("spectra.csv", line, "reading",
                  "" if twice else _names_refused(name, "reading"), what="spectrum name")]


def _real_row(p: _Plan, rng):
    rows = p.t.rows("real_objects.csv", lambda c: c[0] in DISTRACTORS and
                    c[2] not in p.readings)
    if "real_objects.csv" in p.gone or not rows:
        return None
    return rng.choice(rows)


def _plant_real(rng, p: _Plan):
    line = _real_row(p, rng)
    if line is None:
        return None
    cells = p.t.cells("real_objects.csv", line)
    field = rng.choice(["name", "cloud", "cloud", "reading", "actions", "material"])
    column = ("name", "cloud", "reading", "actions", "material").index(field)
    what, text = field, ""
    if field == "name":
        value = rng.choice(["steel_driver", _hostile_name(rng, "obj")])
        text = "" if value == "steel_driver" else _names_refused(value, "object")
    elif field == "cloud":
        outside = p.folder.parent / "outside.ply"
        shutil.copyfile(_known_cloud(p.folder, "ball_0.ply"), outside)
        how = rng.choice(["missing", "up", "absolute", "inside up", "link", "empty", "shared",
                          "training", "training copy"])
        if how == "link":
            (p.folder / "real_clouds" / f"link_{line}.ply").symlink_to(outside)
        trained = _cloud_free(p, rng, train=True) if how.startswith("training") else None
        if how.startswith("training") and trained is None:
            how = "missing"
        if how == "training copy":
            shutil.copyfile(_known_cloud(p.folder, trained),
                            p.folder / "real_clouds" / f"copy_{line}.ply")
        value = {"missing": "real_clouds/nothere.ply", "up": "../outside.ply",
                 "absolute": str(outside), "inside up": "real_clouds/../../outside.ply",
                 "link": f"real_clouds/link_{line}.ply", "empty": "",
                 "shared": "real_clouds/steel_driver.ply",
                 "training": trained and os.path.relpath(_known_cloud(p.folder, trained),
                                                         p.folder),
                 "training copy": f"real_clouds/copy_{line}.ply"}[how]
        what = f"cloud {how}"
    elif field == "reading":
        how = rng.choice(["shared", "training"] if "spectra.csv" in p.gone else
                         ["ghost", "shared", "training"])
        train = _ml_row(p, rng, "train") if how == "training" else None
        if how == "training" and train is None:
            how = "shared"
        if how == "training":
            value = p.t.cells("material_labels.csv", train)[0]
            p.readings.add(value)
            p.t.taken["material_labels.csv"].add(train)
        else:
            value = {"ghost": "ghost_reading", "shared": "steel_driver"}[how]
        what = f"reading {how}"
    elif field == "actions":
        value = rng.choice(["fly", "turn fly", "wipe;stir", "mean", "Turn,fly"])
    else:
        value = _hostile_name(rng, "metal")
        text = _names_refused(value.lower(), "material")
    cells[column] = value
    if field != "reading":
        p.named.append(cells[2])
    return [_Want("real_objects.csv", p.t.put("real_objects.csv", line, cells), field, text,
                  what=f"real object {what} {value!r}")]


#: Plants and their weights.
PLANTS = [(_plant_action_cell, 1), (_plant_action_row, 1), (_plant_material_column, 1),
          (_plant_action_unreadable, 1), (_plant_shape_cell, 3), (_plant_shape_twice, 1),
          (_plant_shape_ghost, 1), (_plant_cloud_twice, 2), (_plant_cloud_broken, 1),
          (_plant_ml_cell, 3), (_plant_ml_ghost, 1), (_plant_ml_twice, 1),
          (_plant_ml_split_object, 1), (_plant_ml_copied, 1), (_plant_real, 4),
          (_plant_spectrum_name, 1)]


def gen_every_problem_listed(data: bytes, tmp: Path, ctx: dict) -> None:
    """Class 2: k independent problems planted across the files (a bad cell, name, split or
    label, a row twice, a missing cloud or reading, a cloud name in two folders, a cloud that
    cannot be read, an object in both splits, a test reading copied from a training one, a
    real object's cloud outside the folder or a training cloud, a bad spectrum, a table that
    is no file, ...), often on the same reading in two files: the check lists each of them,
    once, and no other; an empty folder is a problem."""
    rng = _rng(data)
    if rng.random() < 0.04:
        folder = tmp / "empty"
        folder.mkdir()
        if rng.random() < 0.5:
            (folder / rng.choice(["notes.txt", "point_clouds", "README.md"])).mkdir()
        problems = _data_check(folder)
        _fail(_compare(problems, [_Want(".", what="a folder with no data set")], folder),
              "an empty data folder")
        return
    folder = _example(tmp)
    tables = _Tables(folder)
    plan = _Plan(folder, tables)
    if rng.random() < 0.15:
        plan.gone.add(rng.choice(TABLES[1:]))
    wants = []
    functions, weights = zip(*PLANTS)
    k = rng.randint(1, 6)
    for _ in range(40):
        if len(wants) >= k:
            break
        found = rng.choices(functions, weights)[0](rng, plan)
        wants += found or []
    for _ in range(rng.randint(0, 2) if rng.random() < 0.7 else 0):
        wants += _plant_spectrum(rng, plan) or []    # last: it may pick what others named
    tables.write(skip=plan.gone)
    for table in plan.gone:
        path = folder / table
        path.unlink()
        how = rng.choice(["folder", "dangling", "empty", "fifo"])
        if how == "folder":
            path.mkdir()
        elif how == "dangling":
            path.symlink_to("nowhere.csv")
        elif how == "fifo":
            os.mkfifo(path)
        else:
            path.write_bytes(b"")
        wants.append(_Want(table, what=f"{table} that is a {how}"))
    problems = _data_check(folder)
    _fail(_compare(problems, wants, folder), f"{len(wants)} planted problems {wants!r}")


# Class 3 ---------------------------------------------------------------------------------------

#: Where a data set names things: (table, column).
NAME_SLOTS = [("actions.csv", "action"), ("actions.csv", "material"),
              ("shape_labels.csv", "name"), ("shape_labels.csv", "action"),
              ("spectra.csv", "reading"), ("material_labels.csv", "reading"),
              ("material_labels.csv", "object"), ("material_labels.csv", "material"),
              ("real_objects.csv", "name"), ("real_objects.csv", "reading"),
              ("real_objects.csv", "actions"), ("real_objects.csv", "material")]
#: What reads each table: an experiment, and whether ``toolsub train --data`` does.
READ_BY = {"actions.csv": ("exp1", True), "shape_labels.csv": ("exp1", True),
           "spectra.csv": ("exp2", True), "material_labels.csv": ("exp2", True),
           "real_objects.csv": ("exp3", False)}
#: The tables whose problems each experiment's own check lists.
EXPERIMENT_READS = {"exp1": ("actions.csv", "shape_labels.csv"),
                    "exp2": ("actions.csv", "spectra.csv", "material_labels.csv"),
                    "exp3": ("actions.csv", "spectra.csv", "real_objects.csv")}


def _splits_to_unknown(name: str) -> bool:
    from toolsub.own_tables import action_list

    return any(a.lower() not in ("turn", "wipe") for a in action_list(name))


def _plant_name(rng, t: _Tables, table: str, column: str) -> _Want:
    folder = t.folder
    if table == "actions.csv" and column == "action":
        name = _hostile_name(rng, "turn") if rng.random() > 0.15 else rng.choice(["mean", "Mean"])
        width = len(t.cells(table, t.header(table)))
        line = t.add(table, [name] + [rng.choice("01") for _ in range(width - 1)])
        return _Want(table, line, "action", _names_refused(name.lower(), "action"), name)
    if table == "actions.csv":
        name = _hostile_name(rng, "wood")
        head = t.header(table)
        for line in range(head, len(t.lines[table]) + 1):
            t.lines[table][line - 1] = _csv_line(t.cells(table, line) + [
                name if line == head else "0"])
        t.taken[table].add(head)
        return _Want(table, head, _ANY, _names_refused(name.lower(), "material"), name)
    if table == "shape_labels.csv":
        if column == "name":
            name = _hostile_name(rng, "rod_9") + rng.choice([".ply", ".ply", ""])
            try:                  # were the name let through, the cloud would be there
                target = folder / "point_clouds" / "ROD" / name
                if "/" not in name and name not in ("", ".", "..") and \
                        len(os.fsencode(name)) < 250:
                    shutil.copyfile(_known_cloud(folder, "rod_0.ply"), target)
            except OSError:
                pass
            line = t.add(table, [name, "turn", "train", "0"])
            return _Want(table, line, "name", _names_refused(name, "cloud"), name)
        name = _hostile_name(rng, "turn")
        return _Want(table, t.add(table, ["ball_0.ply", name, "train", "0"]), "action",
                     what=name)
    if table == "spectra.csv":
        name = _hostile_name(rng, "metal_0_r0")
        values = t.cells(table, t.header(table) + 1)[1:]
        return _Want(table, t.add(table, [name] + values), "reading",
                     _names_refused(name, "reading"), name)
    if table == "material_labels.csv":
        if column == "reading":
            name = _hostile_name(rng, "metal_0_r0")
            return _Want(table, t.add(table, [name, "metal_9", "metal", "test"]), "reading",
                         _names_refused(name, "reading"), name)
        line = rng.choice(t.rows(table, lambda c: c[3] == "test"))
        cells = t.cells(table, line)
        name = _hostile_name(rng, "metal_0" if column == "object" else "metal",
                             usable=bool if column == "object" else lambda n: True)
        cells[1 if column == "object" else 2] = name
        return _Want(table, t.put(table, line, cells), column,
                     _names_refused(name, "object") if column == "object" else "", name)
    line = rng.choice(t.rows(table, lambda c: c[0] in DISTRACTORS))
    cells = t.cells(table, line)
    column_at = ("name", "cloud", "reading", "actions", "material").index(column)
    name = _hostile_name(rng, {"name": "foam_stick", "reading": "foam_stick",
                               "actions": "fly", "material": "sponge"}[column],
                         usable=_splits_to_unknown if column == "actions" else lambda n: True)
    cells[column_at] = name
    text = {"name": lambda: _names_refused(name, "object"),
            "material": lambda: _names_refused(name.lower(), "material")}.get(column,
                                                                            lambda: "")()
    return _Want(table, t.put(table, line, cells), column, text, name,
                 many=column == "actions")


def gen_name_rule(data: bytes, tmp: Path, ctx: dict) -> None:
    """Class 3: names that break the one name rule (unicode, blanks, ``/``, ``..``, ``=cmd``,
    control characters, too long, empty, ``mean`` for an action) in each table's name columns:
    each refused by the check with its file, line and field (in the rule's words where the
    rule is what refuses it); and, sometimes, an experiment or ``toolsub train --data`` on the
    folder stops with exit 2 before writing anything (no results file, nothing outside)."""
    rng = _rng(data)
    folder = _example(tmp)
    tables = _Tables(folder)
    slots = rng.sample(NAME_SLOTS, rng.randint(1, 3))
    if ("actions.csv", "material") in slots and ("actions.csv", "action") in slots:
        slots.remove(("actions.csv", "action"))     # the header's column first, then rows
    wants = [_plant_name(rng, tables, *slot) for slot in slots]
    tables.write()
    problems = _data_check(folder)
    _fail(_compare(problems, wants, folder), f"names {[w.what for w in wants]!r} in "
                                             f"{slots}")
    if rng.random() < 0.3:
        experiment = READ_BY[rng.choice(slots)[0]][0]
        _refused_run(tmp, folder, wants, [sys.executable, "-m", "toolsub.runs", experiment],
                     experiment)
    elif any(READ_BY[s[0]][1] for s in slots) and rng.random() < 0.3:
        before = _tree(tmp, content=False)
        models = tmp / "m" / "a" / "b" / "models"
        code, _, err = _cli(["train", "--action", rng.choice(["turn", "wipe"]), "--data",
                             folder, "--no-estimate", "-o", models])
        changed = _changed(before, _tree(tmp, content=False))
        if code != 2 or changed:
            raise AssertionError(f"train --data on names {[w.what for w in wants]!r}: exit "
                                 f"{code}, wrote {changed[:5]}: {err[-300:]!r}")


def _child_env(tmp: Path, **extra) -> dict:
    """The environment of a child command: HOME an empty folder of ``tmp`` (checked to stay
    empty), the temporary folder one of ``tmp``, no cache or data folder of this run's."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("TOOLSUB_", "XDG_")) and
           k not in ("HOME", "TMPDIR", "KERAS_HOME", "MPLCONFIGDIR", "QUICK", "SEEDS",
                     "RESULTS", "SETS", "SET_SIZE")}
    for name in ("home", "tmpdir", "cwd"):
        (tmp / name).mkdir(exist_ok=True)
    env.update(HOME=str(tmp / "home"), TMPDIR=str(tmp / "tmpdir"), PYTHONPATH=str(HERE.parent),
               **{k: str(v) for k, v in extra.items()})
    return env


def _child(tmp: Path, argv, env: dict, timeout: float = 60):
    import subprocess

    try:
        out = subprocess.run([str(a) for a in argv], cwd=tmp / "cwd", env=env,
                             capture_output=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise AssertionError(f"{argv[-1]} ran past {timeout} s: it computed instead of "
                             f"refusing") from None
    err = out.stderr.decode("utf-8", "replace")
    if "Traceback" in err:
        raise AssertionError(f"{' '.join(map(str, argv))[-300:]!r}: exit {out.returncode} "
                             f"with a traceback ending {err.strip().splitlines()[-1]!r}")
    left = [p for p in ("home", "cwd") if any((tmp / p).iterdir())]
    if left:
        raise AssertionError(f"{argv[-1]} wrote in {left}: "
                             f"{[str(p.relative_to(tmp)) for p in (tmp / left[0]).rglob('*')][:5]}")
    return out.returncode, out.stdout.decode("utf-8", "replace"), err


def _refused_run(tmp: Path, folder: Path, wants, argv, what: str) -> None:
    """``argv`` (an experiment) on the data folder: exit 2, each problem of ``wants`` of the
    files it reads named with its file and line, no file written (in RESULTS or anywhere
    else but the temporary folder)."""
    depth = 12                  # deeper than any '..' of a name: what escapes stays in tmp
    results = tmp.joinpath("results", *[f"d{i}" for i in range(depth)], "out")
    results.mkdir(parents=True)
    env = _child_env(tmp, TOOLSUB_DATA_DIR=folder, RESULTS=results, QUICK=1, SEEDS=1,
                     MATERIAL_SEEDS=1, SETS=EXAMPLE_PLAN[0], SET_SIZE=EXAMPLE_PLAN[1])
    before = _tree(tmp, content=False)
    code, _, err = _child(tmp, argv, env)
    after = _tree(tmp, content=False)
    # The temporary folder may take caches; an empty folder is no output.
    written = [k for k in _changed(before, after) if not k.startswith("tmpdir") and
               after.get(k) != ("folder",)]
    issues = []
    if code != 2:
        issues.append(f"exit {code}")
    if written:
        issues.append(f"wrote {written[:5]}")
    reads = EXPERIMENT_READS[what]
    for want in wants:
        if want.file in reads and f"{folder / want.file}, line {want.line}" not in err:
            issues.append(f"{want!r} not named")
    _fail(issues, f"{what} on a data set with {[w.what for w in wants]!r}: {err[-400:]!r}")


# Class 4 ---------------------------------------------------------------------------------------

def gen_outputs_stay_inside(data: bytes, tmp: Path, ctx: dict) -> None:
    """Class 4: nothing is written outside the named output. An action named to climb out
    (``x/../../../../escaped``) makes an experiment and ``toolsub train --data`` stop with
    exit 2, no file anywhere; ``train -o DIR`` refuses a DIR that holds files but no model set
    (nothing in it changed); ``toolsub data example DIR`` on a full disk (RLIMIT_FSIZE in a
    child) is one line, exit 2, and leaves neither DIR nor a ``.part`` folder, and on a disk
    with room writes the whole example; into a DIR that is not new it refuses and changes
    nothing; no child command writes in HOME or its working folder."""
    rng = _rng(data)
    case = rng.choice(["escape", "escape", "foreign", "foreign", "full disk", "full disk",
                       "example over"])
    if case == "escape":
        folder = _example(tmp)
        tables = _Tables(folder)
        ups = rng.randint(1, 8)
        name = rng.choice([f"x{'/..' * ups}/escaped", f"{'../' * ups}escaped",
                           f"a/{'../' * ups}b", f"..{'/..' * ups}", f"turn/{'../' * ups}turn"])
        width = len(tables.cells("actions.csv", tables.header("actions.csv")))
        line = tables.add("actions.csv", [name] + ["1"] + ["0"] * (width - 2))
        for label, cloud in (("1", "rod_0.ply"), ("0", "ball_0.ply")):
            tables.add("shape_labels.csv", [cloud, name, "train", label])
        tables.write()
        want = _Want("actions.csv", line, "action", _names_refused(name, "action"), name)
        problems = _data_check(folder)
        # Its shape rows name an action that is not one: problems of their own.
        _fail(_compare(problems, [want], folder, tolerated=lambda p: p.field == "action" and
                       p.path.endswith("shape_labels.csv")), f"action {name!r}")
        if rng.random() < 0.5:
            experiment = rng.choice(["exp1", "exp2", "exp3"])
            _refused_run(tmp, folder, [want], [sys.executable, "-m", "toolsub.runs",
                                               experiment], experiment)
            return
        before = _tree(tmp, content=False)
        models = tmp.joinpath("m", *[f"d{i}" for i in range(10)], "models")
        argv = ["train", "--action", rng.choice(["turn", name]), "--no-estimate", "-o", models]
        argv += ["--data", folder] if rng.random() < 0.6 else [
            "--suitable", _known_cloud(folder, "rod_0.ply"), _known_cloud(folder, "rod_1.ply"),
            "--unsuitable", _known_cloud(folder, "ball_0.ply")]
        if "--suitable" in argv and argv[2] == "turn":
            argv[2] = name
        code, _, err = _cli(argv)
        changed = _changed(before, _tree(tmp, content=False))
        if code != 2 or changed:
            raise AssertionError(f"train with the action {name!r}: exit {code}, wrote "
                                 f"{changed[:5]}: {err[-300:]!r}")
    elif case == "foreign":
        _foreign_model_folder(rng, tmp)
    elif case == "full disk":
        _example_on_full_disk(rng, tmp)
    else:
        target = tmp / "out" / "mine"
        target.parent.mkdir()
        how = rng.choice(["full", "file", "link to a file", "link to a folder"])
        if how == "full":
            target.mkdir()
            (target / rng.choice(["notes.txt", ".hidden", "actions.csv"])).write_text("mine\n")
        elif how == "file":
            target.write_text("mine\n")
        else:
            elsewhere = tmp / "elsewhere"
            elsewhere.mkdir()
            if how == "link to a file":
                (elsewhere / "f.txt").write_text("mine\n")
                target.symlink_to(elsewhere / "f.txt")
            else:
                (elsewhere / "notes.txt").write_text("mine\n")
                target.symlink_to(elsewhere)
        before = _tree(tmp)
        code, _, err = _cli(["data", "example", target])
        changed = _changed(before, _tree(tmp))
        if code != 2 or changed or len(err.strip().splitlines()) != 1:
            raise AssertionError(f"data example over a {how}: exit {code}, changed "
                                 f"{changed[:5]}: {err!r}")


#: Names a user's own files in a model-set folder may have (some look like a model set's).
USER_FILES = ["notes.txt", ".hidden", "shape_turn-0123456789ab.npz", "manifest.json.bak",
              "=x.csv", "README", "old.npz", "material_stir-000000000000.npz"]


def _foreign_model_folder(rng: random.Random, tmp: Path) -> None:
    folder = tmp / "models"
    folder.mkdir()
    for name in rng.sample(USER_FILES, rng.randint(1, 4)):
        (folder / name).write_bytes(os.urandom(rng.randint(0, 300)))
    if rng.random() < 0.3:
        (folder / "sub").mkdir()
        (folder / "sub" / "kept.txt").write_text("mine\n")
    if rng.random() < 0.2:
        (folder / "link").symlink_to(tmp)
    manifest = rng.choice([None, None, "folder", "garbage", "dangling", "empty"])
    if manifest == "folder":
        (folder / "manifest.json").mkdir()
    elif manifest == "garbage":
        (folder / "manifest.json").write_bytes(rng.choice([b"{}", b"[]", b"not json",
                                                            b'{"format": 1}']))
    elif manifest == "dangling":
        (folder / "manifest.json").symlink_to("nowhere.json")
    elif manifest == "empty":
        (folder / "manifest.json").write_bytes(b"")
    data = _example(tmp)
    before = _tree(tmp)
    argv = ["train", "--action", rng.choice(["turn", "wipe", "ladle"]), "--no-estimate",
            "-o", folder]
    if rng.random() < 0.5 and argv[2] != "ladle":
        argv += ["--data", data]
    else:
        argv += ["--suitable", _known_cloud(data, "rod_0.ply"), _known_cloud(data, "rod_1.ply"),
                 "--unsuitable", _known_cloud(data, "ball_0.ply")]
    start = time.perf_counter()
    code, _, err = _cli(argv)
    changed = _changed(before, _tree(tmp))
    if code != 2 or changed or time.perf_counter() - start > CHECK_SECONDS:
        raise AssertionError(f"train -o a folder of other files (manifest: {manifest}): exit "
                             f"{code} after {time.perf_counter() - start:.1f} s, changed "
                             f"{changed[:5]}: {err[-300:]!r}")


def _example_on_full_disk(rng: random.Random, tmp: Path) -> None:
    sizes = [info[1] for info in _tree(_example_root()).values() if info[0] == "file"]
    room = rng.choice([0, rng.randint(1, 64), rng.randint(65, max(sizes) - 1), max(sizes) * 2])
    parent = tmp / "out"
    parent.mkdir()
    target = parent.joinpath(*[f"p{i}" for i in range(rng.choice([0, 0, 2]))], "mine")
    code_text = ("import resource, sys\n"
                 f"resource.setrlimit(resource.RLIMIT_FSIZE, ({room}, {room}))\n"
                 "from toolsub.cli import main\n"
                 f"sys.exit(main(['data', 'example', {str(target)!r}]))\n")
    code, out, err = _child(tmp, [sys.executable, "-c", code_text], _child_env(tmp))
    left = [str(p.relative_to(tmp)) for p in parent.rglob("*")]
    if room > max(sizes):
        made = _tree(target)
        if code != 0 or made != _tree(_EXAMPLE[0]):
            raise AssertionError(f"data example with room: exit {code}, "
                                 f"{len(made)} entries: {err[-300:]!r}")
        return
    lines = err.strip().splitlines()
    stray = [p for p in left if not (tmp / p).is_dir() or p.endswith(".part") or
             p.endswith("mine")]
    if code != 2 or len(lines) != 1 or not lines[0].startswith("toolsub:") or stray:
        raise AssertionError(f"data example on a disk of {room} bytes a file: exit {code}, "
                             f"left {stray[:5]}, stderr {err[-600:]!r}")


def gen_model_set_kept(data: bytes, tmp: Path, ctx: dict) -> None:
    """Class 4: ``toolsub train -o SET`` (a real training of the default shape method on
    three clouds, shape only: a fraction of a second) into a model set that also holds a
    user's files adds (or replaces) the action and leaves every file its manifest did not name
    as it was, no ``.part`` or staging file, and nothing outside SET."""
    rng = _rng(data)
    folder = tmp / "set"
    shutil.copytree(ctx["models"], folder)
    names = rng.sample(USER_FILES, rng.randint(1, 4))
    if rng.random() < 0.1:      # what a save stages its model files as
        names.append(rng.choice([".shape_ladle.npz.staging", ".shape_stir.npz.staging"]))
    for name in names:
        (folder / name).write_bytes(os.urandom(rng.randint(0, 300)))
    clouds = tmp / "clouds"
    for i in range(3):
        _cloud(clouds / f"c{i}.ply", rng)
    mine = {k: v for k, v in _tree(folder).items() if k in names}
    outside = {k: v for k, v in _tree(tmp).items() if not k.startswith("set")}
    action = rng.choice(["ladle", "stir"])
    code, _, err = _cli(["train", "--action", action, "--suitable", clouds / "c0.ply",
                         clouds / "c1.ply", "--unsuitable", clouds / "c2.ply", "--no-estimate",
                         "-o", folder])
    after = _tree(folder)
    issues = []
    if code != 0:
        issues.append(f"exit {code}: {err[-300:]!r}")
    lost = [k for k, v in mine.items() if after.get(k) != v]
    if lost:
        issues.append(f"the user's files {lost} changed or gone")
    left = [k for k in after if k.endswith((".part", ".staging")) and k not in names]
    if left:
        issues.append(f"left {left}")
    now = {k: v for k, v in _tree(tmp).items() if not k.startswith("set")}
    if _changed(outside, now):
        issues.append(f"wrote outside the set: {_changed(outside, now)[:5]}")
    manifest = json.loads((folder / "manifest.json").read_text()) if code == 0 else {}
    if code == 0 and {e["action"] for e in manifest["models"]} != {"stir", action}:
        issues.append(f"the set has {[e['action'] for e in manifest['models']]}")
    _fail(issues, f"train {action} into a set with {names}")


# Class 5 ---------------------------------------------------------------------------------------

_FORMULA_LEADS = ("=", "+", "-", "@")


def gen_formula_names(data: bytes, tmp: Path, ctx: dict) -> None:
    """Class 5: a results' frame (``toolsub.io.writers.write_frame``) of names, some starting
    like a formula (``= + - @``), in text columns of every kind (object, string, category,
    mixed with numbers and gaps) beside number columns: every such name is written with a
    leading ``'`` and reads back as itself, every other cell as it was, numbers unprefixed."""
    import csv

    import pandas as pd

    from toolsub.io.text import from_spreadsheet_safe
    from toolsub.io.writers import write_frame

    rng = _rng(data)
    n = rng.randint(1, 12)
    bodies = ["1+2", "cmd|' /C calc'!A0", "SUM(A1:A9)", 'HYPERLINK("http://x","y")', "x", "",
              "1", "rod_0.ply", "a,b", 'a"b', "a\nb"]

    def name():
        lead = rng.choice(list(_FORMULA_LEADS) + ["", "", "", " =", "'", "==", "+-"])
        return lead + rng.choice(bodies)

    columns = {}
    for i in range(rng.randint(1, 4)):
        values = [name() for _ in range(n)]
        kind = rng.choice(["object", "string", "category", "mixed"])
        if kind == "mixed":
            values = [rng.choice([v, None, float("nan"), -rng.randint(1, 9), 2.5]) for v in values]
            columns[f"text{i}"] = pd.Series(values, dtype=object)
        else:
            columns[f"text{i}"] = pd.Series(values, dtype=kind)
    columns["score"] = [rng.uniform(-5, 5) for _ in range(n)]
    columns["rank"] = [-rng.randint(0, 9) for _ in range(n)]
    frame = pd.DataFrame(columns)
    path = tmp / "scores.csv"
    write_frame(frame, path)
    rows = list(csv.reader(io.StringIO(path.read_text(encoding="utf-8"), newline="")))
    issues = []
    header = rows[0]
    if header != list(frame.columns):
        issues.append(f"header {header}")
    if len(rows) != n + 1:
        issues.append(f"{len(rows) - 1} rows for {n}")
    for r, row in enumerate(rows[1:]):
        for c, column in enumerate(frame.columns):
            value, cell = frame[column].iloc[r], row[c] if c < len(row) else None
            if isinstance(value, str):
                if value.startswith(_FORMULA_LEADS) and cell != "'" + value:
                    issues.append(f"{column}: {value!r} written {cell!r}")
                elif not value.startswith(_FORMULA_LEADS) and cell != value:
                    issues.append(f"{column}: {value!r} written {cell!r}")
                elif from_spreadsheet_safe(cell) != value and not value.startswith("'"):
                    issues.append(f"{column}: {cell!r} reads back as "
                                  f"{from_spreadsheet_safe(cell)!r}, not {value!r}")
            elif column in ("score", "rank") or isinstance(value, (int, float)):
                if value is None or (isinstance(value, float) and value != value):
                    if cell != "":
                        issues.append(f"{column}: a gap written {cell!r}")
                elif cell is None or cell.startswith("'") or \
                        abs(float(cell) - float(value)) > 1e-5 * max(1, abs(float(value))):
                    issues.append(f"{column}: the number {value!r} written {cell!r}")
    _fail(issues, "write_frame")


#: Generators that build large inputs run once in this many rounds.
BIG_EVERY = 8


def semantic_targets(models: Path) -> dict:
    ctx = {"models": models}

    def bind(generator):
        def target(data: bytes, tmp: Path) -> None:
            generator(data, tmp, ctx)
        target.generator = generator
        return target

    table = {name: bind(function) for name, function in [
        ("gen_output_is_input", gen_output_is_input), ("gen_far_cloud", gen_far_cloud),
        ("gen_count_mismatch", gen_count_mismatch), ("gen_valid_meshes", gen_valid_meshes),
        ("gen_scio_semantics", gen_scio_semantics), ("gen_train_checks", gen_train_checks),
        ("gen_odd_names", gen_odd_names), ("gen_unwritable_output", gen_unwritable_output),
        ("gen_broken_pipe", gen_broken_pipe), ("gen_hostile_model_set", gen_hostile_model_set),
        ("gen_header_load", gen_header_load), ("gen_big_ascii", gen_big_ascii),
        ("gen_big_scio", gen_big_scio), ("gen_sparse", gen_sparse),
        ("gen_hostile_table_bytes", gen_hostile_table_bytes),
        ("gen_every_problem_listed", gen_every_problem_listed),
        ("gen_name_rule", gen_name_rule), ("gen_outputs_stay_inside", gen_outputs_stay_inside),
        ("gen_model_set_kept", gen_model_set_kept), ("gen_formula_names", gen_formula_names)]}
    for name in ("gen_big_ascii", "gen_big_scio", "gen_header_load", "gen_sparse"):
        table[name].big = True
    return table


# --- the run -----------------------------------------------------------------------------------

def check(name: str, target, data: bytes, max_seconds: float) -> str | None:
    """None if ``data`` keeps the rules, else what went wrong."""
    with tempfile.TemporaryDirectory(prefix="toolsub-fuzz-") as tmp:
        start = time.perf_counter()
        try:
            target(data, Path(tmp))
        except ToolsubError:
            pass
        except Exception:  # noqa: BLE001  (anything else breaks the rule)
            return traceback.format_exc(limit=6)
        elapsed = time.perf_counter() - start
    if elapsed > max_seconds:
        return f"took {elapsed:.1f} s (limit {max_seconds} s)"
    return None


def record(name: str, data: bytes, problem: str) -> Path:
    folder = CORPUS / name
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{hashlib.sha256(data).hexdigest()[:16]}.bin"
    path.write_bytes(data)
    (path.with_suffix(".txt")).write_text(relative_paths(problem))
    return path


def relative_paths(text: str) -> str:
    """``text`` with this checkout's and the interpreter's folders cut from its file paths,
    so that a recorded traceback names files relative to the repository."""
    for folder, label in ((HERE.parent, ""), (Path(sys.prefix), "<python>/"),
                          (Path(sys.base_prefix), "<python>/"),
                          (Path(tempfile.gettempdir()), "<tmp>/")):
        text = text.replace(f"{folder}/", label)
    return text


def run(seconds: float, seed: int, max_seconds: float, save: bool) -> dict:
    work = Path(tempfile.mkdtemp(prefix="toolsub-fuzz-seeds-"))
    try:
        seeds = seed_files(work)
        models = tiny_model_set(work / "models")
        good_cloud = write_ply(work / "good.ply",
                               np.random.default_rng(2).normal(size=(50, 3)).astype(np.float32))
        good_scans = work / "good.csv"
        good_scans.write_bytes(seeds["scio"][0].replace(b"a,", b"good,", 1))
        table = targets(models, good_cloud, good_scans)
        rng = random.Random(seed)
        counts = {name: 0 for name in table}
        failures = []
        worst_time = {"seconds": 0.0, "target": None}
        worst_memory = {"mb": 0.0, "target": None}
        deadline = time.perf_counter() + seconds
        rounds = 0
        while time.perf_counter() < deadline:
            rounds += 1
            for name, target in table.items():
                generator = getattr(target, "generator", None)
                if generator is None and not seeds.get(name):
                    continue
                if getattr(target, "big", False) and rounds % BIG_EVERY != 1:
                    continue
                data = rng.randbytes(8) if generator is not None else \
                    mutate(rng.choice(seeds[name]), rng)
                if LAST_INPUT is not None:  # a crash of the process leaves its input here
                    LAST_INPUT.write_bytes(name.encode() + b"\n" + data)
                reset_peak_memory()
                start = time.perf_counter()
                problem = check(name, target, data, max_seconds)
                elapsed = time.perf_counter() - start
                peak = peak_memory_kb() / 1024
                counts[name] += 1
                if elapsed > worst_time["seconds"]:
                    worst_time = {"seconds": round(elapsed, 2), "target": name}
                if peak > worst_memory["mb"]:
                    worst_memory = {"mb": round(peak, 1), "target": name}
                if problem is None and peak > 1024:
                    problem = f"peak memory {peak:.0f} MB (limit 1024 MB)"
                if problem is not None:
                    failures.append({"target": name, "problem": problem.splitlines()[-1],
                                     "file": str(record(name, data, problem)) if save else
                                     None})
                if time.perf_counter() > deadline:
                    break
        peak_mb = max(peak_memory_kb() / 1024, worst_memory["mb"])
        return {"inputs": counts, "failures": failures, "peak_rss_mb": round(peak_mb, 1),
                "worst_input_memory": worst_memory, "worst_input_time": worst_time}
    finally:
        shutil.rmtree(work, ignore_errors=True)


def reset_peak_memory() -> None:
    """Start this process's peak resident memory afresh (Linux: VmHWM := VmRSS), so that
    each input's own peak is measured."""
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
    except OSError:
        pass


def peak_memory_kb() -> int:
    """This process's peak resident memory (VmHWM: unlike ru_maxrss, not inherited from the
    process that started it)."""
    try:
        status = Path("/proc/self/status").read_text()
        return int(re.search(r"VmHWM:\s+(\d+)", status).group(1))
    except (OSError, AttributeError):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=600)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-seconds", type=float, default=5.0)
    parser.add_argument("--max-memory-mb", type=int, default=2048)
    parser.add_argument("--keep-last", type=Path, help="write each input here before running it")
    parser.add_argument("--no-save", action="store_true",
                        help="do not write failing inputs to tests/fuzz_corpus/")
    args = parser.parse_args()
    global LAST_INPUT
    LAST_INPUT = args.keep_last
    limit = args.max_memory_mb << 20
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    os.environ.setdefault("TOOLSUB_CACHE", tempfile.mkdtemp(prefix="toolsub-fuzz-cache-"))
    report = run(args.seconds, args.seed, args.max_seconds, save=not args.no_save)
    print(json.dumps(report, indent=1))
    ok = not report["failures"] and report["peak_rss_mb"] < 1024
    print(f"fuzz: {sum(report['inputs'].values())} inputs, {len(report['failures'])} broke a "
          f"rule, peak memory {report['peak_rss_mb']} MB (worst input "
          f"{report['worst_input_memory']['mb']} MB, {report['worst_input_memory']['target']}), "
          f"slowest input {report['worst_input_time']['seconds']} s "
          f"({report['worst_input_time']['target']}): {'ok' if ok else 'FAILED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
