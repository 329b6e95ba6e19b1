"""Where each entry of one space's store begins among the executed policies' primitives, kept
once per episode, not once per entry.

Why: an episode adds to a space one entry per record reaching it, every one of them a prefix of
the same policy, so of the same start (the row of ``EpisodicMemory._prim_ids`` where that policy
begins). One int32 an entry was ~35 bytes an IM-PB iteration (8.7 entries, 3.1 episode runs), a
twenty-fifth of a long run's memory. Here a space keeps, per *run* (the entries one episode
added), its start (``runs``, int32), and per entry one bit, set on a run's first entry (``bits``,
uint64 words), with each word's count of runs begun before it (``ranks``, int32): ~14 bytes an
iteration. Entry ``p``'s run is the number of set bits up to and including bit ``p``, less one:
the count before its word plus the bits of its word up to it (a popcount). Starts strictly grow
from one episode to the next (each policy adds at least one primitive), so the runs are also the
maximal runs of equal starts: a plain array of starts, as the state stored it, converts both ways.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from worker.learners.buffers import RowBuffer

WORD = 64
_ALL = np.uint64(0xFFFFFFFFFFFFFFFF)


@njit(cache=True, inline="always")
def _popcount(x: np.uint64) -> int:
    """The set bits of a 64-bit word (the classic SWAR reduction, all in uint64)."""
    x = x - ((x >> np.uint64(1)) & np.uint64(0x5555555555555555))
    x = (x & np.uint64(0x3333333333333333)) + ((x >> np.uint64(2)) & np.uint64(0x3333333333333333))
    x = (x + (x >> np.uint64(4))) & np.uint64(0x0F0F0F0F0F0F0F0F)
    return int((x * np.uint64(0x0101010101010101)) >> np.uint64(56))


@njit(cache=True, inline="always")
def entry_start(p: int, runs: np.ndarray, bits: np.ndarray, ranks: np.ndarray) -> int:
    """The start of entry ``p`` (its run's)."""
    w = p >> 6
    upto = _ALL >> np.uint64(63 - (p & 63))  # bits 0..p of the word
    return int(runs[ranks[w] + _popcount(bits[w] & upto) - 1])


@njit(cache=True)
def entry_starts(
    positions: np.ndarray, n: int, runs: np.ndarray, bits: np.ndarray, ranks: np.ndarray
) -> np.ndarray:
    """``entry_start`` of each of ``positions`` of the ``n`` entries (int64); a position out of
    them is refused."""
    out = np.empty(positions.shape[0], np.int64)
    for j in range(positions.shape[0]):
        p = positions[j]
        if p < 0 or p >= n:
            raise IndexError("entry starts: a position out of the entries")
        out[j] = entry_start(p, runs, bits, ranks)
    return out


@njit(cache=True)
def last_end(
    n: int, runs: np.ndarray, bits: np.ndarray, ranks: np.ndarray, sizes: np.ndarray
) -> int:
    """The largest ``start + size`` of the ``n`` entries: where the furthest of their policies
    ends among the primitive ids (a restored state's must be within them)."""
    out = 0
    for p in range(n):
        end = entry_start(p, runs, bits, ranks) + sizes[p]
        if end > out:
            out = end
    return out


@njit(cache=True, inline="always")
def append_run(
    at: int, m: int, start: int, n_runs: int, runs: np.ndarray, bits: np.ndarray, ranks: np.ndarray
) -> None:
    """Entries ``[at, at + m)`` (``m >= 1``), one episode's, begin at ``start``: run ``n_runs``
    is written, each word they open is zeroed with its count of runs before it, and the run's
    first bit is set. The arrays have room (one run, the words up to entry ``at + m - 1``)."""
    runs[n_runs] = start
    for q in range((at + WORD - 1) // WORD * WORD, at + m, WORD):  # the words they open
        bits[q >> 6] = 0
        ranks[q >> 6] = n_runs + (q != at)  # the run counts once it began before the word
    bits[at >> 6] |= np.uint64(1) << np.uint64(at & 63)


class EntryStarts:
    """One space's starts: the three buffers, written by the memory's compiled append
    (``memory_append``) and read here."""

    def __init__(self) -> None:
        self.runs = RowBuffer((), np.int32)  # < 2**31 primitives: 10**8 iterations
        self.bits = RowBuffer((), np.uint64)
        self.ranks = RowBuffer((), np.int32)

    def buffers(self) -> tuple[RowBuffer, RowBuffer, RowBuffer]:
        return self.runs, self.bits, self.ranks

    def grew(self, n: int, m: int) -> None:
        """One run of ``m`` entries was appended after ``n``."""
        self.runs.grew(1)
        words = (n + m + WORD - 1) // WORD - (n + WORD - 1) // WORD
        if words:
            self.bits.grew(words)
            self.ranks.grew(words)

    def start_of(self, p: int, n: int) -> int:
        """``entry_start`` from Python, for entry ``p`` of the ``n`` (negative: from the end, as
        a sequence counts), without a compiled call's dispatch."""
        p = int(p)  # a numpy integer's arithmetic below would overflow at bit 63
        if not -n <= p < n:
            raise IndexError(f"entry starts: entry {p} of {n}")
        p %= n
        w = p >> 6  # the whole arrays (no view made per call): p is in the filled rows
        word = int(self.bits.data[w]) & ((2 << (p & 63)) - 1)
        return int(self.runs.data[int(self.ranks.data[w]) + word.bit_count() - 1])

    def starts_at(self, positions: np.ndarray, n: int) -> np.ndarray:
        """The starts of entries ``positions`` of the ``n`` (int64; a position out of them is
        refused, as a view's ``take`` refuses it)."""
        out: np.ndarray = entry_starts(
            np.asarray(positions, dtype=np.int64),
            n,
            self.runs.data,
            self.bits.data,
            self.ranks.data,
        )
        return out

    def state(self) -> dict[str, np.ndarray]:
        return {
            "runs": self.runs.state(),
            # A copy: a word's bits change as runs begin in it (the other two are views of rows
            # that never change once written, as a state's arrays must be).
            "run_bits": self.bits.view.copy(),
            "run_ranks": self.ranks.state(),
        }

    def restore(self, state: dict[str, np.ndarray], n: int) -> None:
        """Hold the runs of ``n`` entries: the state's own (``state()``) or, from a state that
        stored every entry's start (``"starts"``), those starts' runs. Refuses arrays that do
        not describe ``n`` entries' runs."""
        if "starts" in state:
            runs, bits, ranks = encode(np.asarray(state["starts"]))
        else:
            runs, bits, ranks = (np.asarray(state[k]) for k in ("runs", "run_bits", "run_ranks"))
        _check(runs, bits, ranks, n)
        self.runs.restore(runs)
        self.bits.restore(bits)
        self.ranks.restore(ranks)


def encode(starts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(runs, bits, ranks)`` of a plain array of starts (int32, one an entry)."""
    if starts.ndim != 1 or starts.dtype != np.int32:
        raise ValueError(f"entry starts: starts is {starts.dtype}{list(starts.shape)}")
    n = starts.shape[0]
    first = np.ones(n, dtype=bool)
    first[1:] = starts[1:] != starts[:-1]
    words = (n + WORD - 1) // WORD
    padded = np.zeros(words * WORD, dtype=bool)
    padded[:n] = first
    bits = np.packbits(padded, bitorder="little").view("<u8").astype(np.uint64)
    counts = padded.reshape(words, WORD).sum(axis=1)
    ranks = np.zeros(words, dtype=np.int32)
    ranks[1:] = np.cumsum(counts[:-1])
    return starts[first].copy(), bits, ranks


def _check(runs: np.ndarray, bits: np.ndarray, ranks: np.ndarray, n: int) -> None:
    """Refuse arrays that are not ``n`` entries' runs: the dtypes, one word per 64 entries, no
    bit past entry ``n - 1``, entry 0 a run's first, each word's rank the bits before it, one
    run per set bit."""
    words = (n + WORD - 1) // WORD
    if not (
        runs.dtype == np.int32
        and runs.ndim == 1
        and bits.dtype == np.uint64
        and bits.shape == (words,)
        and ranks.dtype == np.int32
        and ranks.shape == (words,)
    ):
        raise ValueError(
            f"entry starts: runs {runs.dtype}{list(runs.shape)}, bits {bits.dtype}"
            f"{list(bits.shape)}, ranks {ranks.dtype}{list(ranks.shape)} for {n} entries"
        )
    if not n:
        if runs.shape[0]:
            raise ValueError("entry starts: runs without entries")
        return
    counts = np.bitwise_count(bits).astype(np.int64)
    tail = n - WORD * (words - 1)  # entries of the last word
    if tail < WORD and int(bits[-1]) >> tail:
        raise ValueError("entry starts: a run begins past the last entry")
    if not int(bits[0]) & 1:
        raise ValueError("entry starts: the first entry begins no run")
    if ranks[0] != 0 or not np.array_equal(ranks[1:], np.cumsum(counts)[:-1]):
        raise ValueError("entry starts: the words' ranks are not their runs before")
    if int(counts.sum()) != runs.shape[0]:
        raise ValueError(f"entry starts: {int(counts.sum())} runs begun, {runs.shape[0]} stored")
    if runs[0] < 0 or (runs[1:] <= runs[:-1]).any():
        raise ValueError("entry starts: the runs' starts do not grow from 0 on")


def warm() -> None:
    """Compile (or load from the cache) the reader (the append is warmed with the memory)."""
    runs, bits, ranks = encode(np.array([0, 0, 3], dtype=np.int32))
    entry_starts(np.arange(3), 3, runs, bits, ranks)
    last_end(3, runs, bits, ranks, np.ones(3, np.int16))
