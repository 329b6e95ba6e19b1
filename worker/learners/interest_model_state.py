"""An ``InterestModel``'s state and its ``RegionTree``s': the trees' point and node arrays as
filled (the compiled kernels' own layout, so a restored tree is the same arrays), the slots'
leaves and spaces and the interest table: plain arrays and numbers."""

from __future__ import annotations

from array import array
from typing import Any

import numpy as np

from worker.learners.interest_model import InterestModel
from worker.learners.interest_tree import (
    COUNT,
    DIM,
    FLOORED,
    LEFT,
    RIGHT,
    SERIES,
    SLOT,
    RegionTree,
    leaf_prev,
)


def _stored_meta(tree: RegionTree) -> np.ndarray:
    """A tree's point links as the state stores them, ``(n, 4)`` int32: strategy, kind, the
    previous point of the leaf and of the leaf and series (the state's format, which
    checkpoints of earlier runs hold). The tree keeps the series as one int8 and only the last
    link; the leaf's link is derived (``leaf_prev``)."""
    n = tree.n_points
    series = tree.point_series[:n]
    out = np.empty((n, 4), np.int32)
    out[:, 0] = series >> 1
    out[:, 1] = series & 1
    out[:, 2] = leaf_prev(tree.nodes, tree._nodes.n, tree.prev, n)
    out[:, 3] = tree.prev[:n]
    return out


def _tree_links(stored: np.ndarray, n_strategies: int) -> tuple[np.ndarray, np.ndarray]:
    """``_stored_meta``'s inverse, the tree's ``point_series`` and ``prev`` (the leaf's link,
    derived, is checked against the stored one once the nodes are restored). A series out of
    the tree's, or a series link to a point of another series, is refused: the kernels index a
    node's columns by series and walk the links unchecked."""
    if stored.ndim != 2 or stored.shape[1] != 4 or stored.dtype != np.int32:
        raise ValueError(f"interest tree state: meta is {stored.dtype}{list(stored.shape)}")
    strategy, kind, links = stored[:, 0], stored[:, 1], stored[:, 2:]
    if stored.shape[0] and (
        strategy.min() < 0 or strategy.max() >= n_strategies or kind.min() < 0 or kind.max() > 1
    ):
        raise ValueError("interest tree state: meta holds a strategy or kind out of range")
    # A link goes to an earlier point or none: the lists the kernels walk end, in bounds.
    if ((links < -1) | (links >= np.arange(stored.shape[0])[:, None])).any():
        raise ValueError("interest tree state: meta links a point to no earlier point")
    series = 2 * strategy + kind
    prev = stored[:, 3]
    linked = prev >= 0
    if (series[prev[linked]] != series[linked]).any():
        raise ValueError("interest tree state: a series link to a point of another series")
    return series.astype(np.int8), prev.copy()


_NODE_ARRAYS = ("lo", "hi", "nodes", "cuts")  # ``RegionTree._nodes``' order
# The state's node table is the tree's with a column more, the newest point of the node (its
# series' newest, -1 for an inner node), at ``_HEAD``; its floor column is 0 or 1, and its floors
# are rows of every node (zeros where none is kept), where the tree keeps a row per floored leaf.
_HEAD = 3
STATE_SERIES = SERIES + 1  # where the series' newest points begin in the state's node table


def _stored_nodes(tree: RegionTree) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The node table, floors and floors' counts in the state's format (int64)."""
    m = tree._nodes.n
    table = tree.nodes[:m]
    out = np.empty((m, table.shape[1] + 1), np.int64)
    out[:, :_HEAD] = table[:, :_HEAD]
    out[:, _HEAD + 1 :] = table[:, _HEAD:]
    out[:, _HEAD] = table[:, SERIES:].max(axis=1)  # -1 where every series is empty
    row = table[:, FLOORED].astype(np.int64) - 1
    floored = row >= 0
    out[:, FLOORED + 1] = floored
    floor = np.zeros((m, tree.dim))
    floor_n = np.zeros((m, tree.dim), np.int64)
    floor[floored] = tree._floors.arrays[0][row[floored]]
    floor_n[floored] = tree._floors.arrays[1][row[floored]]
    return out, floor, floor_n


def _tree_nodes(
    stored: np.ndarray, floor: np.ndarray, floor_n: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``_stored_nodes``' inverse: the tree's node table (int32), its floors and counts."""
    stored = _int32(stored, "nodes")
    if stored.ndim != 2 or stored.shape[1] <= SERIES + 1:
        raise ValueError(f"interest tree state: nodes is {stored.dtype}{list(stored.shape)}")
    m = stored.shape[0]
    if floor.shape != (m, *floor.shape[1:]) or floor_n.shape != floor.shape:
        raise ValueError(f"interest tree state: floors {list(floor.shape)} for {m} nodes")
    table = np.delete(stored, _HEAD, axis=1)
    if m and not np.array_equal(stored[:, _HEAD], table[:, SERIES:].max(axis=1)):
        raise ValueError("interest tree state: a node's newest point is not its series' newest")
    floored = table[:, FLOORED] != 0
    if ((table[:, FLOORED] != 0) & (table[:, FLOORED] != 1)).any():
        raise ValueError("interest tree state: a node's floor mark is not 0 or 1")
    table[:, FLOORED] = np.where(floored, np.cumsum(floored), 0)  # floor row + 1
    return table, floor[floored], _int32(np.asarray(floor_n)[floored], "floor_n")


def tree_state(tree: RegionTree) -> dict[str, Any]:
    """A tree's arrays as filled. The coordinates are the tree's own rows (``own``) and each
    point's source row (``rows``, -1 for a point of its own), not every point's: the rows are
    the source's (the episodic memory's, restored first). The node table and the floors'
    counts are stored as int64, the state's format (the tree keeps them as int32)."""
    points, nodes = tree._points, tree._nodes
    lo, hi, cuts = (nodes.arrays[i][: nodes.n].copy() for i in (0, 1, 3))
    table, floor, floor_n = _stored_nodes(tree)
    refs = tree.refs[: points.n]
    return {
        "own": tree.own[: tree.n_own].copy(),
        "rows": np.where(refs >= 0, refs, -1).astype(np.int32),
        "values": tree.values[: points.n].copy(),
        "meta": _stored_meta(tree),
        "lo": lo,
        "hi": hi,
        "nodes": table,
        "cuts": cuts,
        "floor": floor,
        "floor_n": floor_n,
    }


def _int32(a: np.ndarray, name: str) -> np.ndarray:
    """A stored int64 array as the tree's int32 (the state's format is int64)."""
    if a.dtype != np.int64:
        raise ValueError(f"interest tree state: {name} is {a.dtype}{list(a.shape)}")
    if a.size and (a.min() < np.iinfo(np.int32).min or a.max() > np.iinfo(np.int32).max):
        raise ValueError(f"interest tree state: {name} holds a value past int32")
    return a.astype(np.int32)


def _check_nodes(table: np.ndarray, point_series: np.ndarray, n: int, dim: int) -> None:
    """Refuse a node table the kernels would walk out of bounds: children after their node
    (both or neither), a cut dimension of the space's, counts of the points held, and each
    series' newest point a point of that series."""
    m = table.shape[0]
    if not m:
        raise ValueError("interest tree state: no root node")
    left, right, cut_dim, count = (table[:, c] for c in (LEFT, RIGHT, DIM, COUNT))
    rows = np.arange(m)
    leaf = left < 0
    inner_ok = (left > rows) & (left < m) & (right > rows) & (right < m) & (cut_dim >= 0)
    if not (np.where(leaf, right < 0, inner_ok & (cut_dim < dim))).all():
        raise ValueError("interest tree state: a node's children or cut dimension out of range")
    if count.min() < 0 or count.max() > n:
        raise ValueError("interest tree state: a node counts points the state does not hold")
    heads = table[:, SERIES:]
    if heads.min() < -1 or heads.max() >= n:
        raise ValueError("interest tree state: nodes list a point the state does not hold")
    listed = heads >= 0
    of = np.broadcast_to(np.arange(heads.shape[1]), heads.shape)
    if (point_series[heads[listed]] != of[listed]).any():
        raise ValueError("interest tree state: a series' newest point is of another series")


def restore_tree(tree: RegionTree, state: dict[str, Any]) -> None:
    """Make a fresh ``tree`` (same dimension, strategies, settings, and its source, restored
    first) ``state``'s. A state without ``rows`` (one written before the trees kept source
    rows) holds every point's coordinates, ``coords``: its points are restored as own rows."""
    stored = np.asarray(state["meta"])
    point_series, prev = _tree_links(stored, tree.n_strategies)
    n = stored.shape[0]
    if "rows" in state:
        rows, own = np.asarray(state["rows"]), np.asarray(state["own"])
    else:
        rows, own = np.full(n, -1, np.int32), np.asarray(state["coords"])
    if rows.shape != (n,) or rows.dtype != np.int32:
        raise ValueError(f"interest tree state: rows is {rows.dtype}{list(rows.shape)}")
    source_rows = tree.source_rows
    if n and (rows.min() < -1 or rows.max() >= source_rows):
        raise ValueError(f"interest tree state: rows name a source row past its {source_rows}")
    mine = rows < 0
    if own.ndim != 2 or own.shape[0] != int(mine.sum()):
        raise ValueError(
            f"interest tree state: {list(own.shape)} own rows for {int(mine.sum())} points"
        )
    points = {
        "values": np.asarray(state["values"]),
        "point_series": point_series,
        "prev": prev,
        "refs": np.where(mine, -np.cumsum(mine, dtype=np.int64), rows).astype(
            np.int32
        ),  # own r: -1 - r
    }
    nodes = {name: np.asarray(state[name]) for name in _NODE_ARRAYS}
    table, floor, floor_n = _tree_nodes(
        nodes["nodes"], np.asarray(state["floor"]), np.asarray(state["floor_n"])
    )
    nodes["nodes"] = table
    floors = {"floor": floor, "floor_n": floor_n}
    for rows_, arrays in (
        (tree._points, points),
        (tree._own, {"own": own}),
        (tree._nodes, nodes),
        (tree._floors, floors),
    ):
        m = next(iter(arrays.values())).shape[0]
        for (name, a), old in zip(arrays.items(), rows_.arrays, strict=True):
            if a.shape[0] != m or a.shape[1:] != old.shape[1:] or a.dtype != old.dtype:
                raise ValueError(f"interest tree state: {name} is {a.dtype}{list(a.shape)}")
        cap = max(m, rows_.cap)
        grown = []
        for a, old in zip(arrays.values(), rows_.arrays, strict=True):
            g = np.empty((cap, *old.shape[1:]), dtype=old.dtype)
            g[:m] = a
            grown.append(g)
        rows_.arrays = grown
        rows_.cap = cap
        rows_.n = m
    _check_nodes(nodes["nodes"], point_series, n, tree.dim)
    tree.bind()
    if not np.array_equal(
        leaf_prev(tree.nodes, tree._nodes.n, tree.prev, tree.n_points), stored[:, 2]
    ):
        raise ValueError("interest tree state: the leaves' links disagree with their series'")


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
    slot_node = np.asarray(state["slot_node"], dtype=np.int64)
    slot_space = np.asarray(state["slot_space"], dtype=np.int64)
    if slot_node.shape != slot_space.shape or slot_node.ndim != 1:
        raise ValueError("interest state: slots' nodes and spaces differ in shape")
    if slot_space.size and (slot_space.min() < 0 or slot_space.max() >= len(model.trees)):
        raise ValueError("interest state: a slot in a space the model does not have")
    n_nodes = np.array([t._nodes.n for t in model.trees], dtype=np.int64)
    if slot_node.size and ((slot_node < 0) | (slot_node >= n_nodes[slot_space])).any():
        raise ValueError("interest state: a slot of a node its tree does not have")
    model._slot_node = array("i", slot_node.tolist())
    model._slot_space = array("i", slot_space.tolist())
    # Each leaf's slot is the one naming it: an insert writes its leaf's slot row unchecked.
    for space, tree in enumerate(model.trees):
        slots = tree.nodes[: tree._nodes.n, SLOT]
        has = np.flatnonzero(slots >= 0)
        if (slots < -1).any() or (slots[has] >= slot_node.shape[0]).any():
            raise ValueError("interest state: a node's slot out of the table")
        mine = slots[has]
        if (slot_node[mine] != has).any() or (slot_space[mine] != space).any():
            raise ValueError("interest state: a node's slot names another node")
    if not len(model._slot_node) == len(model._slot_space) == table.shape[0]:
        raise ValueError("interest state: slots and table rows differ in number")
