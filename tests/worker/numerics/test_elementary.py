"""Our exp, sin and cos: within 1 ulp of glibc's, exact at the special points, and compiled
without fused multiply-adds (which a CPU with FMA would round differently)."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from worker.numerics.elementary import exp, exp_array, integer_powers, sincos, sincos_array

ROOT = Path(__file__).resolve().parents[3]


def _ulps(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    return np.abs(got - want) / np.spacing(np.maximum(np.abs(want), np.finfo(float).tiny))


def test_exp_within_one_ulp_of_libm_over_its_range():
    rng = np.random.default_rng(0)
    x = np.concatenate(
        [rng.uniform(-1, 1, 200_000), rng.uniform(-745, 709, 200_000), rng.normal(0, 1e-9, 1000)]
    )
    want = np.array([math.exp(v) for v in x])
    assert _ulps(exp_array(x), want).max() <= 1.0


def test_sincos_within_one_ulp_of_libm_including_near_multiples_of_pi_over_2():
    rng = np.random.default_rng(1)
    near = np.arange(-200, 201) * (math.pi / 2)
    x = np.concatenate(
        [
            rng.uniform(-1, 1, 100_000),
            rng.uniform(-100, 100, 200_000),
            rng.uniform(-8e5, 8e5, 50_000),
            near,
            np.nextafter(near, np.inf),
            near + rng.normal(0, 1e-6, near.size),
        ]
    )
    s, c = sincos_array(x)
    want_s = np.array([math.sin(v) for v in x])
    want_c = np.array([math.cos(v) for v in x])
    # Relative to the result's own ulp: near a zero of sin the absolute error is ~1e-17.
    assert _ulps(s, want_s).max() <= 1.0
    assert _ulps(c, want_c).max() <= 1.0


@given(st.floats(-1e3, 1e3, allow_nan=False))
def test_sincos_agrees_with_libm(x):
    s, c = sincos(x)
    assert abs(s - math.sin(x)) <= np.spacing(abs(math.sin(x)) + 1e-300)
    assert abs(c - math.cos(x)) <= np.spacing(abs(math.cos(x)) + 1e-300)
    assert abs(s * s + c * c - 1.0) < 1e-15


@given(st.floats(-745.0, 709.0, allow_nan=False))
def test_exp_agrees_with_libm(x):
    want = math.exp(x)
    assert abs(exp(x) - want) <= np.spacing(max(want, 5e-324))


def test_special_values():
    assert exp(0.0) == 1.0
    # fdlibm's exp(1) is 1 ulp above e (as Java's StrictMath.exp, also fdlibm, answers).
    assert exp(1.0) == 2.7182818284590455 == np.nextafter(math.e, 3.0)
    assert exp(-math.inf) == 0.0 and exp(math.inf) == math.inf and exp(800.0) == math.inf
    assert exp(-800.0) == 0.0 and math.isnan(exp(math.nan))
    assert sincos(0.0) == (0.0, 1.0)
    assert all(math.isnan(v) for v in sincos(math.inf) + sincos(math.nan))
    assert abs(sincos(math.pi)[0]) < 1.3e-16 and sincos(math.pi)[1] == -1.0
    assert integer_powers(1.2, 4).tolist() == [1.0, 1.2, 1.2 * 1.2, 1.2 * 1.2 * 1.2]
    assert integer_powers(2.0, 60)[59] == 2.0**59  # exact where the powers are representable


FMA_CHECK = r"""
import re, sys
import numba, numpy as np
from numba import njit
from worker.world.world import World
from worker.learners.regression import local_linear_regression, _predict
from worker.learners import attained, regression
from worker.numerics import elementary, symmetric_solve
from worker.world import contacts, kinematics
from worker.world import world as world_module

rng = np.random.default_rng(0)
World().execute(rng.uniform(-1, 1, (3, 13)))
x = rng.random((10, 2)); goal = rng.random(2); d = np.sort(np.linalg.norm(x - goal, axis=1))
local_linear_regression(goal, x, rng.random((10, 5)), d)
regression.warm(); attained.warm()
symmetric_solve.pseudo_inverse_last_row(np.eye(3), np.ones((3, 2)), np.empty(2))
elementary.exp_array(np.ones(3)); elementary.sincos_array(np.ones(3))
from worker.evaluation import analysis, cell_search, weighted_search
from worker.world.spaces import SPACES
analysis.best_sizes(rng.random((40, 3)), rng.integers(1, 5, 40), SPACES[0], 1.2, rng.random((9, 3)))
fma = re.compile(r"\bv?f(n)?m(add|sub)(\d+)?[sp]d\b")
kernels = [_predict, kinematics._rollout, elementary._exp_into, elementary._sincos_into,
           symmetric_solve.cholesky_last_row, symmetric_solve.pseudo_inverse_last_row,
           regression._predict_perturbed, regression._predict_gathered, attained._attained]
CPUDispatcher = numba.core.registry.CPUDispatcher
kernels += [
    v
    for m in (contacts, kinematics, world_module)
    for v in vars(m).values()
    if isinstance(v, CPUDispatcher) and v.signatures
]
kernels += [weighted_search.build_tree]
kernels += [v for v in vars(cell_search).values() if isinstance(v, CPUDispatcher)]
found = {k.py_func.__name__: sum(len(fma.findall(a)) for a in k.inspect_asm().values())
         for k in kernels}

@njit(fastmath=True)
def control(a, b, c):
    s = 0.0
    for i in range(a.size):
        s += a[i] * b[i] + c[i]
    return s

control(np.ones(3), np.ones(3), np.ones(3))
found["control"] = sum(len(fma.findall(a)) for a in control.inspect_asm().values())
print(found)
"""


def test_compiled_kernels_hold_no_fused_multiply_add():
    """Compiled afresh for this CPU (which has FMA: the control, compiled with fast-math, uses
    it), the run path's kernels contain no FMA instruction: numba without fast-math rounds every
    product and sum on its own, as on a CPU without FMA."""
    flags = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    if " fma " not in flags:  # numba cannot emit FMA here: the kernels hold none by necessity
        pytest.skip("this check needs a CPU with FMA to mean anything")
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}  # fresh code: a cache holds no asm
        env.pop("NUMBA_CPU_NAME", None)
        out = subprocess.run(
            [sys.executable, "-c", FMA_CHECK],
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
            check=True,
            timeout=600,
        ).stdout
    found = eval(out.strip().splitlines()[-1])  # a dict literal printed by the child
    assert found.pop("control") > 0
    assert len(found) >= 7
    assert found == dict.fromkeys(found, 0), found
