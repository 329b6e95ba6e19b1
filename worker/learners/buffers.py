"""Append-only arrays with amortized O(1) growth.

The memories grow by a few rows every iteration for 25,000 iterations; ``np.concatenate`` at each
append would copy the whole history every time. A buffer doubles its capacity instead and hands
out views of its filled part. Rows once written are never modified, so a view taken earlier (or
a KD-tree built on one) stays valid after the buffer reallocates.
"""

from __future__ import annotations

import numpy as np


class RowBuffer:
    """A growing ``(n, *row_shape)`` array of one dtype."""

    def __init__(self, row_shape: tuple[int, ...] = (), dtype: type | np.dtype = float) -> None:
        self._data = np.empty((64, *row_shape), dtype=dtype)
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def _reserve(self, extra: int) -> None:
        need = self._n + extra
        if need > self._data.shape[0]:
            capacity = max(need, 2 * self._data.shape[0])
            data = np.empty((capacity, *self._data.shape[1:]), dtype=self._data.dtype)
            data[: self._n] = self._data[: self._n]
            self._data = data

    def extend(self, rows: np.ndarray) -> None:
        """Append ``rows`` (shape ``(m, *row_shape)``)."""
        m = rows.shape[0]
        self._reserve(m)
        self._data[self._n : self._n + m] = rows
        self._n += m

    def fill(self, value: object, m: int) -> None:
        """Append ``m`` rows equal to ``value``."""
        self._reserve(m)
        self._data[self._n : self._n + m] = value
        self._n += m

    def append(self, row: object) -> None:
        self._reserve(1)
        self._data[self._n] = row
        self._n += 1

    @property
    def view(self) -> np.ndarray:
        """The filled rows (a view, valid forever since written rows never change)."""
        return self._data[: self._n]

    def readonly(self) -> np.ndarray:
        v = self._data[: self._n].view()
        v.flags.writeable = False
        return v
