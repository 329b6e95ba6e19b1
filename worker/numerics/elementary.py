"""``exp``, ``sin`` and ``cos`` computed in a fixed order, the same bits on every x86-64 CPU.

Why our own: every library version of these functions picks its code by the CPU it runs on.
NumPy's ``np.exp`` (and ``np.power``) have AVX-512 loops; glibc's ``exp``, ``sin``, ``cos``,
``pow`` (which numba's ``np.exp``/``math.exp`` and Python's ``math`` call) have FMA variants
chosen at load time. Measured on 2,000,000 arguments in [-5, 5] (numpy 2.4, glibc 2.36): numpy's
AVX-512 ``np.exp`` differs from its other loop for 4.6 % of them; glibc with its FMA variants
disabled (``GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA``, what a CPU without FMA runs) changes
``exp``, ``sin``, ``cos`` and ``pow`` for ~0.07 % of them. One flipped last bit is enough: a
learner's trajectory amplifies it into another run.

These are the FreeBSD msun algorithms (fdlibm's ``e_exp.c``, ``e_rem_pio2.c``' medium-size
reduction, ``k_sin.c``, ``k_cos.c``) with their coefficients, compiled by numba without
fast-math: every operation is an IEEE double operation in the order written, with no fused
multiply-add (LLVM contracts ``a * b + c`` only under fast-math flags, which we never set;
``tests/worker/numerics/test_elementary.py`` checks the machine code for FMA instructions).
Their error is below 1 ulp (checked against glibc's), so a result differs from glibc's in the
last bit at most.

The fdlibm notice: Copyright (C) 1993 by Sun Microsystems, Inc. All rights reserved. Developed
at SunPro, a Sun Microsystems, Inc. business. Permission to use, copy, modify, and distribute
this software is freely granted, provided that this notice is preserved.

Range: ``sin``/``cos`` reduce their argument by a three-part pi/2 (Cody-Waite), accurate for
``|x| < 2**19 * pi/2`` (~823,550; the arm's angles stay within tens of radians); beyond, the
result stays deterministic but loses accuracy (fdlibm's Payne-Hanek path is not ported).
"""

from __future__ import annotations

import math
import struct

import numpy as np
from numba import njit


def _from_bits(bits: int) -> float:
    return float(struct.unpack("<d", struct.pack("<Q", bits))[0])


# exp (e_exp.c)
_O_THRESHOLD = 7.09782712893383973096e02
_U_THRESHOLD = -7.45133219101941108420e02
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e00
_P1 = 1.66666666666666019037e-01
_P2 = -2.77777777770155933842e-03
_P3 = 6.61375632143793436117e-05
_P4 = -1.65339022054652515390e-06
_P5 = 4.13813679705723846039e-08
_TWO_M1000 = 9.33263618503218878990e-302
_HALF_LN2 = _from_bits(0x3FD62E4300000000)  # fdlibm tests the high word: |x| > 0.5 ln2
_THREE_HALF_LN2 = _from_bits(0x3FF0A2B200000000)  # ... and |x| < 1.5 ln2
_TWO_M28 = 2.0**-28

# sin, cos (k_sin.c, k_cos.c, e_rem_pio2.c)
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11
_INV_PIO2 = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e00  # first 33 bits of pi/2
_PIO2_1T = 6.07710050650619224932e-11  # pi/2 - _PIO2_1
_PIO2_2 = 6.07710050630396597660e-11  # second 33 bits
_PIO2_2T = 2.02226624879595063154e-21
_PIO2_3 = 2.02226624871116645580e-21  # third 33 bits
_PIO2_3T = 8.47842766036889956997e-32
_PIO4 = _from_bits(0x3FE921FC00000000)  # fdlibm: high word <= 0x3fe921fb, |x| ~<= pi/4
_TWO_M16 = 2.0**-16


@njit(cache=True)
def exp(x: float) -> float:
    """``e ** x`` (fdlibm ``__ieee754_exp``; error < 1 ulp)."""
    if x != x:
        return x + x
    if x > _O_THRESHOLD:
        return math.inf
    if x < _U_THRESHOLD:
        return 0.0
    ax = abs(x)
    k = 0
    hi = 0.0
    lo = 0.0
    if ax > _HALF_LN2:
        if ax < _THREE_HALF_LN2:
            if x >= 0.0:
                hi = x - _LN2_HI
                lo = _LN2_LO
                k = 1
            else:
                hi = x + _LN2_HI
                lo = -_LN2_LO
                k = -1
        else:
            k = int(_INV_LN2 * x + (0.5 if x >= 0.0 else -0.5))
            t = float(k)
            hi = x - t * _LN2_HI  # exact: t * _LN2_HI has few enough bits
            lo = t * _LN2_LO
        x = hi - lo
    elif ax < _TWO_M28:
        return 1.0 + x
    t = x * x
    c = x - t * (_P1 + t * (_P2 + t * (_P3 + t * (_P4 + t * _P5))))
    if k == 0:
        return 1.0 - ((x * c) / (c - 2.0) - x)
    y = 1.0 - ((lo - (x * c) / (2.0 - c)) - hi)
    if k >= -1021:
        return y * math.ldexp(1.0, k)  # a power of two: exact
    return y * math.ldexp(1.0, k + 1000) * _TWO_M1000


@njit(cache=True)
def _kernel_sin(x: float, y: float) -> float:
    """sin on ``[-pi/4, pi/4]`` of ``x + y`` (``y`` the tail of a reduced argument)."""
    z = x * x
    w = z * z
    r = _S2 + z * (_S3 + z * _S4) + z * w * (_S5 + z * _S6)
    v = z * x
    return x - ((z * (0.5 * y - v * r) - y) - v * _S1)


@njit(cache=True)
def _kernel_cos(x: float, y: float) -> float:
    """cos on ``[-pi/4, pi/4]`` of ``x + y``."""
    z = x * x
    w = z * z
    r = z * (_C1 + z * (_C2 + z * _C3)) + w * w * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + (z * r - x * y))


@njit(cache=True, inline="always")
def sincos(x: float) -> tuple[float, float]:
    """``(sin x, cos x)`` with one shared argument reduction.

    Inlined into its callers' code (numba's IR, before any arithmetic is compiled): a call per
    angle costs a tenth of the function, and the operations compiled are the same."""
    if not math.isfinite(x):
        return math.nan, math.nan
    ax = abs(x)
    if ax < _PIO4:
        return _kernel_sin(x, 0.0), _kernel_cos(x, 0.0)
    fn = math.floor(ax * _INV_PIO2 + 0.5)
    r = ax - fn * _PIO2_1
    w = fn * _PIO2_1T  # first round: good to 85 bits
    y0 = r - w
    # fdlibm compares exponents (frexp, a library call each): ``j - e(y0) > 16``. It cannot hold
    # when ``|y0| >= ax * 2**-16`` (``ax < 2**j``, so then ``|y0| >= 2**(j - 17)``, whose
    # exponent is at least ``j - 16``; the product is exact), the common case, tested first.
    if abs(y0) < ax * _TWO_M16:
        j = math.frexp(ax)[1]
        if j - math.frexp(y0)[1] > 16:  # cancellation: second round, good to 118 bits
            t = r
            w = fn * _PIO2_2
            r = t - w
            w = fn * _PIO2_2T - ((t - r) - w)
            y0 = r - w
            if j - math.frexp(y0)[1] > 49:  # third round, 151 bits: covers every case
                t = r
                w = fn * _PIO2_3
                r = t - w
                w = fn * _PIO2_3T - ((t - r) - w)
                y0 = r - w
    y1 = (r - y0) - w
    quadrant = int(fn - 4.0 * math.floor(fn * 0.25))  # fn mod 4, exact
    if x < 0.0:
        y0 = -y0
        y1 = -y1
        quadrant = (4 - quadrant) & 3
    s = _kernel_sin(y0, y1)
    c = _kernel_cos(y0, y1)
    if quadrant == 0:
        return s, c
    if quadrant == 1:
        return c, -s
    if quadrant == 2:
        return -s, -c
    return -c, s


@njit(cache=True)
def _exp_into(x: np.ndarray, out: np.ndarray) -> None:
    for i in range(x.size):
        out[i] = exp(x[i])


@njit(cache=True)
def _sincos_into(x: np.ndarray, s: np.ndarray, c: np.ndarray) -> None:
    for i in range(x.size):
        s[i], c[i] = sincos(x[i])


def exp_array(x: np.ndarray) -> np.ndarray:
    """``exp`` element-wise, for callers outside compiled code (any shape)."""
    a = np.ascontiguousarray(x, dtype=np.float64)
    out = np.empty_like(a)
    _exp_into(a.reshape(-1), out.reshape(-1))
    return out


def sincos_array(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(sin, cos)`` element-wise, for callers outside compiled code (any shape)."""
    a = np.ascontiguousarray(x, dtype=np.float64)
    s = np.empty_like(a)
    c = np.empty_like(a)
    _sincos_into(a.reshape(-1), s.reshape(-1), c.reshape(-1))
    return s, c


def integer_powers(base: float, n: int) -> np.ndarray:
    """``base ** k`` for ``k = 0..n-1`` by repeated multiplication (``pow`` is per-CPU too)."""
    out = np.empty(n)
    value = 1.0
    for k in range(n):
        out[k] = value
        value = value * float(base)
    return out
