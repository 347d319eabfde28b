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
    import html as html_module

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
        ("gen_big_scio", gen_big_scio), ("gen_sparse", gen_sparse)]}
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
