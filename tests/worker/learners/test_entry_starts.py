"""Entries' starts kept once per run (``entry_starts``): on random runs (lengths from 1 to past a
64-entry word, so runs within, across and over words), every entry's start read back (compiled,
from Python, and batched) is its run's; a plain array of starts converts to the same arrays the
appends write; a restore refuses arrays that are not ``n`` entries' runs (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.learners.entry_starts import WORD, EntryStarts, append_run, encode


def _filled(lengths: list[int]) -> tuple[EntryStarts, np.ndarray]:
    """A store's starts after one run per length, and the plain array of the same starts."""
    s = EntryStarts()
    plain: list[int] = []
    n, start = 0, 0
    for m in lengths:
        for b in s.buffers():
            b.reserve(m + 1)
        append_run(n, m, start, len(s.runs), s.runs.data, s.bits.data, s.ranks.data)
        s.grew(n, m)
        plain += [start] * m
        n += m
        start += int(m % 5) + 1  # starts grow from one run to the next
    return s, np.array(plain, dtype=np.int32)


lengths = st.lists(st.one_of(st.integers(1, 3), st.integers(60, 140)), min_size=1, max_size=40)


@settings(max_examples=120, deadline=None)
@given(lengths)
def test_every_entry_reads_its_runs_start(lengths: list[int]) -> None:
    s, plain = _filled(lengths)
    n = plain.shape[0]
    assert len(s.runs) == len(lengths)
    assert len(s.bits) == len(s.ranks) == (n + WORD - 1) // WORD
    np.testing.assert_array_equal(s.starts_at(np.arange(n), n), plain)
    picks = np.arange(n)[::7]
    assert [s.start_of(int(p), n) for p in picks] == plain[picks].tolist()
    assert s.start_of(-1, n) == plain[-1]
    assert s.start_of(np.int64(n - 1), n) == s.start_of(np.int32(n - 1), n) == plain[-1]
    runs, bits, ranks = encode(plain)
    assert runs.tobytes() == s.runs.view.tobytes()
    assert bits.tobytes() == s.bits.view.tobytes()
    assert ranks.tobytes() == s.ranks.view.tobytes()
    for state in (s.state(), {"starts": plain}):  # its own arrays, or the plain starts
        r = EntryStarts()
        r.restore(state, n)
        np.testing.assert_array_equal(r.starts_at(np.arange(n), n), plain)
    with pytest.raises(IndexError):
        s.start_of(n, n)
    with pytest.raises(IndexError):
        s.starts_at(np.array([n]), n)


@pytest.mark.parametrize(
    ("corrupt", "match"),
    [
        ("a run too many", "runs begun"),
        ("a rank off", "ranks"),
        ("a bit past the last entry", "past the last entry"),
        ("the first entry no run's", "first entry"),
        ("a word short", "for 200 entries"),
        ("ranks as int64", "for 200 entries"),
        ("runs not growing", "do not grow"),
    ],
)
def test_arrays_that_are_not_the_entries_runs_are_refused(corrupt: str, match: str) -> None:
    s, plain = _filled([3, 70, 1, 64, 2, 60])
    assert plain.shape[0] == 200
    state = {k: v.copy() for k, v in s.state().items()}
    if corrupt == "a run too many":
        state["runs"] = np.append(state["runs"], np.int32(99))
    elif corrupt == "a rank off":
        state["run_ranks"][2] += 1
    elif corrupt == "a bit past the last entry":
        state["run_bits"][-1] |= np.uint64(1) << np.uint64(200 % WORD + 1)
    elif corrupt == "the first entry no run's":
        state["run_bits"][0] &= ~np.uint64(1)
    elif corrupt == "a word short":
        state["run_bits"] = state["run_bits"][:-1]
    elif corrupt == "ranks as int64":
        state["run_ranks"] = state["run_ranks"].astype(np.int64)
    else:
        state["runs"][2] = state["runs"][1]
    with pytest.raises(ValueError, match=match):
        EntryStarts().restore(state, 200)


def test_a_state_taken_is_not_changed_by_later_runs() -> None:
    """A state's arrays are what the checkpoint's digest was computed on, however long after it
    is written: runs begun later in the same 64-entry word must not show in it."""
    s, _ = _filled([3, 2])
    state = s.state()
    before = {k: v.tobytes() for k, v in state.items()}
    for b in s.buffers():
        b.reserve(2)
    append_run(5, 1, 99, len(s.runs), s.runs.data, s.bits.data, s.ranks.data)  # same word
    s.grew(5, 1)
    assert {k: v.tobytes() for k, v in state.items()} == before
