"""The fuzz harness as tests: its found cases replayed, a CI-sized run, and structured PLY
headers from hypothesis (the long run is `make fuzz`)."""

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fuzz
from toolsub.errors import DataFormatError
from toolsub.io.ply import read_points

HERE = Path(__file__).resolve().parent
CASES = sorted((HERE / "fuzz_corpus").glob("*/*.bin"))


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    work = tmp_path_factory.mktemp("fuzz")
    seeds = fuzz.seed_files(work)
    good_scans = work / "good.csv"
    good_scans.write_bytes(seeds["scio"][0].replace(b"a,", b"good,", 1))
    good_cloud = fuzz.write_ply(work / "good.ply",
                                np.random.default_rng(2).normal(size=(50, 3)).astype(np.float32))
    return fuzz.targets(fuzz.tiny_model_set(work / "models"), good_cloud, good_scans)


@pytest.mark.parametrize("case", CASES, ids=[f"{c.parent.name}/{c.stem}" for c in CASES])
def test_found_cases_keep_the_rules(table, case):
    assert fuzz.check(case.parent.name, table[case.parent.name], case.read_bytes(), 5.0) is None


@pytest.mark.slow
def test_a_ci_sized_fuzz_run_finds_nothing():
    out = subprocess.run([sys.executable, str(HERE / "fuzz.py"), "--seconds", "10", "--seed",
                          "7", "--no-save"], capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert "0 broke a rule" in out.stdout


TYPES = ["char", "uchar", "short", "ushort", "int", "uint", "float", "double", "int8", "uint32",
         "float32", "bogus"]
properties = st.lists(st.one_of(
    st.tuples(st.just("scalar"), st.sampled_from(TYPES), st.sampled_from("xyzwrgb")),
    st.tuples(st.just("list"), st.sampled_from(TYPES), st.sampled_from(TYPES))), max_size=5)
elements = st.lists(st.tuples(st.sampled_from(["vertex", "face", "camera", "edge"]),
                              st.integers(-2, 2 ** 40), properties), max_size=4)


@settings(max_examples=300, deadline=2000)
@given(fmt=st.sampled_from(["ascii", "binary_little_endian", "binary_big_endian", "odd"]),
       declared=elements, body=st.binary(max_size=300), comment=st.booleans())
def test_structured_headers_either_read_or_fail_cleanly(fmt, declared, body, comment):
    lines = ["ply", f"format {fmt} 1.0"] + (["comment end_header"] if comment else [])
    for name, count, props in declared:
        lines.append(f"element {name} {count}")
        for kind, a, b in props:
            lines.append(f"property {a} {b}" if kind == "scalar" else f"property list {a} {b} i")
    data = ("\n".join(lines) + "\nend_header\n").encode() + body
    with tempfile.NamedTemporaryFile(suffix=".ply") as fh:
        fh.write(data)
        fh.flush()
        try:
            points = read_points(fh.name)
        except DataFormatError:
            return
    assert points.ndim == 2 and points.shape[1] == 3 and len(points) > 0
    assert np.isfinite(points).all()
