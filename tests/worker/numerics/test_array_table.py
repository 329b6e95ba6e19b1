"""A table of arrays gives the compiled side the arrays themselves, and refuses what it cannot."""

from __future__ import annotations

import copy
import gc
import pickle
import weakref

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from worker.numerics.array_table import (
    INTEGER,
    SLOT,
    ArrayTable,
    array1,
    array2,
    array3,
    integer,
)


@njit(cache=True)
def _copies(t: np.ndarray) -> tuple:
    """Every entry of the test layout below, copied out of the table's memory."""
    return (
        array1(t, 0, np.float64).copy(),
        array2(t, 1, np.float64).copy(),
        array3(t, 2, np.float64).copy(),
        array1(t, 3, np.int16).copy(),
        array1(t, 4, np.int32).copy(),
        array2(t, 5, np.int32).copy(),
        array1(t, 6, np.int64).copy(),
        array2(t, 7, np.int64).copy(),
        integer(t, 8),
    )


@njit(cache=True)
def _write(t: np.ndarray, value: float) -> None:
    """Write ``value`` into every element of entry 1 (a 2-D float array)."""
    a = array2(t, 1, np.float64)
    a[:] = value


LAYOUT = (
    (np.float64, 1),
    (np.float64, 2),
    (np.float64, 3),
    (np.int16, 1),
    (np.int32, 1),
    (np.int32, 2),
    (np.int64, 1),
    (np.int64, 2),
    INTEGER,
)


def _arrays(rng: np.random.Generator, n: int, m: int) -> tuple:
    return (
        rng.random(n),
        rng.random((n, m)),
        rng.random((m, 2, n)),
        rng.integers(-(2**15), 2**15, n).astype(np.int16),
        rng.integers(-(2**31), 2**31, n).astype(np.int32),
        rng.integers(-(2**31), 2**31, (n, m)).astype(np.int32),
        rng.integers(-(2**62), 2**62, n),
        rng.integers(-(2**62), 2**62, (m, n)),
    )


@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.integers(0, 9),
    st.integers(0, 5),
    st.integers(-(2**63), 2**63 - 1),
)
def test_every_entry_comes_back_as_it_went_in(seed, n, m, k):
    arrays = _arrays(np.random.default_rng(seed), n, m)
    holder = ArrayTable(LAYOUT, (*arrays, k))
    assert holder.table.shape == (SLOT * len(LAYOUT),)
    back = _copies(holder.table)
    for a, b in zip(arrays, back[:-1], strict=True):
        assert b.dtype == a.dtype
        assert b.shape == a.shape
        assert np.array_equal(a, b)
    assert back[-1] == k


def test_the_compiled_side_sees_the_same_memory():
    arrays = _arrays(np.random.default_rng(1), 4, 3)
    holder = ArrayTable(LAYOUT, (*arrays, 0))
    _write(holder.table, 2.5)
    assert np.all(arrays[1] == 2.5)
    arrays[1][0, 0] = -1.0
    assert _copies(holder.table)[1][0, 0] == -1.0


def test_the_holder_keeps_its_arrays_alive():
    arrays = list(_arrays(np.random.default_rng(2), 5, 2))
    expected = arrays[1].copy()
    ref = weakref.ref(arrays[1])
    holder = ArrayTable(LAYOUT, (*arrays, 7))
    del arrays
    gc.collect()
    assert ref() is not None  # held by the table's holder only
    assert np.array_equal(_copies(holder.table)[1], expected)
    assert holder.arrays[1] is ref()
    del holder
    gc.collect()
    assert ref() is None  # and freed with it


@pytest.mark.parametrize(
    "bad",
    [
        np.ones((4, 6))[:, ::2],  # not contiguous
        np.asfortranarray(np.ones((4, 3))),  # Fortran order
        np.ones((4, 3), dtype=np.float32),  # wrong dtype
        np.ones((4, 3), dtype=">f8"),  # wrong byte order
        np.ones(12),  # wrong number of dimensions
        [[1.0, 2.0]],  # not an array
    ],
)
def test_an_array_not_as_declared_is_refused(bad):
    with pytest.raises(ValueError):
        ArrayTable(((np.float64, 2),), (bad,))


def test_a_read_only_array_is_refused():
    a = np.ones((2, 2))
    a.flags.writeable = False
    with pytest.raises(ValueError):
        ArrayTable(((np.float64, 2),), (a,))


def test_integers_and_counts_are_checked():
    with pytest.raises(ValueError):
        ArrayTable((INTEGER,), (np.ones(1),))
    with pytest.raises(ValueError):
        ArrayTable((INTEGER,), (1.5,))
    with pytest.raises(ValueError):
        ArrayTable((INTEGER, INTEGER), (1,))
    with pytest.raises(ValueError):
        ArrayTable(((np.float64, 4),), (np.ones((1, 1, 1, 1)),))
    assert ArrayTable((INTEGER,), (np.int16(-3),)).table[0] == -3


def test_a_copy_of_the_holder_tables_its_copied_arrays():
    arrays = _arrays(np.random.default_rng(3), 4, 2)
    holder = ArrayTable(LAYOUT, (*arrays, 9))
    for twin in (copy.deepcopy(holder), pickle.loads(pickle.dumps(holder))):
        assert twin.table[0] != holder.table[0]  # another array, another address
        _write(twin.table, 4.0)
        assert np.all(twin.arrays[1] == 4.0)
        assert not np.any(arrays[1] == 4.0)  # the original untouched
        assert _copies(twin.table)[-1] == 9
