"""Append-only arrays with amortized O(1) growth.

The memories grow by a few rows every iteration for 25,000 iterations; ``np.concatenate`` at each
append would copy the whole history every time. A buffer grows its capacity by half instead
(doubling would leave a quarter of the memory unused on average, and the moment of a copy holds
both arrays) and hands out views of its filled part. Rows once written are never modified, so a
view taken earlier (or a KD-tree built on one) stays valid after the buffer reallocates.

``return_freed_memory``: glibc's allocator raises its mmap threshold each time a large block is
freed, after which a growing buffer's replaced arrays stay in the process's heap as holes no later
(larger) array fits: the resident memory of a long run grew by ~4 KB an iteration for ~2.5 of
data. A fixed threshold gives every large array back to the system when it is replaced. It also
turns off numpy's transparent-huge-page advice (``madvise(MADV_HUGEPAGE)`` on every array of
4 MB or more): a growing buffer's or a forest's capacity is untouched and costs nothing until
written, but under that advice the kernel backs it in 2 MB pages, so each of the dozens of large
buffers of a long run held up to 2 MB it did not use (IM-PB at 100,000 iterations: 6 MB of
max RSS, 0.07 KB an iteration from 10,000 on; no slower, measured at 25,000 and 100,000).
"""

from __future__ import annotations

import ctypes
import ctypes.util

import numpy as np

GROWTH = 1.5
_M_MMAP_THRESHOLD = -3  # glibc's mallopt parameter
_MMAP_THRESHOLD = 1 << 17  # glibc's initial value, kept fixed


def return_freed_memory() -> bool:
    """Fix glibc's mmap threshold and turn off numpy's huge-page advice (see the module's
    docstring); False where there is no glibc."""
    _no_huge_pages()
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        return bool(libc.mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD))
    except (OSError, AttributeError):
        return False


def _no_huge_pages() -> None:
    """numpy's switch of its huge-page advice (numpy >= 1.20; absent elsewhere: nothing)."""
    from numpy._core import multiarray

    switch = getattr(multiarray, "_set_madvise_hugepage", None)
    if switch is not None:
        switch(False)


class RowBuffer:
    """A growing ``(n, *row_shape)`` array of one dtype.

    Appends are the learners' most frequent calls (dozens an iteration), so the capacity test is
    inlined in each and the object has slots: a call costs ~0.3 us rather than ~1.
    """

    __slots__ = ("_cap", "_data", "_n")

    def __init__(self, row_shape: tuple[int, ...] = (), dtype: type | np.dtype = float) -> None:
        self._data = np.empty((64, *row_shape), dtype=dtype)
        self._cap = 64
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def reserve(self, extra: int) -> None:
        """Room for ``extra`` more rows (a reallocation, if any, now)."""
        need = self._n + extra
        if need > self._cap:
            capacity = max(need, int(GROWTH * self._cap))
            data = np.empty((capacity, *self._data.shape[1:]), dtype=self._data.dtype)
            data[: self._n] = self._data[: self._n]
            self._data = data
            self._cap = capacity

    def extend(self, rows: np.ndarray) -> None:
        """Append ``rows`` (shape ``(m, *row_shape)``)."""
        n = self._n
        end = n + rows.shape[0]
        if end > self._cap:
            self.reserve(end - n)
        self._data[n:end] = rows
        self._n = end

    def fill(self, value: object, m: int) -> None:
        """Append ``m`` rows equal to ``value``."""
        n = self._n
        if n + m > self._cap:
            self.reserve(m)
        self._data[n : n + m] = value
        self._n = n + m

    def append(self, row: object) -> None:
        n = self._n
        if n == self._cap:
            self.reserve(1)
        self._data[n] = row
        self._n = n + 1

    @property
    def room(self) -> int:
        """How many more rows fit before the next reallocation."""
        return self._cap - self._n

    @property
    def data(self) -> np.ndarray:
        """The whole array, filled rows and room: for a compiled writer, which writes rows
        ``[len, len + m)`` and then calls ``grew(m)``. Valid until the next reallocation."""
        return self._data

    def grew(self, m: int) -> None:
        """``m`` rows were written past the filled ones (into ``data``, within ``room``)."""
        self._n += m

    @property
    def view(self) -> np.ndarray:
        """The filled rows (a view, valid forever since written rows never change)."""
        return self._data[: self._n]

    def readonly(self) -> np.ndarray:
        v = self._data[: self._n].view()
        v.flags.writeable = False
        return v

    # -- state (worker.learners.learner_state) ----------------------------------------------------

    def state(self) -> np.ndarray:
        """The filled rows (read-only; a view, not a copy: written rows never change), what a
        restored buffer holds (its capacity is no state: spare rows are never read)."""
        return self.readonly()

    def restore(self, rows: np.ndarray) -> None:
        """Hold exactly ``rows`` (of this buffer's row shape and dtype), in place: an index
        sharing this buffer sees them too."""
        data = self._data
        if rows.shape[1:] != data.shape[1:] or rows.dtype != data.dtype:
            raise ValueError(
                f"buffer state: rows {rows.dtype}{list(rows.shape)} for a buffer of "
                f"{data.dtype}{list(data.shape[1:])}"
            )
        n = rows.shape[0]
        cap = max(64, n)
        self._data = np.empty((cap, *data.shape[1:]), dtype=data.dtype)
        self._data[:n] = rows
        self._cap = cap
        self._n = n
