"""The numpy operations the run path keeps give the same bits with and without numpy's AVX2 and
AVX-512 loops (``NPY_DISABLE_CPU_FEATURES``), while ``np.exp`` and ``np.power`` -- which it no
longer uses -- do not: the control that shows the variable took effect."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
SETTINGS = ["", "X86_V4 AVX512_ICL AVX512_SPR", "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"]

OPS = r"""
import hashlib, json
import numpy as np
rng = np.random.default_rng(0)
ops = {
    "sum": lambda x, X: x.sum(), "mean": lambda x, X: x.mean(), "median": lambda x, X: np.median(x),
    "cumsum": lambda x, X: np.cumsum(x), "sqrt": lambda x, X: np.sqrt(np.abs(x)),
    "sum_sq": lambda x, X: np.sum(x * x), "max": lambda x, X: np.abs(x).max(),
    "sum_axis0": lambda x, X: X.sum(axis=0), "sum_axis1": lambda x, X: X.sum(axis=1),
    "einsum_rows": lambda x, X: np.einsum("ij,ij->i", X, X),
    "mean_axis0": lambda x, X: X.mean(axis=0),
    "row_norms": lambda x, X: np.sqrt(np.sum(X * X, axis=-1)),
    "where_sum": lambda x, X: np.where(X > 0, X, 0.0).sum(axis=0),
    "clip": lambda x, X: np.clip(X, -1, 1),
    "arith": lambda x, X: (x / 3.7 - x * 1.3) ** 2, "minimum": lambda x, X: np.minimum(x, 0.1),
    "std": lambda x, X: X.std(axis=0, ddof=1) if len(X) > 1 else X,
    "control_exp": lambda x, X: np.exp(np.clip(x, -700, 700)),
    "control_power": lambda x, X: np.power(np.abs(x) + 0.5, 1.3),
}
h = {k: hashlib.sha256() for k in ops}
for n in list(range(1, 300)) + [1000, 4097, 100000]:
    x = np.ldexp(rng.normal(size=n), rng.integers(-16, 16, n))
    X = x[: max(n // 3, 1) * 3].reshape(-1, 3) if n >= 3 else np.ones((1, 3))
    for k, f in ops.items():
        h[k].update(np.ascontiguousarray(f(x, X)).tobytes())
print(json.dumps({k: v.hexdigest() for k, v in h.items()}))
"""


def _digests(disabled: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NPY_")}
    if disabled:
        env["NPY_DISABLE_CPU_FEATURES"] = disabled
    out = subprocess.run(
        [sys.executable, "-c", OPS], cwd=ROOT, env=env, capture_output=True, text=True, check=True
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_kept_numpy_operations_do_not_depend_on_its_simd_loops():
    try:
        from numpy._core._multiarray_umath import __cpu_features__
    except ImportError:  # numpy 1.x
        from numpy.core._multiarray_umath import __cpu_features__

    results = {s: _digests(s) for s in SETTINGS}
    base = results[""]
    for setting, got in results.items():
        for op, digest in got.items():
            if not op.startswith("control"):
                assert digest == base[op], (setting, op)
    if __cpu_features__.get("X86_V4"):  # the controls change only where AVX-512 was in use
        # np.exp's AVX-512 loop is numpy's own; np.power's is SVML's, which a numpy built
        # without SVML lacks: a setting took effect when either control moved.
        controls = ("control_exp", "control_power")
        for setting in SETTINGS[1:]:
            assert any(results[setting][c] != base[c] for c in controls), setting
