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
  2048), so an attempt to allocate what a file merely announces fails the run, and the peak
  resident memory is reported (and must stay under 1 GB).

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
    from toolsub.models import SuperquadricScorer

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
    scorer = SuperquadricScorer(k=2).fit(rng.normal(size=(6, 4)), np.arange(6) % 2)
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
    }


def tiny_model_set(folder: Path) -> Path:
    """A model set whose "stir" tool model needs no training (nearest-neighbour scorers)."""
    from toolsub.features.steps import SCIO_WAVELENGTHS, DerivativeStep, EsfStep, Features
    from toolsub.models import SuperquadricScorer
    from toolsub.modelset import ModelSet
    from toolsub.toolmodel import ModalityModel, ToolModel

    rng = np.random.default_rng(1)
    shape = SuperquadricScorer(k=1).fit(Features("esf", rng.uniform(size=(4, 640))),
                                        np.array([1, 1, 0, 0]))
    material = SuperquadricScorer(k=1).fit(
        Features("spectrum-derivative", rng.normal(size=(4, 331))), np.array([1, 0, 1, 0]))
    model = ToolModel("stir", ModalityModel(shape, EsfStep()),
                      ModalityModel(material, DerivativeStep(SCIO_WAVELENGTHS)))
    return ModelSet([model]).save(folder)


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
        deadline = time.perf_counter() + seconds
        while time.perf_counter() < deadline:
            for name, target in table.items():
                if not seeds.get(name):
                    continue
                data = mutate(rng.choice(seeds[name]), rng)
                if LAST_INPUT is not None:  # a crash of the process leaves its input here
                    LAST_INPUT.write_bytes(name.encode() + b"\n" + data)
                problem = check(name, target, data, max_seconds)
                counts[name] += 1
                if problem is not None:
                    failures.append({"target": name, "problem": problem.splitlines()[-1],
                                     "file": str(record(name, data, problem)) if save else
                                     None})
        peak_mb = peak_memory_kb() / 1024
        return {"inputs": counts, "failures": failures, "peak_rss_mb": round(peak_mb, 1)}
    finally:
        shutil.rmtree(work, ignore_errors=True)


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
          f"rule, peak memory {report['peak_rss_mb']} MB: {'ok' if ok else 'FAILED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
