"""``Learner.state()`` / ``restore(state)`` (``worker.learners.learner_state``): a fresh learner
restored from a run's state, directly or through the container's bytes, continues bit for bit
as the run does, for each algorithm and the settings that add state (nested procedures keep
origins and drafted subtasks, the other progress measure, crediting every record); its indexes
have the very levels of the original's; a state of another algorithm, run or version is refused
and leaves the learner fresh; a subclass with attributes of its own has no state."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from worker.learners.algorithms import RandomPolicy
from worker.learners.factory import make_learner, make_world
from worker.learners.learner_state import StateRefused, StateUnsupported
from worker.settings import RunSettings
from worker.state_container import decode, encode

CASES = [
    ("RandomPolicy", {}),
    ("SAGG-RIAC", {}),
    ("SAGG-RIAC", {"progress": "memory", "credit": "every"}),
    ("Random-PB", {"procedure_depth": 2, "procedure_arity": 3}),
    ("IM-PB", {}),
    ("IM-PB", {"procedure_depth": 2}),
]
BEFORE, AFTER = 700, 150  # enough for the indexes to have built levels


def learner(algorithm: str, section: dict[str, Any], seed: int = 4) -> Any:
    settings = RunSettings.model_validate(
        {"algorithm": algorithm, "seed": seed, "iterations": BEFORE + AFTER, "learner": section}
    )
    return make_learner(settings, make_world(settings))


def same_records(a: list[Any], b: list[Any]) -> bool:
    return all(
        np.array_equal(x.policy, y.policy)
        and np.array_equal(x.outcomes, y.outcomes, equal_nan=True)
        and (x.strategy, x.mode, x.goal_space, x.goal, x.exploration, x.procedure)
        == (y.strategy, y.mode, y.goal_space, y.goal, y.exploration, y.procedure)
        for x, y in zip(a, b, strict=True)
    )


def forests(lr: Any) -> list[tuple[bytes, ...]]:
    """Every index's trees, as arrays' bytes (the filled rows)."""
    out = []
    indexes = [s.index for s in lr.memory_._stores]
    indexes += [i for s in lr.procedures_._stores for i in (s.by_size, s.by_tuple)]
    for index in indexes:
        f = index._forest
        n_nodes, n_perm, n_trees = f._n
        out.append(
            (
                f.nodes[:n_nodes].tobytes(),
                f.splits[:n_nodes].tobytes(),
                f.perm[:n_perm].tobytes(),
                f.trees[:n_trees].tobytes(),
                f.levels.tobytes(),
                index._n_indexed.to_bytes(8, "little"),
                index._sync_at.to_bytes(8, "little"),
            )
        )
    return out


@pytest.mark.parametrize(("algorithm", "section"), CASES)
def test_a_restored_learner_continues_bit_for_bit(algorithm: str, section: dict) -> None:
    run = learner(algorithm, section)
    run.run(BEFORE)
    state = run.state()
    data = encode(state).to_bytes()
    direct = learner(algorithm, section).restore(state)
    through_bytes = learner(algorithm, section).restore(decode(data))
    assert forests(through_bytes) == forests(run)
    if algorithm != "RandomPolicy":  # which queries no index: none has levels
        assert any(len(index[4]) > 0 for index in forests(run))  # some index has levels
    want = run.run(AFTER)
    assert same_records(direct.run(AFTER), want)
    assert same_records(through_bytes.run(AFTER), want)
    assert encode(through_bytes.state()).to_bytes() == encode(run.state()).to_bytes()


def test_a_state_of_another_algorithm_run_or_version_is_refused_and_leaves_it_fresh() -> None:
    run = learner("IM-PB", {})
    run.run(50)
    state = run.state()
    for other, match in [
        (learner("SAGG-RIAC", {}), "of 'IM-PB', not of 'SAGG-RIAC'"),
        (learner("IM-PB", {}, seed=5), "other settings"),
    ]:
        with pytest.raises(StateRefused, match=match):
            other.restore(state)
        assert other.iteration_ == 0 and len(other.memory_) == 0
    fresh = learner("IM-PB", {})
    for key, value, match in [
        ("version", 99, "version 99"),
        ("format", "x", "not an impb learner state"),
        ("memory", {"stores": []}, "malformed"),
    ]:
        with pytest.raises(StateRefused, match=match):
            fresh.restore({**state, key: value})
        assert fresh.iteration_ == 0 and len(fresh.memory_) == 0
    assert same_records(fresh.run(20), learner("IM-PB", {}).run(20))


class Remembering(RandomPolicy):
    """A plugin's learner keeping a count of its own, which the core's state cannot know."""

    def reset(self) -> Remembering:
        super().reset()
        self.seen_ = 0
        return self


def test_a_subclass_with_state_of_its_own_has_none_to_give() -> None:
    settings = RunSettings(algorithm="RandomPolicy", seed=1, iterations=10)
    lr = Remembering(settings, make_world(settings)).reset()
    with pytest.raises(StateUnsupported, match="seen_"):
        lr.state()


def _earlier_format(run: Any, state: dict) -> dict:
    """``state`` as the format before this one stored it: every interest point's coordinates
    (no source rows), every entry's start, and one NaN-padded subtask row per procedure."""
    trees = []
    for tree, t in zip(run.interest_.trees, state["interest"]["trees"], strict=True):
        earlier = {k: v for k, v in t.items() if k not in ("rows", "own")}
        trees.append({**earlier, "coords": tree.coords})
    memory = run.memory_
    stores = []
    for i, st in enumerate(state["memory"]["stores"]):
        plain = {k: v for k, v in st.items() if k not in ("runs", "run_bits", "run_ranks")}
        starts = memory.entry_starts(i, np.arange(memory.space_count(i))).astype(np.int32)
        stores.append({**plain, "starts": starts})
    p = run.procedures_
    padded = np.full((len(p), p.arity, p.width), np.nan)
    for pid in range(len(p)):
        spaces = p.spaces_of(pid)
        row = p.subtasks(np.array([pid]), spaces)[0]
        for j, (a, b) in enumerate(p.layout(spaces).cuts):
            padded[pid, j, : b - a] = row[a:b]
    procedures = {k: v for k, v in state["procedures"].items() if k != "subtasks_by_tuple"}
    return {
        **state,
        "interest": {**state["interest"], "trees": trees},
        "memory": {**state["memory"], "stores": stores},
        "procedures": {**procedures, "subtasks": padded},
    }


def test_a_state_of_the_earlier_format_continues_bit_for_bit() -> None:
    """A state of the format before the memory kept its starts by run, the procedures their
    subtasks by tuple and the interest trees their outcome points as memory rows restores (its
    interest points as coordinates of their own), and the learner goes on as the run does."""
    run = learner("IM-PB", {})
    run.run(BEFORE)
    state = run.state()
    earlier = _earlier_format(run, state)
    restored = learner("IM-PB", {}).restore(decode(encode(earlier).to_bytes()))
    assert sum(t.n_own for t in restored.interest_.trees) == sum(
        t.n_points for t in run.interest_.trees
    )
    assert forests(restored) == forests(run)
    assert same_records(restored.run(AFTER), run.run(AFTER))


@pytest.mark.parametrize(
    ("where", "corrupt", "match"),
    [
        ("tuples", lambda a: a.astype(np.int32), "tuples is int32"),
        ("sizes", lambda a: a + 40_000, "sizes holds a value out of 0..32767"),
        ("tuples", lambda a: a + 6, "a tuple names a space past the 6"),
    ],
)
def test_a_procedural_state_out_of_its_16_bits_is_refused(
    where: str, corrupt: Any, match: str
) -> None:
    run = learner("IM-PB", {})
    run.run(200)
    state = run.state()
    procedures = {**state["procedures"], where: corrupt(state["procedures"][where])}
    fresh = learner("IM-PB", {})
    with pytest.raises(StateRefused, match=f"malformed .*{match}"):
        fresh.restore({**state, "procedures": procedures})
    assert fresh.iteration_ == 0


@pytest.mark.parametrize(
    ("corrupt", "match"),
    [
        ("a primitive id past the primitives", "primitive id past the primitives"),
        ("a run past the primitive ids", "policy past the primitive ids"),
    ],
)
def test_a_memory_state_whose_policies_leave_the_primitives_is_refused(
    corrupt: str, match: str
) -> None:
    """The memory's reads gather primitives through ids and starts unchecked (compiled): a
    state whose ids or entries point past them is refused."""
    run = learner("IM-PB", {})
    run.run(200)
    state = run.state()
    memory = dict(state["memory"])
    if corrupt == "a primitive id past the primitives":
        ids = memory["prim_ids"].copy()
        ids[-1] = memory["primitives"].shape[0]
        memory["prim_ids"] = ids
    else:
        stores = [dict(s) for s in memory["stores"]]
        runs = stores[0]["runs"].copy()
        runs[-1] = memory["prim_ids"].shape[0]
        stores[0]["runs"] = runs
        memory["stores"] = stores
    fresh = learner("IM-PB", {})
    with pytest.raises(StateRefused, match=f"malformed .*{match}"):
        fresh.restore({**state, "memory": memory})
    assert fresh.iteration_ == 0
