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
  numba cache directory of its own, shared only with the other child of that target: the cache
  is per CPU name, and the default one reused would prove nothing);
- all of them at once: the oldest x86-64 we can pretend to be.

Each child also reports probes (glibc's exp/sin, numpy's exp, the OpenBLAS kernel set in use,
numpy's dispatch targets, the numba target), and the test checks that every setting did change
what it should on this machine, so that a passing test is not one whose settings were ignored.
What a setting should change is derived from the default run's own probes
(``tests.helpers.cpu_settings.unmet``): ``OPENBLAS_CORETYPE=Haswell`` changes nothing where
Haswell is the default, as on an AMD Zen, and ``SkylakeX`` nothing on a CPU with AVX-512.
``tests/worker/test_cross_cpu_rule.py`` checks that rule on the probes of a faked Haswell-default
and SkylakeX-default machine, so its verdict is known for both kinds whichever this one is.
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

from tests.helpers.cpu_settings import CONTROLLED, SETTINGS, unmet

ROOT = Path(__file__).resolve().parents[2]
ITERATIONS = 300  # today's code diverged by iteration 50 (IM-PB) and 100 (SAGG-RIAC)
ALGORITHMS = "IM-PB,SAGG-RIAC"


def _child(name: str, extra: dict[str, str], cache_root: str) -> dict[str, Any]:
    env = {k: v for k, v in os.environ.items() if k not in CONTROLLED}
    env.update(extra)
    env.update({"PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"})
    if "NUMBA_CPU_NAME" in extra:
        env["NUMBA_CACHE_DIR"] = str(Path(cache_root) / extra["NUMBA_CPU_NAME"])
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


def _in_turn(names: list[str], cache_root: str) -> dict[str, dict[str, Any]]:
    return {n: _child(n, SETTINGS[n], cache_root) for n in names}


@pytest.fixture(scope="module")
def results() -> dict[str, dict[str, Any]]:
    """Every setting's child, two at a time. The children that ask numba for another target
    share one cache directory per target and run one after the other: the first compiles every
    kernel for that target (most of the fixture's time), the next loads what was compiled for
    the same target (numba's cache index keys an entry by target name and features, never by
    the other variables), so it still runs that target's code. The default target's cache is
    never one of them: a child given it would prove nothing."""
    retarget = [n for n, extra in SETTINGS.items() if "NUMBA_CPU_NAME" in extra]
    rest = [n for n in SETTINGS if n not in retarget]
    with tempfile.TemporaryDirectory() as cache, ThreadPoolExecutor(max_workers=2) as pool:
        chains = [pool.submit(_in_turn, retarget, cache), pool.submit(_in_turn, rest, cache)]
        done = {n: r for chain in chains for n, r in chain.result().items()}
    return {n: done[n] for n in SETTINGS}


def test_every_setting_changed_what_it_should(results):
    base = results["default"]["probes"]
    problems = {
        name: unmet(extra, base, results[name]["probes"]) for name, extra in SETTINGS.items()
    }
    assert {name: p for name, p in problems.items() if p} == {}, base


def test_episode_logs_and_curves_are_equal_bit_for_bit(results):
    base = results["default"]["runs"]
    assert [r["algorithm"] for r in base] == ALGORITHMS.split(",")
    for name, result in results.items():
        for want, got in zip(base, result["runs"], strict=True):
            assert got == want, f"{name}: {got['algorithm']} differs from the default's"
