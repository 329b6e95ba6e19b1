"""worker.grid: paths, coercion, counting without expanding, planning, merging; the designs
(every combination, one factor at a time)."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from worker import grid as grids

ALL = ["RandomPolicy", "SAGG-RIAC", "Random-PB", "IM-PB"]


def test_count_matches_the_plan_and_cells_are_projected() -> None:
    g = grids.normalize(
        {
            "learner.cost_procedure": [1, 2],
            "learner.p_random_procedure": [0.1, 0.9],
            "iterations": [10, 20],
        }
    )
    assert g["learner.cost_procedure"] == [1.0, 2.0]  # coerced to the field's type
    planned = grids.plan({}, g, ALL, [0, 1])
    assert len(planned) == grids.count_runs(g, ALL, 2) == 2 * (2 + 2 * 2 + 2 + 2 * 2)
    assert len({p.key for p in planned}) == len(planned)
    rp = [p for p in planned if p.algorithm == "RandomPolicy"]
    assert {tuple(p.cell) for p in rp} == {("iterations",)}
    # An unread path takes its first value in the run's settings.
    assert {p.settings.learner.cost_procedure for p in rp} == {1.0}


def test_huge_grids_are_counted_not_expanded() -> None:
    g = {f"learner.{k}": [1.0 + i for i in range(30)] for k in ("cost_policy", "ridge", "gamma")}
    with pytest.raises(grids.GridError, match="27,000 cells"):
        grids.plan({}, g, ["IM-PB"], [0])


def test_merge_appends_new_values_only_to_known_paths() -> None:
    old = {"learner.gamma": [1.2]}
    assert grids.merge(old, {"learner.gamma": [1.2, 1.5]}) == {"learner.gamma": [1.2, 1.5]}
    with pytest.raises(grids.GridError, match=r"grid\.learner\.ridge"):
        grids.merge(old, {"learner.ridge": [0.1]})


def test_setting_paths_cover_the_sections() -> None:
    paths = grids.setting_paths()
    assert "iterations" in paths and "world.grab_radius" in paths and "learner.gamma" in paths
    for p in paths:
        grids.check_path(p)


def test_the_progress_measure_is_a_grid_axis_of_the_goal_driven_learners_only() -> None:
    g = grids.normalize({"learner.progress": ["memory", "sgim-acts"]})
    planned = grids.plan({}, g, ALL, [0])
    per = {a: sorted(p.settings.learner.progress for p in planned if p.algorithm == a) for a in ALL}
    assert per == {
        "RandomPolicy": ["memory"],  # one run: it reads no measure
        "Random-PB": ["memory"],
        "SAGG-RIAC": ["memory", "sgim-acts"],
        "IM-PB": ["memory", "sgim-acts"],
    }
    with pytest.raises(grids.GridError, match=r"learner\.progress"):
        grids.plan({}, {"learner.progress": ["novelty"]}, ["IM-PB"], [0])


# -- designs: one factor at a time --------------------------------------------------------------

# Values every learner accepts, for grids drawn at random (each path read by some of ALL only).
VALID = {
    "learner.cost_procedure": [1.0, 2.0, 3.0],
    "learner.p_random_procedure": [0.1, 0.5, 0.9],
    "learner.gamma": [1.2, 1.5],
    "iterations": [10, 20, 30],
}


def test_one_at_a_time_is_the_base_and_each_value_varied_alone() -> None:
    g = {"a": [1, 2, 3], "b": ["x", "y"]}
    assert list(grids.cells(g, "one-at-a-time")) == [
        {"a": 1, "b": "x"},
        {"a": 2, "b": "x"},
        {"a": 3, "b": "x"},
        {"a": 1, "b": "y"},
    ]
    assert grids.count_cells(g, "one-at-a-time") == 4
    assert grids.count_cells(g, "grid") == grids.count_cells(g) == len(list(grids.cells(g))) == 6
    # No factor: one cell, the base, in either design.
    assert list(grids.cells({}, "one-at-a-time")) == [{}] == list(grids.cells({}))
    assert grids.count_cells({}, "one-at-a-time") == 1


@given(
    st.dictionaries(
        st.sampled_from(sorted(VALID)), st.just(None), min_size=0, max_size=len(VALID)
    ).flatmap(
        lambda chosen: st.fixed_dictionaries(
            {p: st.lists(st.sampled_from(VALID[p]), min_size=1, unique=True) for p in chosen}
        )
    ),
    st.lists(st.sampled_from(ALL), min_size=1, unique=True),
    st.sampled_from(grids.DESIGNS),
)
def test_runs_are_counted_without_expanding_in_both_designs(
    grid: dict[str, list[object]], algorithms: list[str], design: grids.Design
) -> None:
    planned = grids.plan({}, grid, algorithms, [0, 1], design)
    assert len(planned) == grids.count_runs(grid, algorithms, 2, design)
    assert len({p.key for p in planned}) == len(planned)
    every = [grids.cell_key(c) for c in grids.cells(grid)]
    cells = [grids.cell_key(c) for c in grids.cells(grid, design)]
    assert len(cells) == len(set(cells)) == grids.count_cells(grid, design)
    assert set(cells) <= set(every)
    if design == "one-at-a-time":
        base = {p: v[0] for p, v in grid.items()}
        for cell in grids.cells(grid, design):
            assert sum(cell[p] != base[p] for p in grid) <= 1


def test_one_at_a_time_dedupes_per_algorithm_the_paths_it_does_not_read() -> None:
    g = grids.normalize(
        {"learner.cost_procedure": [1, 2, 3], "learner.p_random_procedure": [0.1, 0.9]}
    )
    planned = grids.plan({}, g, ALL, [0], "one-at-a-time")
    per = {a: [p.cell for p in planned if p.algorithm == a] for a in ALL}
    assert per == {
        "RandomPolicy": [{}],  # reads neither: the base alone
        "SAGG-RIAC": [{}],
        "Random-PB": [{"learner.p_random_procedure": 0.1}, {"learner.p_random_procedure": 0.9}],
        "IM-PB": [
            {"learner.cost_procedure": 1.0},
            {"learner.cost_procedure": 2.0},
            {"learner.cost_procedure": 3.0},
        ],
    }
    # An unread path is at its first value in the run's settings; so is every other factor.
    rp = [p.settings.learner for p in planned if p.algorithm == "Random-PB"]
    assert [(s.cost_procedure, s.p_random_procedure) for s in rp] == [(1.0, 0.1), (1.0, 0.9)]
    imbp = [p.settings.learner for p in planned if p.algorithm == "IM-PB"]
    assert {(s.cost_procedure, s.p_random_procedure) for s in imbp} == {
        (1.0, 0.1),
        (2.0, 0.1),
        (3.0, 0.1),
    }
    assert grids.count_runs(g, ALL, 1, "one-at-a-time") == len(planned) == 1 + 1 + 2 + 3


def test_one_at_a_time_validates_only_the_cells_it_runs() -> None:
    """A combination that is not valid is no cell one at a time: the base and the variations
    are checked (and a bad one named), the product's other cells are not."""
    # max_random_size must not exceed max_policy_size: (8, 6) is a cell of the product only.
    g = {"learner.max_random_size": [5, 8], "learner.max_policy_size": [10, 6]}
    with pytest.raises(grids.GridError, match=r"max_random_size=8, learner\.max_policy_size=6"):
        grids.plan({}, g, ["IM-PB"], [0], "grid")
    assert len(grids.plan({}, g, ["IM-PB"], [0], "one-at-a-time")) == 3
    bad = {**g, "learner.max_policy_size": [10, 4]}  # the variation (5, 4) is run: refused
    with pytest.raises(grids.GridError, match=r"learner\.max_policy_size=4"):
        grids.plan({}, bad, ["IM-PB"], [0], "one-at-a-time")


def test_a_design_that_is_not_one_is_refused_naming_design() -> None:
    with pytest.raises(grids.GridError, match=r"^design: 'latin-square' is not a design"):
        grids.plan({}, {}, ["IM-PB"], [0], "latin-square")  # type: ignore[arg-type]
    assert grids.check_design("one-at-a-time") == "one-at-a-time"


def test_huge_one_at_a_time_grids_are_counted_as_a_sum() -> None:
    g = {f"learner.{k}": [1.0 + i for i in range(30)] for k in ("cost_policy", "ridge", "gamma")}
    assert grids.count_cells(g, "one-at-a-time") == 1 + 3 * 29
    assert grids.count_runs(g, ["IM-PB"], 2, "one-at-a-time") == 2 * 88
    many = {"iterations": list(range(1, 1001)), **g}
    assert grids.count_runs(many, ["IM-PB", "SAGG-RIAC"], 10, "one-at-a-time") > grids.MAX_RUNS
    with pytest.raises(grids.GridError, match="runs"):
        grids.validate({}, grids.normalize(many), ["IM-PB", "SAGG-RIAC"], 10, "one-at-a-time")


def test_merging_one_at_a_time_adds_the_new_value_s_variation_only() -> None:
    old = grids.normalize({"learner.cost_procedure": [1, 2], "learner.gamma": [1.2, 1.5]})
    new = grids.merge(old, {"learner.cost_procedure": [3]})
    before = {p.key for p in grids.plan({}, old, ["IM-PB"], [0], "one-at-a-time")}
    after = {p.key: p for p in grids.plan({}, new, ["IM-PB"], [0], "one-at-a-time")}
    assert before <= set(after)  # the runs there stay, base first values unchanged
    (added,) = [after[k] for k in set(after) - before]
    assert added.cell == {"learner.cost_procedure": 3.0, "learner.gamma": 1.2}
    # The same extension of a product grid adds the new value with every gamma.
    assert grids.count_runs(new, ["IM-PB"], 1) - grids.count_runs(old, ["IM-PB"], 1) == 2
