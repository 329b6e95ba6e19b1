"""Solving a small symmetric system in a fixed order, the same bits on every CPU.

``np.linalg.solve`` hands the system to LAPACK in OpenBLAS, whose kernels are chosen per CPU
(``OPENBLAS_CORETYPE``) and round differently; a 3x3 to 5x5 system needs none of their speed.
Here: Cholesky, ``G = L L^T``, written out (sums accumulated in index order), with the
minimum-norm least-squares answer of a cyclic Jacobi eigendecomposition when ``G`` is not
positive definite (what ``np.linalg.lstsq`` would give, up to rounding). Compiled by numba
without fast-math: no reassociation, no fused multiply-add.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_EPS = 2.220446049250313e-16  # float64 machine epsilon, lstsq's default cut-off factor
_JACOBI_SWEEPS = 60  # converges quadratically; a few sweeps reach the rounding floor


@njit(cache=True)
def cholesky_last_row(gram: np.ndarray, rhs: np.ndarray, out: np.ndarray) -> bool:
    """Row ``n-1`` of ``gram^-1 rhs`` into ``out (q,)``; False if ``gram`` is not positive
    definite (a pivot ``<= 0`` or not finite), then ``out`` is unspecified.

    Only the last unknown is wanted (the regression's intercept): with ``G = L L^T`` it is the
    last row of ``L^-1 rhs`` divided by ``L[n-1, n-1]``, no back substitution needed.
    """
    n = gram.shape[0]
    q = rhs.shape[1]
    L = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1):
            s = gram[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                if not (s > 0.0) or not math.isfinite(s):
                    return False
                L[i, i] = math.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    z = np.empty((n, q))
    for i in range(n):
        for c in range(q):
            s = rhs[i, c]
            for k in range(i):
                s -= L[i, k] * z[k, c]
            z[i, c] = s / L[i, i]
    for c in range(q):
        out[c] = z[n - 1, c] / L[n - 1, n - 1]
    return True


@njit(cache=True)
def pseudo_inverse_last_row(gram: np.ndarray, rhs: np.ndarray, out: np.ndarray) -> None:
    """Row ``n-1`` of the minimum-norm least-squares solution of ``gram x = rhs``.

    Cyclic Jacobi: ``G = V diag(lam) V^T``; eigenvalues with ``|lam| <= eps * n * max|lam|``
    count as zero (``np.linalg.lstsq``'s default ``rcond``).
    """
    n = gram.shape[0]
    q = rhs.shape[1]
    a = gram.copy()
    v = np.eye(n)
    for _ in range(_JACOBI_SWEEPS):
        off = 0.0
        for p in range(n):
            for r in range(p + 1, n):
                off += a[p, r] * a[p, r]
        if off == 0.0:
            break
        for p in range(n - 1):
            for r in range(p + 1, n):
                apr = a[p, r]
                if apr == 0.0:
                    continue
                theta = (a[r, r] - a[p, p]) / (2.0 * apr)
                t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):  # columns p, r of A <- A J
                    akp = a[k, p]
                    akr = a[k, r]
                    a[k, p] = c * akp - s * akr
                    a[k, r] = s * akp + c * akr
                for k in range(n):  # rows p, r of A <- J^T A
                    apk = a[p, k]
                    ark = a[r, k]
                    a[p, k] = c * apk - s * ark
                    a[r, k] = s * apk + c * ark
                for k in range(n):
                    vkp = v[k, p]
                    vkr = v[k, r]
                    v[k, p] = c * vkp - s * vkr
                    v[k, r] = s * vkp + c * vkr
    top = 0.0
    for i in range(n):
        top = max(top, abs(a[i, i]))
    cut = _EPS * n * top
    for c in range(q):
        out[c] = 0.0
    for i in range(n):
        lam = a[i, i]
        if abs(lam) <= cut:
            continue
        for c in range(q):
            proj = 0.0
            for k in range(n):
                proj += v[k, i] * rhs[k, c]
            out[c] += v[n - 1, i] * (proj / lam)
