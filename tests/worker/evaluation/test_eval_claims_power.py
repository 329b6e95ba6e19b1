"""The smallest difference the claims' Welch test can find is the threshold Welch's test itself
draws: just above it p < 0.05, just below it not."""

from __future__ import annotations

import numpy as np
import pytest

from worker.evaluation.claims import ALPHA, welch
from worker.evaluation.claims_power import PAPER_SEEDS, smallest_detectable


def _samples(n: int, difference: float) -> tuple[np.ndarray, np.ndarray]:
    """Two samples of ``n`` values, standard deviation 1 each, means ``difference`` apart."""
    base = np.linspace(-1.0, 1.0, n)
    base = base / base.std(ddof=1)
    return base, base + difference


@pytest.mark.parametrize("n", [2, 3, PAPER_SEEDS, 10])
def test_the_threshold_is_where_welch_reaches_p_005(n: int) -> None:
    d = smallest_detectable(n)
    assert d is not None
    above, below = _samples(n, d * 1.001), _samples(n, d * 0.999)
    assert welch(*above)["p"] < ALPHA <= welch(*below)["p"]


def test_fewer_seeds_need_larger_differences_and_one_seed_has_no_test() -> None:
    values = [smallest_detectable(n) for n in (2, 3, 5, 10)]
    assert values == sorted(values, reverse=True)
    assert smallest_detectable(1) is None
