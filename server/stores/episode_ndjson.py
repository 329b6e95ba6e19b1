"""A batch of episode records as NDJSON bytes, written by a compiled loop.

Byte for byte what ``json.dumps(record.to_json())`` gives for each record (a NaN in a policy,
which would be a bare ``NaN``, is ``null`` here, as an unreached outcome is). Why it is built
this way: a 25,000-record log holds ~2.5 million floats, and Python's ``float.__repr__`` (what
``json`` writes) costs ~0.3 us each, more than the whole export may take. So:

- every float of the batch is written at once by ``orjson`` (Ryu: the shortest digits that read
  back, the nearest of them on a tie, as Python's repr picks them). orjson spells a number
  differently from Python only outside ``1e-4 <= |v| < 1e16`` (``1e-05`` against ``0.00001``,
  ``1e+16`` against ``1e16``) and writes infinities as ``null``: the values outside
  ``[1e-3, 1e15)`` (and the infinities) are written by ``float.__repr__`` instead, a handful;
- one compiled pass then lays out the records: the fixed phrases, the integers, and each
  number's text copied from those two tables, NaN padding of goals and subtasks dropped.

The test (tests/server/test_episode_export.py) compares with the per-record ``json.dumps`` on
real logs of every learner and on arbitrary floats (every magnitude, ``-0.0``, subnormals,
infinities, NaN).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import orjson
from numba import njit

from worker.protocol import EXPLORATIONS, STRATEGIES, EpisodeBatch, field_json

_SAFE_LO = 1e-3  # orjson's spelling is Python's from 1e-4 on: a margin of one decade
_SAFE_HI = 1e15  # ... and below 1e16

# The fixed text between the values, in the order a record is written; then the names.
_PHRASES = [
    '{"iteration": ',
    ', "strategy": ',
    ', "mode": ',
    ', "goal_space": ',
    ', "goal": ',
    ', "exploration": ',
    ', "procedure": ',
    '{"space_a": ',
    ', "space_b": ',
    ', "target_a": ',
    ', "target_b": ',
    ', "refined_a": ',
    ', "refined_b": ',
    "}",
    ', "policy": [',
    '], "outcomes": [',
    "]}\n",
    "null",
    ", ",
    "[",
    "]",
]
(
    P_ITERATION,
    P_STRATEGY,
    P_MODE,
    P_GOAL_SPACE,
    P_GOAL,
    P_EXPLORATION,
    P_PROCEDURE,
    P_SPACE_A,
    P_SPACE_B,
    P_TARGET_A,
    P_TARGET_B,
    P_REFINED_A,
    P_REFINED_B,
    P_CLOSE,
    P_POLICY,
    P_OUTCOMES,
    P_END,
    P_NULL,
    P_COMMA,
    P_OPEN,
    P_SHUT,
) = range(len(_PHRASES))
P_STRATEGIES = len(_PHRASES)
P_EXPLORATIONS = P_STRATEGIES + len(STRATEGIES)
_ALL = _PHRASES + [f'"{n}"' for n in STRATEGIES] + [f'"{n}"' for n in EXPLORATIONS]
PHRASES = np.frombuffer("".join(_ALL).encode(), dtype=np.uint8)
PHRASE_OFFSETS = np.cumsum([0] + [len(p.encode()) for p in _ALL]).astype(np.int64)


def ndjson_bytes(batch: EpisodeBatch) -> bytes:
    """The batch's records, one JSON object a line; a learner's record fields, if it declares
    any, close each line as an object ``"fields": {name: value}`` (``EpisodeRecord.to_json``)."""
    core = _core_bytes(batch)
    if not batch.extra or not core:
        return core
    lines = core.split(b"\n")[:-1]  # JSON text holds no raw newline: one line a record
    names = list(batch.extra)
    out = []
    for i, line in enumerate(lines):
        values = {n: field_json(batch.extra[n][i]) for n in names}
        out.append(line[:-1] + b', "fields": ' + json.dumps(values).encode() + b"}\n")
    return b"".join(out)


def _core_bytes(batch: EpisodeBatch) -> bytes:
    """The records' core fields, one JSON object a line, by the compiled loop."""
    if len(batch) == 0:
        return b""
    parts = (batch.policies, batch.outcomes, batch.goal, batch.proc_subtasks)
    flat = np.concatenate([np.ascontiguousarray(p, dtype=np.float64).reshape(-1) for p in parts])
    text = np.frombuffer(orjson.dumps(flat, option=orjson.OPT_SERIALIZE_NUMPY), dtype=np.uint8)
    magnitude = np.abs(flat)
    other = np.flatnonzero(
        ((magnitude < _SAFE_LO) & (magnitude != 0)) | (magnitude >= _SAFE_HI)  # NaN: False
    )
    spelled = [
        "Infinity" if v == np.inf else "-Infinity" if v == -np.inf else float.__repr__(v)
        for v in flat[other].tolist()
    ]
    other_text = np.frombuffer("".join(spelled).encode(), dtype=np.uint8)
    other_offsets = np.cumsum([0] + [len(s) for s in spelled]).astype(np.int64)
    other_index = np.full(len(flat), -1, dtype=np.int64)
    other_index[other] = np.arange(len(other))
    sizes = [p.size for p in parts]
    columns = (
        np.ascontiguousarray(batch.iteration, dtype=np.int64),
        np.ascontiguousarray(batch.strategy, dtype=np.int64),
        np.ascontiguousarray(batch.mode, dtype=np.int64),
        np.ascontiguousarray(batch.goal_space, dtype=np.int64),
        np.ascontiguousarray(batch.exploration, dtype=np.int64),
        np.ascontiguousarray(batch.proc_spaces, dtype=np.int64),
        np.ascontiguousarray(batch.offsets, dtype=np.int64),
    )
    numbers = (flat, text, _starts(text, len(flat)), other_index, other_text, other_offsets)
    bases = np.cumsum([0] + sizes[:3]).astype(np.int64)  # where each part starts in ``flat``
    widths = np.array([batch.policies.shape[1], batch.outcomes.shape[1], batch.goal.shape[1]])
    # An upper bound of the length (the loop writes without bounds checks): every number's
    # text, a ", " before each, a record's phrases (at most all of them) and five integers of at
    # most 20 characters, and "[", "]" and ", " around each of its rows (with its goal's and its
    # four subtasks').
    rows = batch.policies.shape[0] + batch.outcomes.shape[0] + 5 * len(batch)
    per_record = int(PHRASE_OFFSETS[-1]) + 5 * 20
    room = len(text) + len(other_text) + 2 * len(flat) + per_record * len(batch) + 4 * rows
    args = (columns, numbers, bases, widths.astype(np.int64), (PHRASES, PHRASE_OFFSETS))
    out = np.empty(room, dtype=np.uint8)
    return out[: _write(*args, out)].tobytes()


@njit(cache=True)
def _starts(text: np.ndarray, n: int) -> np.ndarray:
    """Where each number of orjson's ``[a,b,...]`` starts; ``starts[n]`` is the closing ``]``
    plus one, so number ``k`` is ``text[starts[k]:starts[k + 1] - 1]``."""
    starts = np.empty(n + 1, dtype=np.int64)
    starts[0] = 1
    k = 1
    for i in range(1, len(text)):
        if text[i] == 44:  # ","
            starts[k] = i + 1
            k += 1
    starts[n] = len(text)
    return starts


@njit(cache=True, inline="always")
def _phrase(out: np.ndarray, pos: int, phrases: tuple, k: int) -> int:
    text, offsets = phrases
    return _copy(out, pos, text, offsets[k], offsets[k + 1])


@njit(cache=True, inline="always")
def _copy(out: np.ndarray, pos: int, source: np.ndarray, a: int, b: int) -> int:
    """``source[a:b]`` into ``out`` at ``pos`` (a loop: the pieces are a few bytes each)."""
    for i in range(b - a):
        out[pos + i] = source[a + i]
    return pos + b - a


@njit(cache=True, inline="always")
def _integer(out: np.ndarray, pos: int, value: int) -> int:
    if value < 0:
        out[pos] = 45  # "-"
        pos += 1
        value = -value
    digits = 1
    scale = 10
    while value >= scale and digits < 19:
        digits += 1
        scale *= 10
    v = value
    for i in range(digits - 1, -1, -1):
        out[pos + i] = 48 + v % 10
        v //= 10
    return pos + digits


@njit(cache=True, inline="always")
def _code(out: np.ndarray, pos: int, phrases: tuple, value: int) -> int:
    """A code as an integer, ``null`` where absent (negative)."""
    if value < 0:
        return _phrase(out, pos, phrases, P_NULL)
    return _integer(out, pos, value)


@njit(cache=True, inline="always")
def _number(out: np.ndarray, pos: int, numbers: tuple, c: int) -> int:
    """Number ``c``'s text: orjson's, or Python's where orjson spells it otherwise."""
    _flat, text, starts, other_index, other_text, other_offsets = numbers
    o = other_index[c]
    if o >= 0:
        return _copy(out, pos, other_text, other_offsets[o], other_offsets[o + 1])
    return _copy(out, pos, text, starts[c], starts[c + 1] - 1)


@njit(cache=True)
def _finite_row(
    out: np.ndarray, pos: int, numbers: tuple, phrases: tuple, base: int, width: int
) -> int:
    """``[a, b, ...]`` of the row's values, its NaN padding left out."""
    flat = numbers[0]
    pos = _phrase(out, pos, phrases, P_OPEN)
    first = True
    for c in range(base, base + width):
        if flat[c] != flat[c]:
            continue
        if not first:
            pos = _phrase(out, pos, phrases, P_COMMA)
        first = False
        pos = _number(out, pos, numbers, c)
    return _phrase(out, pos, phrases, P_SHUT)


@njit(cache=True)
def _write(
    columns: tuple, numbers: tuple, bases: np.ndarray, widths: np.ndarray, phrases: tuple,
    out: np.ndarray,
) -> int:  # fmt: skip
    """Lay out the records into ``out``; returns the length written."""
    iteration, strategy, mode, goal_space, exploration, proc_spaces, offsets = columns
    policy_w, outcome_w, goal_w = widths[0], widths[1], widths[2]
    ph = phrases
    pos = 0
    for r in range(iteration.shape[0]):
        pos = _phrase(out, pos, ph, P_ITERATION)
        pos = _integer(out, pos, iteration[r])
        pos = _phrase(out, pos, ph, P_STRATEGY)
        pos = _phrase(out, pos, ph, P_STRATEGIES + strategy[r])
        pos = _phrase(out, pos, ph, P_MODE)
        pos = _code(out, pos, ph, mode[r])
        pos = _phrase(out, pos, ph, P_GOAL_SPACE)
        pos = _code(out, pos, ph, goal_space[r])
        pos = _phrase(out, pos, ph, P_GOAL)
        if goal_space[r] < 0:
            pos = _phrase(out, pos, ph, P_NULL)
        else:
            pos = _finite_row(out, pos, numbers, ph, bases[2] + r * goal_w, goal_w)
        pos = _phrase(out, pos, ph, P_EXPLORATION)
        if exploration[r] < 0:
            pos = _phrase(out, pos, ph, P_NULL)
        else:
            pos = _phrase(out, pos, ph, P_EXPLORATIONS + exploration[r])
        pos = _phrase(out, pos, ph, P_PROCEDURE)
        if proc_spaces[r, 0] < 0:
            pos = _phrase(out, pos, ph, P_NULL)
        else:
            pos = _phrase(out, pos, ph, P_SPACE_A)
            pos = _integer(out, pos, proc_spaces[r, 0])
            pos = _phrase(out, pos, ph, P_SPACE_B)
            pos = _integer(out, pos, proc_spaces[r, 1])
            for j in range(4):  # target_a, target_b, refined_a, refined_b
                pos = _phrase(out, pos, ph, P_TARGET_A + j)
                base = bases[3] + (r * 4 + j) * goal_w
                pos = _finite_row(out, pos, numbers, ph, base, goal_w)
            pos = _phrase(out, pos, ph, P_CLOSE)
        for part in range(2):  # the policy's rows, then the outcomes' rows
            pos = _phrase(out, pos, ph, P_POLICY if part == 0 else P_OUTCOMES)
            width = policy_w if part == 0 else outcome_w
            for k in range(offsets[r], offsets[r + 1]):
                if k > offsets[r]:
                    pos = _phrase(out, pos, ph, P_COMMA)
                pos = _phrase(out, pos, ph, P_OPEN)
                base = bases[part] + k * width
                for j in range(width):
                    if j > 0:
                        pos = _phrase(out, pos, ph, P_COMMA)
                    pos = _number(out, pos, numbers, base + j)
                pos = _phrase(out, pos, ph, P_SHUT)
        pos = _phrase(out, pos, ph, P_END)
    return pos


def warm() -> None:
    """Compile (or load from numba's cache) the layout loop, e.g. at install time, so that a
    server's first export does not wait for the compiler."""
    from worker.protocol import default_layout

    arrays: dict[str, Any] = {
        name: np.full((1, *tail), -1, dtype=dtype)
        for name, (dtype, tail) in default_layout().members().items()
    }
    arrays["iteration"][:] = 1
    arrays["strategy"][:] = 0
    arrays["sizes"][:] = 1
    ndjson_bytes(EpisodeBatch(**arrays))
