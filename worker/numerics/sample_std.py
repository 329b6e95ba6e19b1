"""The spread every summary of runs reports: the sample standard deviation over runs (``ddof=1``),
0 where a single run has a value. One definition, so that ``impb reproduce``'s table and figures,
``impb sweep --out``'s cell table, a study and the server's aggregates and cell table give the
same number for the same runs. The server imports it: numpy only, no learner code.
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import ArrayLike


def sample_std(values: ArrayLike, axis: int = 0) -> np.ndarray:
    """The sample std of ``values`` along ``axis`` (the runs), NaN entries left out (a run
    without a value there): 0 where one value remains, NaN where none does.

    For values without NaN this is ``np.std(values, axis, ddof=1)`` bit for bit wherever there
    are two values or more. A 1-D input gives a 0-d array (``float()`` of it is the number)."""
    a = np.asarray(values, dtype=float)
    count = np.sum(~np.isnan(a), axis=axis)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # fewer than two values: NaN, replaced
        std = np.nanstd(a, axis=axis, ddof=1)
    return np.where(count == 1, 0.0, std)
