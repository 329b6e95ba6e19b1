"""The cross-CPU test's rule (``tests.helpers.cpu_settings.unmet``) on the probes of faked
machines: one whose default OpenBLAS kernel set is Haswell (an AMD EPYC without AVX-512) and one
whose default is SkylakeX (an Intel Xeon with AVX-512). The rule must accept every setting that
took effect on either, and refuse one that was ignored, so ``tests/worker/test_cross_cpu.py``
gives the same verdict on both kinds of machine whichever this one is."""

from __future__ import annotations

import pytest

from tests.helpers.cpu_settings import SETTINGS, kernel, unmet


def _machine(kernel: str, simd: str) -> dict[str, str]:
    """The default run's probes of a faked machine: its OpenBLAS kernel set and numpy targets."""
    return {
        "libm": "libm-fma" if "X86_V3" in simd else "libm-plain",
        "numpy_exp": f"exp-{simd}",
        "openblas": f"0.3.31 {kernel}",
        "numpy_simd": simd,
        "numba_cpu": "host",
    }


def _faithful(base: dict[str, str], extra: dict[str, str]) -> dict[str, str]:
    """The probes a machine ``base`` reports under ``extra`` when every setting takes effect
    (OpenBLAS reporting Prescott as Katmai, as it does)."""
    probes = dict(base)
    if "OPENBLAS_CORETYPE" in extra:
        asked = extra["OPENBLAS_CORETYPE"]
        probes["openblas"] = "0.3.31 " + {"Prescott": "Katmai"}.get(asked, asked)
    if "NPY_DISABLE_CPU_FEATURES" in extra:
        probes["numpy_simd"] = ""
        if "X86_V4" in base["numpy_simd"]:  # float64 exp has an AVX-512 loop, no AVX2 one
            probes["numpy_exp"] = "exp-baseline"
    if "GLIBC_TUNABLES" in extra:
        probes["libm"] = "libm-plain"
    if "NUMBA_CPU_NAME" in extra:
        probes["numba_cpu"] = extra["NUMBA_CPU_NAME"]
    return probes


HASWELL_DEFAULT = _machine("Haswell", "X86_V3")  # e.g. AMD EPYC (Zen), no AVX-512
SKYLAKEX_DEFAULT = _machine("SkylakeX", "X86_V3 X86_V4")  # an Intel Xeon with AVX-512


@pytest.mark.parametrize("base", [HASWELL_DEFAULT, SKYLAKEX_DEFAULT], ids=["Haswell", "SkylakeX"])
def test_the_rule_passes_every_setting_that_took_effect_on_either_default(base):
    for name, extra in SETTINGS.items():
        assert unmet(extra, base, _faithful(base, extra)) == [], name


@pytest.mark.parametrize("base", [HASWELL_DEFAULT, SKYLAKEX_DEFAULT], ids=["Haswell", "SkylakeX"])
def test_the_rule_fails_a_setting_that_was_ignored(base):
    """A child whose probes are all the default run's ignored its setting: that fails, except
    for the one setting that names this machine's default kernel set, which must change nothing."""
    for name, extra in SETTINGS.items():
        names_the_default = extra.keys() == {"OPENBLAS_CORETYPE"} and (
            extra["OPENBLAS_CORETYPE"].casefold() == kernel(base["openblas"])
        )
        if name == "default" or names_the_default:
            assert unmet(extra, base, base) == [], name
        else:
            assert unmet(extra, base, base) != [], name


def test_numpy_exp_must_change_only_where_the_default_had_avx512():
    extra = SETTINGS["numpy without AVX2/FMA3/AVX-512"]
    same_exp = {"numpy_simd": ""}
    assert unmet(extra, HASWELL_DEFAULT, {**HASWELL_DEFAULT, **same_exp}) == []
    assert unmet(extra, SKYLAKEX_DEFAULT, {**SKYLAKEX_DEFAULT, **same_exp}) != []


def test_the_rule_refuses_another_kernel_where_the_setting_names_the_default():
    extra = SETTINGS["Haswell"]
    assert unmet(extra, HASWELL_DEFAULT, _faithful(HASWELL_DEFAULT, SETTINGS["SandyBridge"])) != []
