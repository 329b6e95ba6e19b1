"""An ``InterestModel``'s state and its ``RegionTree``s': the trees' point and node arrays as
filled (the compiled kernels' own layout, so a restored tree is the same arrays), the slots'
leaves and spaces and the interest table: plain arrays and numbers."""

from __future__ import annotations

from typing import Any

import numpy as np

from worker.learners.interest_model import InterestModel
from worker.learners.interest_tree import FLOORED, POINT_SERIES, PREV, SERIES_PREV, RegionTree


def _stored_meta(meta: np.ndarray) -> np.ndarray:
    """A tree's ``(n, 3)`` point meta as the state stores it, ``(n, 4)``: strategy, kind, the
    previous point of the leaf and of the leaf and series (the series, ``2 * strategy + kind``,
    split in two: the state's format, which checkpoints of earlier runs hold)."""
    out = np.empty((meta.shape[0], 4), np.int32)
    out[:, 0] = meta[:, POINT_SERIES] >> 1
    out[:, 1] = meta[:, POINT_SERIES] & 1
    out[:, 2] = meta[:, PREV]
    out[:, 3] = meta[:, SERIES_PREV]
    return out


def _tree_meta(stored: np.ndarray) -> np.ndarray:
    """``_stored_meta``'s inverse: the ``(n, 3)`` meta a tree keeps."""
    if stored.ndim != 2 or stored.shape[1] != 4 or stored.dtype != np.int32:
        raise ValueError(f"interest tree state: meta is {stored.dtype}{list(stored.shape)}")
    out = np.empty((stored.shape[0], 3), np.int32)
    out[:, POINT_SERIES] = 2 * stored[:, 0] + stored[:, 1]
    out[:, PREV] = stored[:, 2]
    out[:, SERIES_PREV] = stored[:, 3]
    return out


def tree_state(tree: RegionTree) -> dict[str, Any]:
    points, nodes = tree._points, tree._nodes
    lo, hi, table, cuts, floor, floor_n = (a[: nodes.n].copy() for a in nodes.arrays)
    # A floor is kept only once a leaf's cut was refused; other rows are spare (never read):
    # zeros, so that the same run gives the same state bytes.
    floored = table[:, FLOORED] != 0
    floor[~floored] = 0.0
    floor_n[~floored] = 0
    coords, values = (a[: points.n].copy() for a in points.arrays[:2])
    return {
        "coords": coords,
        "values": values,
        "meta": _stored_meta(points.arrays[2][: points.n]),
        "lo": lo,
        "hi": hi,
        "nodes": table,
        "cuts": cuts,
        "floor": floor,
        "floor_n": floor_n,
    }


def restore_tree(tree: RegionTree, state: dict[str, Any]) -> None:
    """Make a fresh ``tree`` (same dimension, strategies, settings) ``state``'s."""
    for rows, names in (
        (tree._points, ("coords", "values", "meta")),
        (tree._nodes, ("lo", "hi", "nodes", "cuts", "floor", "floor_n")),
    ):
        arrays = [
            _tree_meta(np.asarray(state[name])) if name == "meta" else np.asarray(state[name])
            for name in names
        ]
        n = arrays[0].shape[0]
        for name, a, old in zip(names, arrays, rows.arrays, strict=True):
            if a.shape[0] != n or a.shape[1:] != old.shape[1:] or a.dtype != old.dtype:
                raise ValueError(f"interest tree state: {name} is {a.dtype}{list(a.shape)}")
        cap = max(n, rows.cap)
        grown = []
        for a, old in zip(arrays, rows.arrays, strict=True):
            g = np.empty((cap, *old.shape[1:]), dtype=old.dtype)
            g[:n] = a
            grown.append(g)
        rows.arrays = grown
        rows.cap = cap
        rows.n = n
    tree.bind()


def interest_model_state(model: InterestModel) -> dict[str, Any]:
    n = model.n_leaves
    return {
        "slot_node": np.array(model._slot_node, dtype=np.int64),
        "slot_space": np.array(model._slot_space, dtype=np.int64),
        "table": model._table[:n].copy(),
        "table_rows": int(model._table.shape[0]),
        "trees": [tree_state(t) for t in model.trees],
    }


def restore_interest_model(model: InterestModel, state: dict[str, Any]) -> None:
    """Make a fresh ``model`` (same spaces, strategies, costs, settings) ``state``'s."""
    trees = state["trees"]
    if len(trees) != len(model.trees):
        raise ValueError(f"interest state: {len(trees)} trees for {len(model.trees)} spaces")
    for tree, s in zip(model.trees, trees, strict=True):
        restore_tree(tree, s)
    table = np.asarray(state["table"], dtype=float)
    rows = int(state["table_rows"])
    if table.ndim != 2 or table.shape[1] != model._table.shape[1] or rows < table.shape[0]:
        raise ValueError(f"interest state: a table of {list(table.shape)} in {rows} rows")
    full = np.zeros((rows, table.shape[1]))  # rows past the leaves are zero (``_new_slot``)
    full[: table.shape[0]] = table
    model._set_table(full)
    model._slot_node = [int(v) for v in state["slot_node"].tolist()]
    model._slot_space = [int(v) for v in state["slot_space"].tolist()]
    if not len(model._slot_node) == len(model._slot_space) == table.shape[0]:
        raise ValueError("interest state: slots and table rows differ in number")
