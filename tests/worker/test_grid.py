"""worker.grid: paths, coercion, counting without expanding, planning, merging."""

from __future__ import annotations

import pytest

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
