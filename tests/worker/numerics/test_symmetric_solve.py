"""The small symmetric solves: Cholesky as LAPACK's solve, the pseudo-inverse as lstsq."""

from __future__ import annotations

import numpy as np

from worker.numerics.symmetric_solve import cholesky_last_row, pseudo_inverse_last_row


def _spd(rng: np.random.Generator, n: int) -> np.ndarray:
    a = rng.normal(size=(n + 3, n))
    return a.T @ a + 0.1 * np.eye(n)


def test_cholesky_matches_lapack_on_positive_definite_systems():
    rng = np.random.default_rng(0)
    for n in range(1, 7):
        g = _spd(rng, n)
        rhs = rng.normal(size=(n, 5))
        out = np.empty(5)
        assert cholesky_last_row(g, rhs, out)
        np.testing.assert_allclose(out, np.linalg.solve(g, rhs)[-1], rtol=1e-12, atol=1e-12)


def test_cholesky_refuses_what_is_not_positive_definite():
    out = np.empty(1)
    assert not cholesky_last_row(np.array([[1.0, 1.0], [1.0, 1.0]]), np.ones((2, 1)), out)
    assert not cholesky_last_row(np.array([[1.0, 0.0], [0.0, -1.0]]), np.ones((2, 1)), out)
    assert not cholesky_last_row(np.array([[np.nan]]), np.ones((1, 1)), out)


def test_pseudo_inverse_matches_lstsq():
    rng = np.random.default_rng(1)
    for n in range(1, 7):
        for rank in range(1, n + 1):
            a = rng.normal(size=(rank, n))
            g = a.T @ a  # symmetric, rank ``rank``
            rhs = rng.normal(size=(n, 3))
            out = np.empty(3)
            pseudo_inverse_last_row(g, rhs, out)
            want = np.linalg.lstsq(g, rhs, rcond=None)[0][-1]
            np.testing.assert_allclose(out, want, rtol=1e-9, atol=1e-9)
    out = np.empty(2)
    pseudo_inverse_last_row(np.zeros((3, 3)), np.ones((3, 2)), out)
    assert out.tolist() == [0.0, 0.0]
