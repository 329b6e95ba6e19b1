"""``sample_std``: the sample standard deviation over runs (``ddof=1``), 0 for one run, NaN
entries left out, the very bits of numpy's ``std`` where there is no NaN."""

from __future__ import annotations

import numpy as np

from worker.numerics.sample_std import sample_std


def test_it_is_numpys_sample_std_bit_for_bit():
    rng = np.random.default_rng(3)
    for runs in (2, 3, 5, 17):
        values = rng.standard_normal((runs, 40)) * 10.0 ** rng.uniform(-6, 6, 40)
        assert np.array_equal(sample_std(values), values.std(axis=0, ddof=1))
        assert float(sample_std(values[:, 0])) == values[:, 0].std(ddof=1)


def test_one_run_has_no_spread():
    assert sample_std([[1.0, 2.0, 3.0]]).tolist() == [0.0, 0.0, 0.0]
    assert float(sample_std([4.5])) == 0.0


def test_a_run_without_a_value_is_left_out():
    nan = np.nan
    values = np.array([[1.0, 1.0, nan], [3.0, nan, nan], [5.0, nan, nan]])
    got = sample_std(values)
    assert got[0] == np.std([1.0, 3.0, 5.0], ddof=1)
    assert got[1] == 0.0  # one run has a value
    assert np.isnan(got[2])  # none has


def test_along_another_axis():
    values = np.array([[1.0, 2.0, 4.0], [0.0, 0.0, 0.0]])
    assert np.array_equal(sample_std(values, axis=1), values.std(axis=1, ddof=1))
