"""Arrays handed to a compiled call as one table of their addresses and shapes.

Why: numba's dispatcher unboxes every array argument of a call from Python on its own (a type
fingerprint, then a memory record allocated and freed): ~100 ns, 500-800 instructions, an array.
The learners' hottest calls take a dozen or more arrays that change only when one is replaced
(an index rebuilt, a buffer grown), several times an iteration: a least-perf search's 15 arrays
cost ~1,600 ns of dispatch on this project's machines before any work. An ``ArrayTable`` holds
those arrays and one int64 array, the *table*, of their addresses and shapes; the call takes the
table, and the compiled side turns each entry back into an array (``array1``, ``array2``,
``array3``: ``numba.carray`` over the entry's address and shape, no copy) and calls the kernel
(an njit-to-njit call: no dispatch). One array unboxed instead of a dozen: ~430 ns.

The table: entry ``i`` is the ``SLOT`` words ``table[SLOT * i : SLOT * (i + 1)]``; an array's
are its address and its extents (``MAX_NDIM`` at most, unused ones 0), an integer's the integer
itself (``integer``).

Why it is safe:

- lifetime: the ``ArrayTable`` keeps every array of its table referenced, so no address in it
  outlives its array while the holder is alive (a copy of the holder, ``copy`` or ``pickle``,
  makes its table anew from the copied arrays); the arrays rebuilt from it own nothing (no
  memory record), so a kernel must not return one of them or a view of one (the kernels called
  through a table return scalars or arrays of their own);
- contiguity and dtype: an array is taken only C-contiguous, aligned, writeable, of exactly the
  declared dtype (byte order included) and number of dimensions, so the array rebuilt from its
  address, shape and declared dtype has the same elements, strides and type as the array itself
  (numba types a C-contiguous argument as a 'C' array, as ``carray`` makes it: the kernel sees the
  same type either way, and computes the same bits);
- bounds: the extents are the array's own, so every index valid on the array is valid on its
  rebuilt copy and the kernel's loops run over the same ranges;
- staleness: the table is made again whenever one of its arrays is replaced (its owner checks,
  before a call, that the arrays it bound are still the ones it holds: ``GroupedIndex``, an
  interest tree's ``bind``); writes into the arrays themselves are seen, being the same memory.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

import numpy as np
from numba import carray, njit, types
from numba.core import cgutils
from numba.extending import intrinsic

SLOT = 4  # words an entry: an address and up to three extents, or one integer
MAX_NDIM = SLOT - 1
INTEGER = None  # an entry's declaration for an integer (an array's is ``(dtype, ndim)``)

Declaration = tuple[type | np.dtype, int] | None


class ArrayTable:
    """The table of some arrays and integers (``table``), holding the arrays alive.

    ``layout`` declares each entry: ``(dtype, ndim)`` for an array, ``INTEGER`` for an int;
    ``values`` are the entries themselves, in that order. An array not of its declared dtype and
    number of dimensions, or not C-contiguous, aligned and writeable, is refused (``ValueError``).
    """

    __slots__ = ("_layout", "_values", "table")

    def __init__(self, layout: tuple[Declaration, ...], values: tuple[Any, ...]) -> None:
        if len(layout) != len(values):
            raise ValueError(f"{len(values)} values for a layout of {len(layout)} entries")
        table = np.zeros(SLOT * len(layout), dtype=np.int64)
        for i, (declared, value) in enumerate(zip(layout, values, strict=True)):
            s = SLOT * i
            if declared is INTEGER:
                if isinstance(value, np.ndarray) or not isinstance(value, int | np.integer):
                    raise ValueError(f"entry {i}: an integer expected, got {type(value).__name__}")
                table[s] = value
                continue
            dtype, ndim = np.dtype(declared[0]), declared[1]
            _check(i, value, dtype, ndim)
            table[s] = value.ctypes.data
            table[s + 1 : s + 1 + ndim] = value.shape
        self.table = table
        self._layout = layout
        self._values = tuple(values)  # what keeps the arrays' memory alive

    @property
    def arrays(self) -> tuple[np.ndarray, ...]:
        """The arrays of the table, in entry order."""
        return tuple(v for v in self._values if isinstance(v, np.ndarray))

    def __reduce__(self) -> tuple[type[ArrayTable], tuple[Any, ...]]:
        """A copy (``copy``, ``pickle``) is a table made anew of the copied arrays: the
        addresses are never copied, only the arrays are."""
        return ArrayTable, (self._layout, self._values)


def _check(i: int, a: object, dtype: np.dtype, ndim: int) -> None:
    """Refuse an entry ``i`` that is not an array as the table declares it."""
    if not isinstance(a, np.ndarray):
        raise ValueError(f"entry {i}: an array expected, got {type(a).__name__}")
    if not 1 <= ndim <= MAX_NDIM:
        raise ValueError(f"entry {i}: {ndim} dimensions declared, 1..{MAX_NDIM} allowed")
    if a.dtype != dtype:
        raise ValueError(f"entry {i}: dtype {a.dtype} where {dtype} is declared")
    if a.ndim != ndim:
        raise ValueError(f"entry {i}: {a.ndim} dimensions where {ndim} are declared")
    flags = a.flags
    if not (flags.c_contiguous and flags.aligned and flags.writeable):
        raise ValueError(f"entry {i}: not a C-contiguous, aligned, writeable array")


# -- the compiled side ---------------------------------------------------------------------------


def _pointer_typing(typingctx: Any, address: types.Integer) -> Any:
    """The typing and code of ``_pointer``: an int64 of a table as a ``void *``."""
    sig = types.voidptr(address)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return sig, codegen


# The address of a table's entry as a ``void *``, for ``carray`` (compiled code only).
_pointer = cast(Callable[[int], Any], intrinsic(_pointer_typing))


@njit(cache=True, inline="always")
def array1(table: np.ndarray, i: int, dtype: Any) -> np.ndarray:
    """Entry ``i`` of ``table``, a 1-D array of ``dtype`` (the memory of the table's array)."""
    s = SLOT * i
    return carray(_pointer(table[s]), (table[s + 1],), dtype)


@njit(cache=True, inline="always")
def array2(table: np.ndarray, i: int, dtype: Any) -> np.ndarray:
    """Entry ``i`` of ``table``, a 2-D array of ``dtype``."""
    s = SLOT * i
    return carray(_pointer(table[s]), (table[s + 1], table[s + 2]), dtype)


@njit(cache=True, inline="always")
def array3(table: np.ndarray, i: int, dtype: Any) -> np.ndarray:
    """Entry ``i`` of ``table``, a 3-D array of ``dtype``."""
    s = SLOT * i
    return carray(_pointer(table[s]), (table[s + 1], table[s + 2], table[s + 3]), dtype)


@njit(cache=True, inline="always")
def integer(table: np.ndarray, i: int) -> int:
    """Entry ``i`` of ``table``, an integer."""
    return table[SLOT * i]  # type: ignore[no-any-return]
