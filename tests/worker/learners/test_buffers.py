"""RowBuffer's growth: a large buffer is resized in place (no second copy of it held while it
grows) unless a view of it lives, which then stays valid; its rows are kept either way."""

from __future__ import annotations

import numpy as np

from worker.learners.buffers import IN_PLACE_BYTES, RowBuffer


def _large(rows: int = 4) -> RowBuffer:
    buffer = RowBuffer((rows,))
    n = IN_PLACE_BYTES // (8 * rows) + 1
    buffer.extend(np.arange(n * rows, dtype=float).reshape(n, rows))
    return buffer


def test_a_large_buffer_grows_in_place_keeping_its_rows() -> None:
    buffer = _large()
    want = buffer.view.copy()
    data = buffer.data
    del data  # no view left: the array may be resized where it is
    before = id(buffer.data)
    buffer.reserve(buffer.room + 1)
    assert id(buffer.data) == before
    np.testing.assert_array_equal(buffer.view, want)
    buffer.extend(np.ones((3, 4)))
    np.testing.assert_array_equal(buffer.view[: len(want)], want)


def test_a_view_alive_makes_it_copy_and_the_view_stays_valid() -> None:
    buffer = _large()
    view = buffer.view
    want = view.copy()
    before = buffer.data
    buffer.reserve(buffer.room + 1)
    assert buffer.data is not before
    np.testing.assert_array_equal(view, want)
    np.testing.assert_array_equal(buffer.view, want)


def test_small_buffers_grow_by_copy() -> None:
    buffer = RowBuffer((), np.int32)
    buffer.extend(np.arange(64, dtype=np.int32))
    before = id(buffer.data)
    buffer.append(64)
    assert id(buffer.data) != before
    np.testing.assert_array_equal(buffer.view, np.arange(65))
