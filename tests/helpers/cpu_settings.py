"""The CPU settings the cross-CPU test runs under, and what each must change on a given machine.

What a setting changes depends on the CPU: ``OPENBLAS_CORETYPE=Haswell`` changes nothing where
Haswell is already OpenBLAS's choice (an AMD Zen without AVX-512), and ``SkylakeX`` changes
nothing on a CPU with AVX-512. So the expectations are derived from the probes of the default
run on the same machine (``tests.helpers.run_digest.probes``), never from a list of CPUs: the
test then gives the same verdict on any x86-64 machine, and still fails when a setting was
ignored where it should have acted.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

NO_AVX2_NO_AVX512 = "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"
GLIBC_NO_FMA = "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX,-AVX512F,-FMA4"

# Variables a machine (or CI) may already set: every child starts from none of them.
CONTROLLED = (
    "OPENBLAS_CORETYPE",
    "OPENBLAS_L2_SIZE",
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


def kernel(openblas: str) -> str:
    """The kernel set of an ``openblas`` probe (``"0.3.31 Haswell"`` -> ``"haswell"``)."""
    return openblas.split()[-1].casefold() if openblas.split() else ""


def unmet(
    extra: Mapping[str, str], base: Mapping[str, Any], probes: Mapping[str, Any]
) -> list[str]:
    """What setting ``extra`` should have changed (or left alone) and did not, judged against
    the default run's probes ``base`` on the same machine; empty when it did its work.

    - ``OPENBLAS_CORETYPE=X``: where the default kernel set is X the setting names the default
      and must leave it; elsewhere the kernel set in use must differ from the default's (OpenBLAS
      reports some sets under another name, Prescott as Katmai, so the name itself is not
      compared with X).
    - ``NPY_DISABLE_CPU_FEATURES``: no dispatch target beyond the baseline stays active, and
      where the default had the AVX-512 loops (``X86_V4``), ``np.exp`` rounds differently
      without them. numpy's float64 ``exp`` has no loop of its own for AVX2/FMA3, so on a CPU
      without AVX-512 (an AMD Zen 3) its bits may stay the same: nothing is required there.
    - ``GLIBC_TUNABLES`` without FMA/AVX2: where the default ran numpy's ``X86_V3`` (so the CPU
      has FMA and AVX2, which glibc's libm variants need), ``exp``/``sin`` round differently.
    - ``NUMBA_CPU_NAME=generic``: numba's target is ``generic``.
    """
    problems: list[str] = []
    targets = str(base["numpy_simd"]).split()
    has_v3, has_v4 = "X86_V3" in targets, "X86_V4" in targets
    asked = extra.get("OPENBLAS_CORETYPE")
    if asked is not None:
        default_kernel, used = kernel(str(base["openblas"])), kernel(str(probes["openblas"]))
        if asked.casefold() == default_kernel:
            if used != default_kernel:
                problems.append(f"OpenBLAS {asked} is the default here, yet {used} ran")
        elif used == default_kernel:
            problems.append(f"OpenBLAS {asked} was asked for, yet the default {used} ran")
    if "NPY_DISABLE_CPU_FEATURES" in extra:
        if probes["numpy_simd"] != "":
            problems.append(f"numpy still dispatches to {probes['numpy_simd']}")
        if has_v4 and probes["numpy_exp"] == base["numpy_exp"]:
            problems.append("np.exp rounded as with its AVX-512 loops")
    if "GLIBC_TUNABLES" in extra and has_v3 and probes["libm"] == base["libm"]:
        problems.append("glibc's exp/sin rounded as with their FMA variants")
    if "NUMBA_CPU_NAME" in extra and probes["numba_cpu"] != extra["NUMBA_CPU_NAME"]:
        problems.append(f"numba compiled for {probes['numba_cpu']}")
    return problems
