"""An ``EpisodicMemory``'s state: its primitives and policies, each space's entries with their
index (``worker.learners.nn.index_state``), and the joint index's schedule its ``distances``
replay (``worker.learners.memory``'s docstring): plain arrays and numbers."""

from __future__ import annotations

from typing import Any

import numpy as np

from worker.learners.entry_starts import last_end
from worker.learners.memory import EpisodicMemory
from worker.learners.nn.index_state import index_state, restore_index


def memory_state(memory: EpisodicMemory) -> dict[str, Any]:
    if memory._chained is not None:  # between produce and perceive: a plan is in flight
        raise ValueError("memory state: taken between an iteration's plan and its execution")
    stores = []
    for i, store in enumerate(memory._stores):
        s: dict[str, Any] = {
            **store.starts.state(),  # the runs of starts (a state before them held "starts")
            "index": index_state(store.index),
            "min_size": memory.min_size(i),
        }
        if store.origins is not None:
            s["origins"] = store.origins.state()
        stores.append(s)
    return {
        "primitives": memory._primitives.state(),
        "prim_ids": memory._prim_ids.state(),
        "n_entries": int(memory._n_entries),
        "weights": memory._weights.copy(),
        "joint_n": int(memory._joint_n),
        "joint_sync_at": int(memory._joint_sync_at),
        "joint_indexed": np.array(memory._joint_indexed, dtype=np.int64),
        "stores": stores,
    }


def restore_memory(memory: EpisodicMemory, state: dict[str, Any]) -> None:
    """Make a fresh ``memory`` (same spaces, gamma, primitive size, origins) ``state``'s."""
    stores = state["stores"]
    if len(stores) != len(memory._stores):
        raise ValueError(f"memory state: {len(stores)} spaces for {len(memory._stores)}")
    memory._primitives.restore(state["primitives"])
    memory._prim_ids.restore(state["prim_ids"])
    memory._chained = None
    memory._n_entries = int(state["n_entries"])
    memory._weights = np.array(state["weights"], dtype=float)
    memory._joint_n = int(state["joint_n"])
    memory._joint_sync_at = int(state["joint_sync_at"])
    memory._joint_indexed = [int(v) for v in state["joint_indexed"].tolist()]
    for i, (store, s) in enumerate(zip(memory._stores, stores, strict=True)):
        restore_index(store.index, s["index"])  # the entries' outcomes and sizes
        store.starts.restore(s, len(store))
        memory._min_sizes[i] = int(s["min_size"])
        if (store.origins is None) != ("origins" not in s):
            raise ValueError("memory state: origins kept by one memory and not the other")
        if store.origins is not None:
            store.origins.restore(s["origins"])
    memory._room = 0  # the next add binds the restored buffers afresh (EpisodicMemory._make_room)
    # The reads gather primitives through these unchecked (compiled): every policy within the
    # primitive ids, every id a primitive.
    ids = memory._prim_ids.view
    if ids.size and (ids.min() < 0 or ids.max() >= len(memory._primitives)):
        raise ValueError("memory state: a policy's primitive id past the primitives")
    for store in memory._stores:
        st = store.starts
        n = len(store)
        if (
            n
            and last_end(n, st.runs.data, st.bits.data, st.ranks.data, store.sizes.data) > ids.size
        ):
            raise ValueError("memory state: an entry's policy past the primitive ids")
