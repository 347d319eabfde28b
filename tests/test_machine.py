"""toolsub.machine: the record of where a run computes, its summary line and the comparison of
two records. Fast: TensorFlow is never imported here (a stand-in module plays it)."""

import copy
import json
import sys
import types

import pytest

from toolsub import machine
from toolsub.machine import machine_differences, machine_record, machine_summary

KEYS = {"cpu", "platform", "python", "numpy", "scipy", "blas", "env", "tensorflow"}

#: A full record as a run.json would hold it (made on an x86-64 machine with TensorFlow).
FULL = {
    "cpu": {"model": "AMD EPYC 7B13", "vendor": "AuthenticAMD", "logical_cores": 2,
            "usable_cores": 2, "flags": {"avx": True, "avx2": True, "avx512f": False,
                                         "fma": True}},
    "platform": {"system": "Linux", "release": "6.1", "machine": "x86_64",
                 "platform": "Linux-6.1-x86_64", "libc": "glibc 2.36"},
    "python": {"version": "3.11.2", "implementation": "CPython"},
    "numpy": {"version": "2.4.6"},
    "scipy": {"version": "1.17.1"},
    "blas": [{"user_api": "blas", "internal_api": "openblas", "version": "0.3.27",
              "architecture": "Haswell", "threading_layer": "pthreads", "num_threads": 2,
              "library": "libscipy_openblas64_-ff651d7f.so", "package": "numpy"},
             {"user_api": "openmp", "internal_api": "openmp", "version": None,
              "architecture": None, "threading_layer": None, "num_threads": 2,
              "library": "libgomp.so.1"}],
    "env": {},
    "tensorflow": {"version": "2.21.0", "build": {"is_cuda_build": False},
                   "onednn_opts_env": None, "onednn_enabled": True},
}


@pytest.fixture
def no_tensorflow(monkeypatch):
    """TensorFlow not imported, whatever ran before in this process."""
    monkeypatch.delitem(sys.modules, "tensorflow", raising=False)


def test_record_is_json_ready_and_has_the_keys(no_tensorflow):
    record = machine_record()
    assert set(record) == KEYS
    assert json.loads(json.dumps(record)) == record
    assert set(record["cpu"]) == {"model", "vendor", "logical_cores", "usable_cores", "flags"}
    assert set(record["cpu"]["flags"]) == set(machine.FLAGS)
    assert record["cpu"]["logical_cores"] >= 1
    assert record["numpy"]["version"] and record["python"]["version"]
    assert record["tensorflow"] == machine.NOT_LOADED  # never imported on its own
    assert "tensorflow" not in sys.modules


def test_record_describes_the_blas_when_threadpoolctl_is_there(no_tensorflow):
    pytest.importorskip("threadpoolctl")
    blas = machine_record()["blas"]
    assert blas and all({"internal_api", "version", "architecture", "num_threads",
                         "library", "package"} <= set(lib) for lib in blas)
    assert any(lib["user_api"] == "blas" for lib in blas)


def test_record_keeps_the_kernel_environment(no_tensorflow, monkeypatch):
    monkeypatch.setenv("OPENBLAS_CORETYPE", "Haswell")
    monkeypatch.delenv("OPENBLAS_L2_SIZE", raising=False)
    env = machine_record()["env"]
    assert env["OPENBLAS_CORETYPE"] == "Haswell" and "OPENBLAS_L2_SIZE" not in env


def test_failing_probes_give_none(no_tensorflow, monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "threadpoolctl", None)  # `import threadpoolctl` fails
    monkeypatch.setattr(machine, "CPUINFO", tmp_path / "no-cpuinfo")
    monkeypatch.setattr(machine.platform, "processor", lambda: "")

    def broken():
        raise RuntimeError("no features")

    monkeypatch.setattr(machine, "_numpy_cpu_features", broken)
    record = machine_record()
    assert record["blas"] is None
    assert record["cpu"]["model"] is None and record["cpu"]["vendor"] is None
    assert record["cpu"]["flags"] == {flag: None for flag in machine.FLAGS}
    json.dumps(record)


def test_flags_fall_back_to_numpy_without_cpuinfo(monkeypatch, tmp_path):
    monkeypatch.setattr(machine, "CPUINFO", tmp_path / "no-cpuinfo")
    monkeypatch.setattr(machine, "_numpy_cpu_features",
                        lambda: {"AVX": True, "AVX2": True, "AVX512F": False, "FMA3": True})
    assert machine._cpu()["flags"] == {"avx": True, "avx2": True, "avx512f": False, "fma": True}


def test_cpuinfo_is_read_for_model_and_flags(monkeypatch, tmp_path):
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nvendor_id\t: GenuineIntel\nmodel name\t: Xeon X\n"
                       "flags\t\t: fpu sse2 avx avx2 avx512f\n\nprocessor\t: 1\n"
                       "model name\t: other\n")
    monkeypatch.setattr(machine, "CPUINFO", cpuinfo)
    cpu = machine._cpu()
    assert cpu["model"] == "Xeon X" and cpu["vendor"] == "GenuineIntel"
    assert cpu["flags"] == {"avx": True, "avx2": True, "avx512f": True, "fma": False}


def _fake_tensorflow(build_info):
    tf = types.ModuleType("tensorflow")
    tf.__version__ = "2.21.0"
    tf.sysconfig = types.SimpleNamespace(get_build_info=build_info)
    return tf


def test_loaded_tensorflow_is_described(monkeypatch):
    monkeypatch.setitem(sys.modules, "tensorflow", _fake_tensorflow(
        lambda: {"is_cuda_build": False, "is_rocm_build": False, "odd": object()}))
    monkeypatch.setenv("TF_ENABLE_ONEDNN_OPTS", "0")
    tf = machine_record()["tensorflow"]
    assert tf["version"] == "2.21.0" and tf["build"]["is_cuda_build"] is False
    assert isinstance(tf["build"]["odd"], str)  # made JSON-ready
    assert tf["onednn_opts_env"] == "0" and tf["onednn_enabled"] is False


def test_a_failing_tensorflow_build_info_gives_none(monkeypatch):
    def broken():
        raise AttributeError("no build info")

    monkeypatch.setitem(sys.modules, "tensorflow", _fake_tensorflow(broken))
    assert machine_record()["tensorflow"]["build"] is None


def test_summary_of_a_full_record():
    assert machine_summary(FULL) == ("AMD EPYC 7B13 (2 of 2 cores, avx2, fma), OpenBLAS 0.3.27 "
                                     "Haswell kernel, TensorFlow 2.21.0 CPU (oneDNN)")


@pytest.mark.parametrize("record", [{}, {"cpu": None}, {"cpu": {"flags": "avx"}},
                                    {"blas": "odd", "tensorflow": "not loaded"}])
def test_summary_of_empty_or_partial_records(record):
    assert machine_summary(record) == "unknown machine"


def test_summary_of_a_partial_record():
    record = {"cpu": {"model": "Xeon"}, "blas": FULL["blas"]}
    assert machine_summary(record) == "Xeon, OpenBLAS 0.3.27 Haswell kernel"


def test_summary_of_this_machine(no_tensorflow):
    line = machine_summary(machine_record())
    assert line and "\n" not in line and "TensorFlow" not in line


def test_no_differences_for_identical_records(no_tensorflow):
    assert machine_differences(FULL, copy.deepcopy(FULL)) == []
    here = machine_record()
    assert machine_differences(here, machine_record()) == []


def test_differences_find_a_changed_kernel():
    other = copy.deepcopy(FULL)
    other["blas"][0]["architecture"] = "SkylakeX"
    assert machine_differences(FULL, other) == [
        "BLAS kernel (OpenBLAS of numpy): Haswell vs SkylakeX"]


def test_differences_find_cpu_flags_and_tensorflow():
    other = copy.deepcopy(FULL)
    other["cpu"]["model"] = "Intel Xeon"
    other["cpu"]["flags"]["avx512f"] = True
    other["tensorflow"]["version"] = "2.20.0"
    other["env"]["OPENBLAS_CORETYPE"] = "Haswell"
    assert machine_differences(FULL, other) == [
        "CPU model: AMD EPYC 7B13 vs Intel Xeon", "CPU flag avx512f: False vs True",
        "OPENBLAS_CORETYPE: unset vs Haswell", "TensorFlow: 2.21.0 vs 2.20.0"]


def test_differences_skip_what_either_record_lacks():
    older = {"cpu": {"model": "AMD EPYC 7B13"}, "tensorflow": "not loaded"}
    assert machine_differences(older, FULL) == []
    assert machine_differences({}, FULL) == machine_differences(FULL, {}) == []


def test_differences_find_a_missing_blas_library():
    other = copy.deepcopy(FULL)
    other["blas"].insert(0, {"user_api": "blas", "internal_api": "mkl", "version": "2024.1",
                             "architecture": None, "library": "libmkl_rt.so"})
    assert machine_differences(FULL, other) == [
        "BLAS libraries: OpenBLAS 0.3.27 Haswell kernel vs OpenBLAS 0.3.27 Haswell kernel + "
        "MKL 2024.1"]


def test_summary_joins_the_versions_of_one_kernel():
    record = copy.deepcopy(FULL)
    record["blas"].append({**FULL["blas"][0], "version": "0.3.30", "package": "scipy"})
    assert "OpenBLAS 0.3.27 + 0.3.30 Haswell kernel, TensorFlow" in machine_summary(record)


def test_blas_pairing_ignores_load_order():
    scipy_blas = {**FULL["blas"][0], "version": "0.3.30", "architecture": "Zen",
                  "library": "libscipy_openblas-6cdc3b4a.so", "package": "scipy"}
    a, b = copy.deepcopy(FULL), copy.deepcopy(FULL)
    a["blas"].append(scipy_blas)
    b["blas"].insert(0, scipy_blas)  # loaded first, as when TensorFlow was imported first
    assert machine_differences(a, b) == []
    assert machine_summary(a) == machine_summary(b)
    assert "OpenBLAS 0.3.27 Haswell kernel + OpenBLAS 0.3.30 Zen kernel" in machine_summary(a)


def test_garbage_records_neither_raise_nor_differ():
    garbage = {"cpu": {"model": ["x"], "flags": {"avx": [1]}, "logical_cores": "two"},
               "blas": [{"user_api": "blas", "internal_api": ["odd"], "architecture": {}},
                        "not a dict"],
               "env": {"OPENBLAS_CORETYPE": None}, "tensorflow": {"version": 2, "build": []}}
    assert machine_summary(garbage)
    assert isinstance(machine_differences(garbage, FULL), list)
    assert machine_differences(garbage, copy.deepcopy(garbage)) == []
