"""``sincos``'s argument reduction tests its cheap sufficient bound before fdlibm's exponent
comparison: the same bits as fdlibm's reduction written literally (below, in plain Python,
whose floats are the same IEEE doubles), on every kind of argument and near every multiple of
pi/2 the arm's angles reach, where the second and third rounds run. Within the reduction's
range (the module's docstring): beyond, Python's integers and numba's differ in ``floor``."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.numerics import elementary as e


def _literal(x: float) -> tuple[float, float]:
    """fdlibm's medium-size reduction and kernels, every exponent compared by ``frexp``."""
    ks, kc = e._kernel_sin.py_func, e._kernel_cos.py_func
    if not math.isfinite(x):
        return math.nan, math.nan
    ax = abs(x)
    if ax < e._PIO4:
        return ks(x, 0.0), kc(x, 0.0)
    fn = math.floor(ax * e._INV_PIO2 + 0.5)
    r = ax - fn * e._PIO2_1
    w = fn * e._PIO2_1T
    y0 = r - w
    j = math.frexp(ax)[1]
    if j - math.frexp(y0)[1] > 16:
        t = r
        w = fn * e._PIO2_2
        r = t - w
        w = fn * e._PIO2_2T - ((t - r) - w)
        y0 = r - w
        if j - math.frexp(y0)[1] > 49:
            t = r
            w = fn * e._PIO2_3
            r = t - w
            w = fn * e._PIO2_3T - ((t - r) - w)
            y0 = r - w
    y1 = (r - y0) - w
    quadrant = int(fn - 4.0 * math.floor(fn * 0.25))
    if x < 0.0:
        y0, y1 = -y0, -y1
        quadrant = (4 - quadrant) & 3
    s, c = ks(y0, y1), kc(y0, y1)
    return [(s, c), (c, -s), (-s, -c), (-c, s)][quadrant]


def _bits(pair: tuple[float, float]) -> bytes:
    return np.array(pair, dtype=np.float64).tobytes()


@settings(max_examples=2000, deadline=None)
@given(st.floats(-1e6, 1e6) | st.sampled_from([math.inf, -math.inf, math.nan]))
def test_the_reduction_is_fdlibms(x) -> None:
    assert _bits(e.sincos(x)) == _bits(_literal(x))


def test_the_reduction_is_fdlibms_near_multiples_of_pi_over_2() -> None:
    near = np.arange(-40_000, 40_001) * (math.pi / 2)
    x = np.concatenate(
        [near, np.nextafter(near, np.inf), np.nextafter(near, -np.inf), near * (1 + 2**-40)]
    )
    s, c = e.sincos_array(x)
    want = np.array([_literal(float(v)) for v in x])
    assert s.tobytes() == want[:, 0].copy().tobytes()
    assert c.tobytes() == want[:, 1].copy().tobytes()
    # The cheap bound skips fdlibm's comparison for most of them, and not for the ones whose
    # reduction cancels: both paths are exercised.
    y0 = np.abs(x - np.round(x / (math.pi / 2)) * (math.pi / 2))
    assert (y0 < np.abs(x) * 2.0**-16).any() and (y0 >= np.abs(x) * 2.0**-16).any()
