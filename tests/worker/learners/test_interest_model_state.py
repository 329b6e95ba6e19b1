"""An interest model's state: the trees' point meta stored in the format the state has always
had, ``(n, 4)`` int32 (strategy, kind, the previous point of the leaf, the previous point of the
leaf and series), whatever the trees keep; and a restored model is the one it was taken of
(hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.learners.buffers import RowBuffer
from worker.learners.config import LearnerConfig
from worker.learners.interest_model import InterestModel
from worker.learners.interest_model_state import (
    STATE_SERIES,
    interest_model_state,
    restore_interest_model,
)
from worker.learners.interest_tree import GOAL, OUTCOME
from worker.world.spaces import SPACES

coordinate = st.one_of(st.sampled_from([0.0, 0.5, 1.0]), st.floats(0, 1))
point = st.tuples(
    st.integers(0, len(SPACES) - 1),
    st.lists(coordinate, min_size=4, max_size=4),
    st.floats(-1, 1),
    st.integers(0, 1),
    st.sampled_from((GOAL, OUTCOME)),
)


def _model(progress: str) -> InterestModel:
    config = LearnerConfig(progress=progress, interest_window=3, split_threshold=6)
    return InterestModel(SPACES, ("policy", "procedure"), (1.0, 2.0), config)


def _add(model: InterestModel, points: list) -> None:
    for space, xyz, v, s, kind in points:
        model.add(space, np.array(xyz[: SPACES[space].dim]), v, s, kind)


@settings(max_examples=60, deadline=None)
@given(
    progress=st.sampled_from(["memory", "sgim-acts"]),
    points=st.lists(point, max_size=120),
    more=st.lists(point, max_size=40),
)
def test_the_stored_meta_is_the_points_and_their_links(progress, points, more):
    model = _model(progress)
    _add(model, points)
    state = interest_model_state(model)
    for space, (tree, stored) in enumerate(zip(model.trees, state["trees"], strict=True)):
        mine = [p for p in points if p[0] == space]  # this tree's points, in arrival order
        meta = stored["meta"]
        assert meta.dtype == np.int32 and meta.shape == (len(mine), 4)
        assert meta[:, 0].tolist() == [p[3] for p in mine]  # strategy
        assert meta[:, 1].tolist() == [p[4] for p in mine]  # kind
        for leaf in tree.leaves():
            ids = leaf.ids.tolist()
            assert meta[ids, 2].tolist() == [-1, *ids][: len(ids)]  # the leaf's previous point
            for series in {(p[3], p[4]) for p in mine}:
                of = [k for k in ids if (meta[k, 0], meta[k, 1]) == series]
                assert meta[of, 3].tolist() == [-1, *of][: len(of)]  # ... of the same series
    restored = _model(progress)
    restore_interest_model(restored, state)
    _add(model, more)
    _add(restored, more)
    a, b = interest_model_state(model), interest_model_state(restored)
    assert a["table"].tobytes() == b["table"].tobytes()
    for ta, tb in zip(a["trees"], b["trees"], strict=True):
        for name in ta:
            assert ta[name].dtype == tb[name].dtype and ta[name].tobytes() == tb[name].tobytes()


def _filled(progress: str) -> tuple[InterestModel, dict]:
    model = _model(progress)
    rng = np.random.default_rng(7)
    for i in range(200):
        kind = GOAL if i % 3 else OUTCOME
        model.add(0, rng.random(SPACES[0].dim), float(rng.random()), i % 2, kind)
    return model, interest_model_state(model)


@pytest.mark.parametrize("progress", ["memory", "sgim-acts"])
@pytest.mark.parametrize(
    "corrupt",
    [
        "a series link to the point itself",
        "a leaf link to a later point",
        "a leaf link that its series disagree with",
        "a node listing a point past the last",
        "a strategy past the tree's",
        "a node's newest point not its series' newest",
        "a floor mark neither 0 nor 1",
        "a series link to a point of another series",
        "a series' newest point of another series",
        "a child before its node",
        "a count past the points",
    ],
)
def test_a_state_whose_links_do_not_hold_is_refused(progress, corrupt):
    """The tree derives a leaf's links from its series' lists; a state whose stored links are not
    those, or would send a walk out of the points, is refused before any kernel walks it."""
    _, state = _filled(progress)
    tree = dict(state["trees"][0])
    meta, nodes = tree["meta"].copy(), tree["nodes"].copy()
    n = meta.shape[0]
    assert n > 100 and (meta[:, 2] >= 0).sum() > 10
    k = int(np.flatnonzero(meta[:, 2] >= 0)[5])
    if corrupt == "a series link to the point itself":
        meta[k, 3] = k
    elif corrupt == "a leaf link to a later point":
        meta[k, 2] = k
    elif corrupt == "a leaf link that its series disagree with":
        meta[k, 2] = -1
    elif corrupt == "a node listing a point past the last":
        nodes[0, STATE_SERIES] = n
    elif corrupt == "a strategy past the tree's":
        meta[k, 0] = 2  # the model has two strategies: a series column past the node's row
    elif corrupt == "a series link to a point of another series":
        linked = np.flatnonzero(meta[:, 3] >= 0)
        j = next(int(i) for i in linked if meta[i, 3] > 0)
        other = next(q for q in range(j) if (meta[q, 0], meta[q, 1]) != (meta[j, 0], meta[j, 1]))
        meta[j, 3] = other
    elif corrupt == "a series' newest point of another series":
        leaf = int(np.flatnonzero(nodes[:, STATE_SERIES] >= 0)[0])
        nodes[leaf, STATE_SERIES] = nodes[leaf, STATE_SERIES + 1 :].max()
    elif corrupt == "a child before its node":
        inner = int(np.flatnonzero(nodes[:, 0] >= 0)[-1])
        nodes[inner, 0] = inner
    elif corrupt == "a count past the points":
        nodes[-1, STATE_SERIES - 3] = n + 1  # the state's count column
    elif corrupt == "a node's newest point not its series' newest":
        leaf = int(np.flatnonzero(nodes[:, STATE_SERIES:].max(axis=1) > 0)[0])
        nodes[leaf, STATE_SERIES - 4] -= 1  # the state's column of the node's newest point
    else:
        nodes[0, STATE_SERIES - 1] = 2  # the state's floor column
    tree["meta"], tree["nodes"] = meta, nodes
    state = {**state, "trees": [tree, *state["trees"][1:]]}
    with pytest.raises(ValueError, match="interest tree state"):
        restore_interest_model(_model(progress), state)


def _with_rows(progress: str, seed: int = 3) -> tuple[InterestModel, list[RowBuffer], dict]:
    """A model whose outcome points are rows of its sources (one buffer per space, as an
    episodic memory's outcome rows are), and its state."""
    rng = np.random.default_rng(seed)
    sources = [RowBuffer((s.dim,)) for s in SPACES]
    model = _model(progress)
    model.attach(sources)
    for i in range(300):
        g, space = i % len(SPACES), (3 * i) % len(SPACES)
        raw = SPACES[space].lo_array + rng.random(SPACES[space].dim) * 2.0
        sources[space].extend(raw[None])
        row = len(sources[space]) - 1
        model.add_episode(g, rng.random(SPACES[g].dim), 0.5, i % 2, [(space, raw)], [0.1], [row])
    return model, sources, interest_model_state(model)


def _copies(sources: list[RowBuffer]) -> list[RowBuffer]:
    out = []
    for s in sources:
        c = RowBuffer(s.view.shape[1:])
        c.extend(s.view.copy())
        out.append(c)
    return out


@pytest.mark.parametrize("progress", ["memory", "sgim-acts"])
@pytest.mark.parametrize("with_rows", [True, False])
def test_a_state_of_source_rows_restores_the_same_model(progress, with_rows):
    """The state names each outcome point's source row and keeps the goals' coordinates;
    restored over the same rows (or, as a state of the earlier format, with every point's
    coordinates and no rows: as own coordinates) the model goes on as the original, bit for
    bit."""
    model, sources, state = _with_rows(progress)
    tree_states = state["trees"]
    assert sum(int((t["rows"] >= 0).sum()) for t in tree_states) == 300
    assert sum(t["own"].shape[0] for t in tree_states) == 300
    if not with_rows:
        earlier = []
        for tree, t in zip(model.trees, tree_states, strict=True):
            t = {k: v for k, v in t.items() if k not in ("rows", "own")}
            earlier.append({**t, "coords": tree.coords})
        state = {**state, "trees": earlier}
    restored = _model(progress)
    restored.attach(_copies(sources))
    restore_interest_model(restored, state)
    held = [t.n_own for t in restored.trees]
    assert sum(held) == (300 if with_rows else 600)
    for m in (model, restored):
        m.add(0, np.full(SPACES[0].dim, 0.25), 1.0, 0, GOAL)
        for leaf in m.trees[0].leaf_nodes():
            m.trees[0].best_index(leaf, 0)
    a, b = interest_model_state(model), interest_model_state(restored)
    for ta, tb, x, y in zip(a["trees"], b["trees"], model.trees, restored.trees, strict=True):
        assert x.coords.tobytes() == y.coords.tobytes()
        for name in ("values", "meta", "nodes", "cuts", "lo", "hi"):
            assert ta[name].tobytes() == tb[name].tobytes()


@pytest.mark.parametrize(
    "corrupt", ["a row past the source's", "a point of its own without its row", "nodes as int32"]
)
def test_a_state_whose_rows_do_not_hold_is_refused(corrupt):
    _, sources, state = _with_rows("sgim-acts")
    space = next(i for i, t in enumerate(state["trees"]) if (t["rows"] >= 0).any())
    tree = dict(state["trees"][space])
    rows = tree["rows"].copy()
    k = int(np.flatnonzero(rows >= 0)[3])
    if corrupt == "a row past the source's":
        rows[k] = len(sources[space])
    elif corrupt == "a point of its own without its row":
        rows[k] = -1
    else:
        tree["nodes"] = tree["nodes"].astype(np.int32)
    tree["rows"] = rows
    trees = list(state["trees"])
    trees[space] = tree
    restored = _model("sgim-acts")
    restored.attach(_copies(sources))
    with pytest.raises(ValueError, match="interest tree state"):
        restore_interest_model(restored, {**state, "trees": trees})


@pytest.mark.parametrize("corrupt", ["slot_node", "slot_space"])
def test_a_slot_of_a_node_or_space_the_model_lacks_is_refused(corrupt):
    _, state = _filled("memory")
    bad = state[corrupt].copy()
    bad[-1] = 2**40  # past any tree's nodes, any space, and a machine int's range
    with pytest.raises(ValueError, match="interest state: a slot"):
        restore_interest_model(_model("memory"), {**state, corrupt: bad})


def test_a_leaf_whose_slot_names_another_node_is_refused():
    """An insert writes its leaf's interest to the leaf's slot row unchecked: a slot column that
    is not the slot naming that leaf, or past the table, is refused."""
    _, state = _filled("sgim-acts")
    for bad in (lambda s: s + 1 if s >= 0 else s, lambda s: 10**6 if s >= 0 else s):
        tree = dict(state["trees"][0])
        nodes = tree["nodes"].copy()
        leaf = int(np.flatnonzero(nodes[:, STATE_SERIES - 2] >= 0)[0])  # the state's slot column
        nodes[leaf, STATE_SERIES - 2] = bad(nodes[leaf, STATE_SERIES - 2])
        tree["nodes"] = nodes
        with pytest.raises(ValueError, match="interest state: a node's slot"):
            restore_interest_model(
                _model("sgim-acts"), {**state, "trees": [tree, *state["trees"][1:]]}
            )
