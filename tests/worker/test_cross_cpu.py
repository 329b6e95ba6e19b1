"""The same run gives the same bits whatever the CPU picks for it.

Short IM-PB and SAGG-RIAC runs (the learners with a local regression and an interest model)
run in subprocesses under the settings through which a CPU changes what libraries compute:

- ``OPENBLAS_CORETYPE``: the OpenBLAS kernel set (Prescott, SandyBridge, Haswell, SkylakeX, and
  the default one chosen for this CPU);
- ``NPY_DISABLE_CPU_FEATURES``: NumPy without its AVX2/FMA3 and AVX-512 loops. NumPy 2.x names its
  dispatch targets ``X86_V3`` (AVX2, FMA3, ...), ``X86_V4`` (AVX512F/CD/VL/BW/DQ, formerly
  ``AVX512_SKX``), ``AVX512_ICL`` and ``AVX512_SPR``; the old names ``AVX2 FMA3 AVX512F
  AVX512_SKX`` are accepted silently and disable nothing, and the baseline (``X86_V2``) cannot
  be disabled (numpy refuses to start: "You cannot disable CPU feature 'X86_V2', since it is part
  of the baseline optimizations"). On a CPU without AVX-512 disabling ``X86_V4`` is a no-op;
- ``GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA,...``: glibc's libm without its FMA variants,
  what a CPU without FMA runs;
- ``NUMBA_CPU_NAME=generic``: numba compiling for a generic x86-64 instead of this CPU (in a
  numba cache directory of its own: the cache is per CPU name, a reused one proves nothing);
- all of them at once: the oldest x86-64 we can pretend to be.

Each child also reports probes (glibc's exp/sin, numpy's exp, the OpenBLAS kernel set in use,
numpy's dispatch targets, the numba target), and the test checks that every setting did change
what it should on this machine, so that a passing test is not one whose settings were ignored.
On the code before our own numerics (OpenBLAS solve, numpy's exp, libm's sin/cos) the logs
differ by the 50th IM-PB iteration and the 100th SAGG-RIAC one.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
ITERATIONS = 300  # today's code diverged by iteration 50 (IM-PB) and 100 (SAGG-RIAC)
ALGORITHMS = "IM-PB,SAGG-RIAC"
NO_AVX2_NO_AVX512 = "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"
GLIBC_NO_FMA = "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX,-AVX512F,-FMA4"
# Variables a machine (or CI) may already set: every child starts from none of them.
CONTROLLED = (
    "OPENBLAS_CORETYPE",
    "NPY_DISABLE_CPU_FEATURES",
    "NPY_ENABLE_CPU_FEATURES",
    "GLIBC_TUNABLES",
    "NUMBA_CPU_NAME",
    "NUMBA_CPU_FEATURES",
    "NUMBA_CACHE_DIR",
)

SETTINGS: dict[str, dict[str, str]] = {
    "default": {},
    "Prescott": {"OPENBLAS_CORETYPE": "Prescott"},
    "SandyBridge": {"OPENBLAS_CORETYPE": "SandyBridge"},
    "Haswell": {"OPENBLAS_CORETYPE": "Haswell"},
    "SkylakeX": {"OPENBLAS_CORETYPE": "SkylakeX"},
    "numpy without AVX2/FMA3/AVX-512": {"NPY_DISABLE_CPU_FEATURES": NO_AVX2_NO_AVX512},
    "glibc without FMA/AVX2": {"GLIBC_TUNABLES": GLIBC_NO_FMA},
    "numba generic": {"NUMBA_CPU_NAME": "generic"},
    "all at once": {
        "OPENBLAS_CORETYPE": "Prescott",
        "NPY_DISABLE_CPU_FEATURES": NO_AVX2_NO_AVX512,
        "GLIBC_TUNABLES": GLIBC_NO_FMA,
        "NUMBA_CPU_NAME": "generic",
    },
}


def _child(name: str, extra: dict[str, str], cache_root: str) -> dict[str, Any]:
    env = {k: v for k, v in os.environ.items() if k not in CONTROLLED}
    env.update(extra)
    env.update({"PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"})
    if "NUMBA_CPU_NAME" in extra:
        env["NUMBA_CACHE_DIR"] = str(Path(cache_root) / name.replace(" ", "_"))
    done = subprocess.run(
        [sys.executable, "-m", "tests.helpers.run_digest", "--algorithm", ALGORITHMS]
        + ["--iterations", str(ITERATIONS), "--probes"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert done.returncode == 0, f"{name}: {done.stderr[-2000:]}"
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def results() -> dict[str, dict[str, Any]]:
    with tempfile.TemporaryDirectory() as cache, ThreadPoolExecutor(max_workers=2) as pool:
        futures = {n: pool.submit(_child, n, extra, cache) for n, extra in SETTINGS.items()}
        return {n: f.result() for n, f in futures.items()}


def test_every_setting_changed_what_it_should(results):
    base = results["default"]["probes"]
    for name, extra in SETTINGS.items():
        probes = results[name]["probes"]
        if "OPENBLAS_CORETYPE" in extra and name != "SkylakeX":
            # The kernel set in use is the one asked for (SkylakeX may be this CPU's default).
            assert probes["openblas"] != base["openblas"], name
        if "NPY_DISABLE_CPU_FEATURES" in extra:
            assert probes["numpy_simd"] == "", (name, probes["numpy_simd"])
            if "X86_V3" in base["numpy_simd"]:  # np.exp rounds otherwise without its SIMD loops
                assert probes["numpy_exp"] != base["numpy_exp"], name
        if "GLIBC_TUNABLES" in extra and "fma" in Path("/proc/cpuinfo").read_text():
            assert probes["libm"] != base["libm"], name  # glibc's FMA variants were off
        if "NUMBA_CPU_NAME" in extra:
            assert probes["numba_cpu"] == "generic", name


def test_episode_logs_and_curves_are_equal_bit_for_bit(results):
    base = results["default"]["runs"]
    assert [r["algorithm"] for r in base] == ALGORITHMS.split(",")
    for name, result in results.items():
        for want, got in zip(base, result["runs"], strict=True):
            assert got == want, f"{name}: {got['algorithm']} differs from the default's"
