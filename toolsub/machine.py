"""Where a run computes: the CPU, BLAS and TensorFlow build beneath the numbers.

>>> record = machine_record()            # JSON-ready dict: keep it in run.json as "machine"
>>> machine_summary(record)              # one line for a report header
'AMD EPYC (2 of 2 cores, avx2, fma), OpenBLAS 0.3.31.188.0 + 0.3.30 Haswell kernel'
>>> machine_differences(json.loads(Path("results/exp1/run.json").read_text())["machine"],
...                     machine_record())  # [] on the same machine, else what differs
['BLAS kernel (OpenBLAS of numpy): SkylakeX vs Haswell']

Why it exists: the experiments' numbers depend on the machine, not only on the code and the
seeds. OpenBLAS picks a kernel for the CPU it finds (Haswell, SkylakeX, Zen, ...), oneDNN and
Eigen in TensorFlow pick code paths by instruction set (AVX2, AVX-512, FMA), and each path
sums in its own order, so floating-point results differ in the last bits; training amplifies
those bits, and a run on another x86-64 machine moved some results by up to 2 points. Each
machine is reproducible on its own (same machine, same code, same numbers); two machines need
not agree. The code fingerprint says which code made a result; this record says where, so a
report can say "computed on another machine than this one" rather than leave a reader to hunt
for a bug.

Every probe is wrapped: a missing library, file or function gives None for that value, never
an exception, because a record is taken at the end of a long run and must not lose it.
TensorFlow is described only when it is already imported (importing it costs seconds), or when
asked with ``machine_record(tensorflow=True)``.
"""

from __future__ import annotations

import os
import platform
import sys
from pathlib import Path

#: Read for the CPU's model name and flags (Linux); elsewhere platform and numpy answer.
CPUINFO = Path("/proc/cpuinfo")

#: The instruction-set extensions that decide which numeric kernels run.
FLAGS = ("avx", "avx2", "avx512f", "fma")

#: Environment variables recorded when set: they choose the BLAS kernel, the oneDNN code path,
#: MKL's reproducibility mode, or the thread counts (which can change summation order).
ENV_VARS = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
            "MKL_NUM_THREADS", "MKL_CBWR", "ONEDNN_MAX_CPU_ISA", "TF_ENABLE_ONEDNN_OPTS")

#: Of those, the ones that change which kernel computes (compared by machine_differences).
KERNEL_ENV_VARS = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "MKL_CBWR", "ONEDNN_MAX_CPU_ISA")

NOT_LOADED = "not loaded"

# numpy's names for the FLAGS in its runtime CPU-feature table (used without /proc/cpuinfo).
_NUMPY_FLAG_NAMES = {"avx": "AVX", "avx2": "AVX2", "avx512f": "AVX512F", "fma": "FMA3"}


def _probe(function, *args):
    """``function(*args)``, or None if it raises: no probe may break the record."""
    try:
        return function(*args)
    except Exception:
        return None


def _json_value(value):
    """``value`` as JSON can hold it (build-info values can be any Python object)."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, dict):
        return {str(k): _json_value(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_value(v) for v in value]
    return str(value)


# ---------------------------------------------------------------- probes


def _cpuinfo_fields() -> dict[str, str]:
    """The first processor's ``key: value`` lines of /proc/cpuinfo (all processors share the
    model and, for our purposes, the flags)."""
    fields: dict[str, str] = {}
    for line in CPUINFO.read_text(errors="replace").splitlines():
        if not line.strip():
            if fields:
                break  # end of the first processor's block
            continue
        key, _, value = line.partition(":")
        fields.setdefault(key.strip(), value.strip())
    return fields


def _cpu_model(fields: dict | None) -> str | None:
    fields = fields or {}
    # x86 says "model name"; some ARM kernels say "Processor" or "Hardware" instead.
    for key in ("model name", "Processor", "Hardware", "cpu model"):
        if fields.get(key):
            return fields[key]
    return _probe(platform.processor) or None  # "" on many Linux systems: unknown


def _numpy_cpu_features() -> dict:
    """numpy's runtime table of the CPU's features (what its own SIMD dispatch uses)."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__  # numpy >= 2
    except ImportError:
        from numpy.core._multiarray_umath import __cpu_features__  # numpy 1.x
    return dict(__cpu_features__)


def _cpu_flags(fields: dict | None) -> dict[str, bool | None]:
    """Each of FLAGS present or not; None for each when no source can tell."""
    flags = (fields or {}).get("flags")
    if flags:
        present = set(flags.split())
        return {flag: flag in present for flag in FLAGS}
    features = _probe(_numpy_cpu_features)  # macOS, Windows, a container without /proc
    if features:
        return {flag: (bool(features[_NUMPY_FLAG_NAMES[flag]])
                       if _NUMPY_FLAG_NAMES[flag] in features else None) for flag in FLAGS}
    return {flag: None for flag in FLAGS}


def _usable_cores() -> int | None:
    # The cores this process may run on (a container or taskset can allow fewer than exist).
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None


def _cpu() -> dict:
    fields = _probe(_cpuinfo_fields)
    return {"model": _probe(_cpu_model, fields),
            "vendor": (fields or {}).get("vendor_id"),
            "logical_cores": _probe(os.cpu_count),
            "usable_cores": _probe(_usable_cores),
            "flags": _probe(_cpu_flags, fields) or {flag: None for flag in FLAGS}}


def _platform() -> dict:
    libc = _probe(platform.libc_ver) or ("", "")
    return {"system": _probe(platform.system), "release": _probe(platform.release),
            "machine": _probe(platform.machine), "platform": _probe(platform.platform),
            "libc": " ".join(part for part in libc if part) or None}


def _version(module: str) -> str | None:
    return getattr(__import__(module), "__version__", None)


def _blas() -> list[dict] | None:
    """The BLAS, LAPACK and OpenMP libraries loaded in this process (threadpoolctl)."""
    # threadpoolctl sees only libraries already loaded: load numpy's and scipy's BLAS (scipy's
    # wheel carries its own OpenBLAS, which may pick another kernel) so that two records of
    # the same machine list the same libraries, whatever the run happened to import.
    import numpy  # noqa: F401
    _probe(__import__, "scipy.linalg")
    from threadpoolctl import threadpool_info

    libraries = []
    for info in threadpool_info():
        libraries.append({
            "user_api": info.get("user_api"), "internal_api": info.get("internal_api"),
            "version": info.get("version"),
            # OpenBLAS and BLIS report their kernel as "architecture" (older threadpoolctl:
            # "corename"); MKL reports none.
            "architecture": info.get("architecture") or info.get("corename"),
            "threading_layer": info.get("threading_layer"),
            "num_threads": info.get("num_threads"),
            "library": os.path.basename(info["filepath"]) if info.get("filepath") else None,
            "package": _owner(info.get("filepath"))})
    return _json_value(libraries)


def _owner(filepath: str | None) -> str | None:
    """The wheel a bundled library came with: ".../site-packages/scipy.libs/libscipy_openblas-
    6cdc3b4a.so" -> "scipy" (numpy's and scipy's OpenBLAS differ, in version and sometimes in
    kernel); None for a library of the system."""
    parent = os.path.basename(os.path.dirname(filepath or ""))
    return parent[:-len(".libs")] if parent.endswith(".libs") else None


def _onednn_enabled(env_value: str | None) -> bool | None:
    """Whether TensorFlow runs oneDNN kernels: TensorFlow's own answer where it gives one, else
    TF_ENABLE_ONEDNN_OPTS. Unset, TensorFlow decides by the CPU (on where it finds
    AVX512_VNNI, AVX512_BF16 or AMX): only TensorFlow's answer tells, so None without it."""
    try:
        from tensorflow.python.util import _pywrap_util_port  # private, hence the fallback
        return bool(_pywrap_util_port.IsMklEnabled())
    except Exception:
        pass
    if env_value is not None:
        return env_value.strip().lower() in ("1", "true", "yes", "on")
    return None


def _tensorflow(import_it: bool):
    """TensorFlow's version and build, NOT_LOADED when not imported (and not asked to), None
    when asked but not installed."""
    tf = sys.modules.get("tensorflow")
    if tf is None:
        if not import_it:
            return NOT_LOADED
        tf = _probe(__import__, "tensorflow")
        if tf is None:
            return None
    build = _probe(lambda: dict(tf.sysconfig.get_build_info()))
    env_value = os.environ.get("TF_ENABLE_ONEDNN_OPTS")
    return {"version": getattr(tf, "__version__", None),
            "build": _json_value(build),
            "onednn_opts_env": env_value,
            "onednn_enabled": _probe(_onednn_enabled, env_value)}


# ---------------------------------------------------------------- public


def machine_record(*, tensorflow: bool = False) -> dict:
    """A JSON-ready description of where this process computes.

    Keys: ``cpu`` (model, vendor, logical_cores, usable_cores, flags: avx/avx2/avx512f/fma),
    ``platform``, ``python``, ``numpy``, ``scipy`` (versions), ``blas`` (one entry per loaded
    BLAS/OpenMP library: user_api, internal_api, version, architecture = kernel,
    threading_layer, num_threads, library = file name, package = the wheel it came with),
    ``env`` (the ENV_VARS that are set) and ``tensorflow`` (version, build, oneDNN; the string
    "not loaded" unless TensorFlow is already imported or ``tensorflow=True`` imports it).
    A value no probe could find is None.
    """
    return {
        "cpu": _cpu(),
        "platform": _platform(),
        "python": {"version": _probe(platform.python_version),
                   "implementation": _probe(platform.python_implementation)},
        "numpy": {"version": _probe(_version, "numpy")},
        "scipy": {"version": _probe(_version, "scipy")},
        "blas": _probe(_blas),
        "env": {name: os.environ[name] for name in ENV_VARS if name in os.environ},
        "tensorflow": _probe(_tensorflow, tensorflow),
    }


def _get(record, *keys):
    """``record[k1][k2]...``, or None where a level is missing or not a dict (a record read
    back from an older run.json may lack parts)."""
    for key in keys:
        if not isinstance(record, dict):
            return None
        record = record.get(key)
    return record


def _blas_libraries(record) -> list[dict]:
    blas = _get(record, "blas")
    if not isinstance(blas, list):
        return []
    libraries = [lib for lib in blas if isinstance(lib, dict) and lib.get("user_api") == "blas"]
    # Sorted by owner and file, not load order: that depends on what the run imported first
    # (TensorFlow loads scipy's OpenBLAS before numpy's), and the summary and the pairing of
    # two records' libraries must not.
    return sorted(libraries, key=lambda lib: (str(lib.get("package") or "~"),
                                              str(lib.get("library") or "")))


_BLAS_NAMES = {"openblas": "OpenBLAS", "mkl": "MKL", "blis": "BLIS", "flexiblas": "FlexiBLAS"}


def _blas_name(lib: dict) -> str:
    api = lib.get("internal_api")
    return _BLAS_NAMES.get(api, api) if isinstance(api, str) and api else "BLAS"


def _describe_blas(lib: dict) -> str:
    words = [_blas_name(lib)]
    if lib.get("version"):
        words.append(str(lib["version"]))
    if lib.get("architecture"):
        words.append(f"{lib['architecture']} kernel")
    return " ".join(words)


def _pair_by_api(libs_a: list[dict], libs_b: list[dict]) -> list[tuple]:
    """The libraries of two records paired: the n-th of an internal_api with the n-th of the
    same; one left without a partner is paired with None."""
    apis = list(dict.fromkeys(str(lib.get("internal_api")) for lib in libs_a + libs_b))
    pairs = []
    for api in apis:
        side_a = [lib for lib in libs_a if str(lib.get("internal_api")) == api]
        side_b = [lib for lib in libs_b if str(lib.get("internal_api")) == api]
        pairs += [(side_a[i] if i < len(side_a) else None, side_b[i] if i < len(side_b) else None)
                  for i in range(max(len(side_a), len(side_b)))]
    return pairs


def machine_summary(record: dict) -> str:
    """One short line for a report header, e.g. "AMD EPYC 7B13 (2 of 2 cores, avx2, fma),
    OpenBLAS 0.3.27 Haswell kernel, TensorFlow 2.21.0 CPU". Parts the record lacks are left
    out; "unknown machine" when it holds nothing usable."""
    parts = []
    cpu = _get(record, "cpu", "model")
    details = []
    usable, logical = _get(record, "cpu", "usable_cores"), _get(record, "cpu", "logical_cores")
    if logical:
        details.append(f"{usable} of {logical} cores" if usable else f"{logical} cores")
    flags = _get(record, "cpu", "flags")
    if isinstance(flags, dict):
        # The widest vector extension present says the most; FMA changes rounding on its own.
        widest = next((f for f in ("avx512f", "avx2", "avx") if flags.get(f)), None)
        details += [f for f in (widest, "fma" if flags.get("fma") else None) if f]
    if cpu or details:
        parts.append(f"{cpu or 'unknown CPU'}" + (f" ({', '.join(details)})" if details else ""))
    # numpy and scipy each carry an OpenBLAS: one entry per library and kernel, its versions
    # joined, keeps the line short ("OpenBLAS 0.3.31 + 0.3.30 Haswell kernel").
    groups: dict[tuple, list[str]] = {}
    for lib in _blas_libraries(record):
        # str(): a hand-edited run.json may hold anything, and a key must be hashable.
        key = tuple(str(lib[k]) if lib.get(k) is not None else None
                    for k in ("internal_api", "architecture"))
        versions = groups.setdefault(key, [])
        if lib.get("version") and str(lib["version"]) not in versions:
            versions.append(str(lib["version"]))
    if groups:
        parts.append(" + ".join(
            _describe_blas({"internal_api": api, "version": " + ".join(versions),
                            "architecture": kernel})
            for (api, kernel), versions in groups.items()))
    tf = _get(record, "tensorflow")
    if isinstance(tf, dict) and tf.get("version"):
        cuda = _get(tf, "build", "is_cuda_build")
        text = f"TensorFlow {tf['version']}" + \
            (" CUDA" if cuda is True else " CPU" if cuda is False else "")
        parts.append(text + (" (oneDNN)" if tf.get("onednn_enabled") else ""))
    return ", ".join(parts) or "unknown machine"


def machine_differences(a: dict, b: dict) -> list[str]:
    """What differs between two records among the fields that can move results: CPU model and
    flags, the BLAS libraries (library, version, kernel) and the kernel-choosing environment
    variables, numpy, scipy and TensorFlow versions, oneDNN. One line each, "field: a vs b";
    [] for the same machine. A field unknown in either record (None, missing from an older
    run.json, TensorFlow not loaded) is not compared: only differences seen are reported."""
    differences = []

    def compare(label, va, vb):
        if va is not None and vb is not None and va != vb:
            differences.append(f"{label}: {va} vs {vb}")

    compare("CPU model", _get(a, "cpu", "model"), _get(b, "cpu", "model"))
    for flag in FLAGS:
        compare(f"CPU flag {flag}", _get(a, "cpu", "flags", flag), _get(b, "cpu", "flags", flag))

    # Pair the BLAS libraries by kind, in the order of _blas_libraries (numpy's, then scipy's);
    # a library on one side only (OpenBLAS here, MKL there) is its own line.
    if _get(a, "blas") is not None and _get(b, "blas") is not None:
        paired = _pair_by_api(_blas_libraries(a), _blas_libraries(b))
        for lib_a, lib_b in paired:
            if lib_a and lib_b:
                owner = lib_a.get("package") or lib_a.get("library")
                name = _blas_name(lib_a) + (f" of {owner}" if owner else "")
                compare(f"BLAS version ({name})", lib_a.get("version"), lib_b.get("version"))
                compare(f"BLAS kernel ({name})", lib_a.get("architecture"),
                        lib_b.get("architecture"))
        if any(not (lib_a and lib_b) for lib_a, lib_b in paired):
            differences.append("BLAS libraries: " + " vs ".join(
                " + ".join(_describe_blas(lib) for lib in libs) or "none"
                for libs in (_blas_libraries(a), _blas_libraries(b))))

    if isinstance(_get(a, "env"), dict) and isinstance(_get(b, "env"), dict):
        for name in KERNEL_ENV_VARS:
            compare(name, a["env"].get(name, "unset"), b["env"].get(name, "unset"))

    compare("numpy", _get(a, "numpy", "version"), _get(b, "numpy", "version"))
    compare("scipy", _get(a, "scipy", "version"), _get(b, "scipy", "version"))
    tf_a, tf_b = _get(a, "tensorflow"), _get(b, "tensorflow")
    if isinstance(tf_a, dict) and isinstance(tf_b, dict):
        compare("TensorFlow", tf_a.get("version"), tf_b.get("version"))
        compare("TensorFlow CUDA build", _get(tf_a, "build", "is_cuda_build"),
                _get(tf_b, "build", "is_cuda_build"))
        compare("TensorFlow oneDNN", tf_a.get("onednn_enabled"), tf_b.get("onednn_enabled"))
    return differences
