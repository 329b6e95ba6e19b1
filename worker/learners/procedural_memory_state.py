"""A ``ProceduralMemory``'s state: its procedures and, per space, the credited ids and the two
indexes over their outcomes (``worker.learners.nn.index_state``): plain arrays and numbers."""

from __future__ import annotations

from typing import Any

import numpy as np

from worker.learners.nn.index_state import index_state, restore_index
from worker.learners.procedural_memory import ProceduralMemory


def procedural_memory_state(memory: ProceduralMemory) -> dict[str, Any]:
    out: dict[str, Any] = {
        # int64, the state's format, whatever the memory keeps them as.
        "tuples": memory._tuples.state().astype(np.int64),
        "subtasks": memory._subtasks.state(),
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


def restore_procedural_memory(memory: ProceduralMemory, state: dict[str, Any]) -> None:
    """Make a fresh ``memory`` (same spaces, gamma, arity, targets kept) ``state``'s."""
    stores = state["stores"]
    if len(stores) != len(memory._stores):
        raise ValueError(f"procedure state: {len(stores)} spaces for {len(memory._stores)}")
    if (memory._targets is None) != ("targets" not in state):
        raise ValueError("procedure state: drafted subtasks kept by one memory, not the other")
    memory._tuples.restore(_int16(np.asarray(state["tuples"]), "tuples"))
    memory._subtasks.restore(state["subtasks"])
    memory._sizes.restore(_int16(np.asarray(state["sizes"]), "sizes"))
    if memory._targets is not None:
        memory._targets.restore(state["targets"])
    memory._weights = np.array(state["weights"], dtype=float)
    for store, s in zip(memory._stores, stores, strict=True):
        store.ids.restore(s["ids"])
        restore_index(store.by_size, s["by_size"])  # first: by_tuple shares its points
        restore_index(store.by_tuple, s["by_tuple"])
