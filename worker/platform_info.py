"""What a run ran on: the CPU and the versions of what computes its numbers.

A run's results are meant not to depend on the CPU (docs/determinism.md); this record is how a
difference, should one appear, is traced to a machine or a library version. The worker sends it
with a run's completion and the server keeps it with the run.
"""

from __future__ import annotations

import functools
import importlib
import platform
import sys
from pathlib import Path
from typing import Any

from worker import __version__

# The instruction-set extensions whose presence changes what libraries pick at run time.
_FLAGS = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512dq", "avx512vl")
_FIELD_MAX = 200  # every value is a short string; the server bounds them the same way


def cpu_model() -> str:
    """The CPU's model name (Linux: /proc/cpuinfo), else what ``platform`` knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def cpu_flags() -> str:
    """Which of the SIMD extensions that matter here the CPU has, e.g. ``"sse4_2 avx avx2 fma"``."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return ""
    for line in text.splitlines():
        if line.startswith("flags"):
            have = set(line.split(":", 1)[1].split())
            return " ".join(f for f in _FLAGS if f in have)
    return ""


def openblas() -> str:
    """numpy's OpenBLAS: its version and the kernel set it chose for this CPU, e.g. ``"0.3.31
    SkylakeX"`` (``threadpoolctl``, which scikit-learn brings); numpy's build record where
    threadpoolctl is absent. scipy may load an OpenBLAS of its own: numpy's is the one named."""
    built = ""
    try:
        import numpy as np

        blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        built = str(blas.get("version") or "")
    except Exception:  # an optional probe: its failure must not fail a run
        pass
    try:
        from threadpoolctl import threadpool_info

        libs = [lib for lib in threadpool_info() if lib.get("internal_api") == "openblas"]
        libs.sort(key=lambda lib: lib.get("version") != built)  # numpy's first
        if libs:
            return f"{libs[0].get('version')} {libs[0].get('architecture')}".strip()
    except Exception:
        pass
    return f"{built} (build)" if built else "unknown"


def numpy_simd() -> str:
    """NumPy's SIMD dispatch targets active in this process (``NPY_DISABLE_CPU_FEATURES``
    removes some), e.g. ``"X86_V3 X86_V4"``."""
    # A private module (no type stubs), moved in numpy 2.0: numpy 2.x's path first (the 1.x one
    # still works there but is deprecated).
    for name in ("numpy._core._multiarray_umath", "numpy.core._multiarray_umath"):
        try:
            umath = importlib.import_module(name)
        except ImportError:
            continue
        return " ".join(f for f in umath.__cpu_dispatch__ if umath.__cpu_features__.get(f))
    return ""


def collect() -> dict[str, str]:
    """The record, as short strings (JSON-ready; the server stores it as is)."""
    return dict(_collect())


@functools.cache
def _collect() -> dict[str, str]:  # once per process: nothing in it changes while it runs
    import llvmlite
    import numba
    import numpy as np
    import scipy

    info: dict[str, Any] = {
        "cpu": cpu_model(),
        "cpu_flags": cpu_flags(),
        "machine": platform.machine(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "package": __version__,
        "numpy": np.__version__,
        "numpy_simd": numpy_simd(),
        "numba": numba.__version__,
        # numba.config sets its options from the environment at run time (invisible to mypy).
        "numba_cpu": getattr(numba.config, "CPU_NAME", None) or "host",
        "llvmlite": llvmlite.__version__,
        "scipy": scipy.__version__,
        "openblas": openblas(),
        "libc": " ".join(platform.libc_ver()).strip(),
    }
    return {k: str(v)[:_FIELD_MAX] for k, v in info.items()}


if __name__ == "__main__":  # python -m worker.platform_info: what this machine would record
    import json

    json.dump(collect(), sys.stdout, indent=1)
    print()
