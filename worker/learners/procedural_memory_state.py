"""A ``ProceduralMemory``'s state: its procedures and, per space, the credited ids and the two
indexes over their outcomes (``worker.learners.nn.index_state``): plain arrays and numbers."""

from __future__ import annotations

from typing import Any

import numpy as np

from worker.learners.buffers import RowBuffer
from worker.learners.nn.index_state import index_state, restore_index
from worker.learners.procedural_memory import ProceduralMemory


def procedural_memory_state(memory: ProceduralMemory) -> dict[str, Any]:
    out: dict[str, Any] = {
        # int64, the state's format, whatever the memory keeps them as.
        "tuples": memory._tuples.state().astype(np.int64),
        # Each tuple's subtasks, the tuples in the order they first came (``_subtask_rows`` is
        # derived: a procedure's row is its rank among its tuple's).
        "subtasks_by_tuple": [buffer.state() for buffer in memory._subtasks.values()],
        "sizes": memory._sizes.state().astype(np.int64),
        "weights": memory._weights.copy(),
        "stores": [
            {
                "ids": store.ids.state(),
                "by_size": index_state(store.by_size),
                "by_tuple": index_state(store.by_tuple),
            }
            for store in memory._stores
        ],
    }
    if memory._targets is not None:
        out["targets"] = memory._targets.state()
    return out


def _int16(a: np.ndarray, name: str) -> np.ndarray:
    """A stored int64 array as the memory's int16."""
    if a.dtype != np.int64:
        raise ValueError(f"procedure state: {name} is {a.dtype}{list(a.shape)}")
    if a.size and (a.min() < 0 or a.max() > np.iinfo(np.int16).max):
        raise ValueError(f"procedure state: {name} holds a value out of 0..32767")
    return a.astype(np.int16)


def _restore_subtasks(memory: ProceduralMemory, state: dict[str, Any]) -> None:
    """The per-tuple subtask buffers (the tuples restored first): the state's, or, from a state
    of one padded row per procedure (``"subtasks"``, the earlier format), those rows' values."""
    t = memory._tuples.view.astype(np.int64)
    n = t.shape[0]
    codes = np.zeros(n, np.int64)
    for j in range(memory.arity):
        codes = codes * memory.n_spaces + t[:, j]
    _, first = np.unique(codes, return_index=True)
    first.sort()  # each tuple's first procedure, the tuples in the order they first came
    order = [tuple(t[f].tolist()) for f in first]
    # A procedure's row: its rank among its tuple's (a stable sort groups them in order).
    by_code = np.argsort(codes, kind="stable")
    sorted_codes = codes[by_code]
    heads = np.flatnonzero(np.r_[True, sorted_codes[1:] != sorted_codes[:-1]])
    rows = np.empty(n, np.int32)
    rows[by_code] = np.arange(n) - np.repeat(heads, np.diff(np.r_[heads, n]))
    if "subtasks" in state:
        padded = np.asarray(state["subtasks"])
        if padded.shape != (n, memory.arity, memory.width):
            raise ValueError(f"procedure state: subtasks {list(padded.shape)}")
        flat = padded.reshape(n, -1)
        buffers = [
            flat[codes == codes[f]][:, memory.layout(key).columns]
            for f, key in zip(first, order, strict=True)
        ]
    else:
        buffers = [np.asarray(b) for b in state["subtasks_by_tuple"]]
    if len(buffers) != len(order):
        raise ValueError(f"procedure state: {len(buffers)} subtask tables for {len(order)} tuples")
    memory._subtasks = {}
    for f, key, values in zip(first, order, buffers, strict=True):
        width = int(memory.layout(key).lo.shape[0])
        count = int((codes == codes[f]).sum())
        if values.shape != (count, width) or values.dtype != np.float64:
            raise ValueError(
                f"procedure state: subtasks of {key} are {values.dtype}{list(values.shape)}"
            )
        buffer = memory._subtasks[key] = RowBuffer((width,))
        buffer.restore(values)
    memory._subtask_rows.restore(rows)


def restore_procedural_memory(memory: ProceduralMemory, state: dict[str, Any]) -> None:
    """Make a fresh ``memory`` (same spaces, gamma, arity, targets kept) ``state``'s."""
    stores = state["stores"]
    if len(stores) != len(memory._stores):
        raise ValueError(f"procedure state: {len(stores)} spaces for {len(memory._stores)}")
    if (memory._targets is None) != ("targets" not in state):
        raise ValueError("procedure state: drafted subtasks kept by one memory, not the other")
    tuples = _int16(np.asarray(state["tuples"]), "tuples")
    if tuples.size and tuples.max() >= memory.n_spaces:
        raise ValueError(f"procedure state: a tuple names a space past the {memory.n_spaces}")
    memory._tuples.restore(tuples)
    _restore_subtasks(memory, state)
    memory._sizes.restore(_int16(np.asarray(state["sizes"]), "sizes"))
    if memory._targets is not None:
        memory._targets.restore(state["targets"])
    memory._weights = np.array(state["weights"], dtype=float)
    for store, s in zip(memory._stores, stores, strict=True):
        store.ids.restore(s["ids"])
        restore_index(store.by_size, s["by_size"])  # first: by_tuple shares its points
        restore_index(store.by_tuple, s["by_tuple"])
