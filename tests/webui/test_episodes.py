"""The dashboard's computations over an episode log, against brute force on a real world's log."""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers.episode_logs import random_log
from webui.episodes import best_entry, choices, scatter, space_rows
from worker.protocol import EpisodeBatch
from worker.world import World
from worker.world.spaces import SPACE_NAMES, SPACES


@pytest.fixture(scope="module")
def log() -> EpisodeBatch:
    return random_log()


def test_choices_shares_sum_to_one_per_window(log: EpisodeBatch) -> None:
    c = choices(log, list(SPACE_NAMES), window=50)
    assert c["starts"] == [0, 50, 100, 150, 200, 250]
    assert c["counts"] == [50] * 6
    spaces = np.array(list(c["spaces"].values()))
    strategies = np.array(list(c["strategies"].values()))
    assert spaces.sum(axis=0) == pytest.approx(1.0, abs=1e-3)
    assert strategies.sum(axis=0) == pytest.approx(1.0, abs=1e-3)
    first = log.goal_space[:50]
    assert c["spaces"]["none"][0] == pytest.approx(np.mean(first < 0), abs=1e-4)
    assert c["spaces"]["Omega2"][0] == pytest.approx(np.mean(first == 2), abs=1e-4)
    with pytest.raises(ValueError, match="window"):
        choices(log, list(SPACE_NAMES), window=0)


def test_space_rows_are_every_prefix_entry(log: EpisodeBatch) -> None:
    sr = space_rows(log, SPACES[0])
    # The tip is reached by every primitive: every prefix of every record is an entry.
    assert len(sr.rows) == int(log.sizes.sum())
    rec = log.records()
    for row, r, size in list(zip(sr.rows, sr.record, sr.size, strict=True))[:50]:
        assert rec[r].outcomes[size - 1, :3] == pytest.approx(log.outcomes[row, :3])


def test_best_entry_is_least_dn_gamma_size(log: EpisodeBatch) -> None:
    gamma = 1.2
    space = SPACES[1]  # the pen: reached by some entries only
    goal = [0.1, 0.5, None]
    best = best_entry(log, space, goal, gamma)
    assert best is not None
    # Brute force over the records' prefixes.
    brute = []
    for r in log.records():
        for k in range(r.size):
            out = r.outcomes[k, space.slice]
            if np.isnan(out).any():
                continue
            d = (out[:2] - np.array(goal[:2])) / (space.hi_array[:2] - space.lo_array[:2])
            brute.append((np.linalg.norm(d) / np.sqrt(2) * gamma ** (k + 1), r.iteration, k + 1))
    perf, iteration, size = min(brute)
    assert best["perf"] == pytest.approx(perf)
    assert (best["iteration"], best["size"]) == (iteration, size)
    assert best["policy"].shape == (size, 13)
    # Executing the entry's policy reaches the stored outcome (the world is deterministic).
    reached = World().execute(best["policy"]).outcomes[-1, space.slice]
    assert reached == pytest.approx(best["outcome"])


def test_best_entry_rejects_bad_goals(log: EpisodeBatch) -> None:
    with pytest.raises(ValueError, match="goal"):
        best_entry(log, SPACES[0], [None, None, None], 1.2)
    with pytest.raises(ValueError, match="goal"):
        best_entry(log, SPACES[0], [0.0, 0.0], 1.2)


def test_scatter_thins_to_one_point_per_cell(log: EpisodeBatch) -> None:
    space = SPACES[0]
    full = scatter(log, space, 0, 1, max_points=100_000, grid=10_000)
    assert full["total"] == int(log.sizes.sum())
    assert full["shown"] == full["total"]  # a fine grid keeps distinct points
    coarse = scatter(log, space, 0, 1, max_points=100_000, grid=8)
    assert coarse["shown"] <= 64
    cells = {
        (int((x + 1) / 2 * 8), int((y - space.lo[1]) / 2 * 8))
        for x, y in zip(coarse["points"]["x"], coarse["points"]["y"], strict=True)
    }
    assert len(cells) == coarse["shown"]
    capped = scatter(log, space, 0, 2, max_points=20)
    assert capped["shown"] == 20 and len(capped["points"]["iteration"]) == 20
    with pytest.raises(ValueError, match="component"):
        scatter(log, SPACES[5], 0, 2, max_points=20)
