"""The pusher's dashboard view (``impb_pusher/view/pusher-view.js``) in headless Chromium, served
by a real server at ``/plugins/worlds/pusher/view.js``: mounted with a reach answer made from
an execution of the world in this process, it draws the fingertip's and the object's paths the
records give, and replays to its end."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from impb_pusher.engine import Pusher
from impb_pusher.settings import PusherSettings

from tests.helpers.browser import Server

pytestmark = pytest.mark.timeout(240)

VIEW = "/plugins/worlds/pusher/view.js"
# The hand lowered beside the object, swept across it, then lifted (tests/test_pusher.py).
POLICY = np.array([[0.8, 1.0, -0.1, -0.8], [-0.1, 0.1, 0.6, 1.0], [0.0, -1.0, -1.0, -1.0]])


def _answer(policy: np.ndarray, settings: PusherSettings) -> dict[str, Any]:
    """What ``POST /api/runs/{id}/reach`` answers for an entry of this policy (the fields the
    view reads), the outcomes as stored: null where a space was not reached."""
    ex = Pusher(settings).execute(policy)
    rows = [[None if np.isnan(v) else float(v) for v in row] for row in ex.outcomes]
    return {
        "space": {"name": "object", "components": ["x", "y"]},
        "goal": [0.6, -0.4],
        "policy": policy.tolist(),
        "outcomes": rows,
        "world": settings.model_dump(mode="json"),
        "world_name": "pusher",
    }


def _mounted(page: Any, server: Server, answer: dict[str, Any]) -> dict[str, Any]:
    page.goto(f"{server.url}/")
    state: dict[str, Any] = page.evaluate(
        """async ([url, answer]) => {
            const view = await import(url);
            const el = document.createElement("div");
            document.body.append(el);
            const done = new Promise((resolve) => {
                const player = view.mount(el, answer, { stepsPerSecond: 50, onDone: () =>
                    resolve(player) });
            });
            const player = await done;
            const canvas = el.querySelector("canvas");
            return { done: player.state.done, steps: player.state.steps,
                     paths: player.state.trajectory, label: canvas.getAttribute("aria-label") };
        }""",
        [VIEW, answer],
    )
    return state


def test_the_view_draws_the_records_paths_to_the_end(page: Any, server: Server) -> None:
    settings = PusherSettings()
    answer = _answer(POLICY, settings)
    got = _mounted(page, server, answer)
    assert got["done"] and got["steps"] == len(POLICY)
    assert "fingertip" in got["label"]
    assert got["paths"]["tip"] == [row[0:3] for row in answer["outcomes"]]
    start = [settings.object_x, settings.object_y]
    assert got["paths"]["start"] == start
    # The object's path: its start, then after each primitive where it is (where it stayed, for
    # a record whose object space is unreached).
    expected = [start]
    for row in answer["outcomes"]:
        expected.append(row[3:5] if row[3] is not None else expected[-1])
    assert got["paths"]["object"] == expected
    assert answer["outcomes"][1][3] is not None  # the sweep moved it: the path is not a point


def test_the_view_follows_the_runs_object_start(page: Any, server: Server) -> None:
    settings = PusherSettings(object_x=0.6, object_y=-0.3)
    got = _mounted(page, server, _answer(POLICY[:1], settings))
    assert got["paths"]["start"] == [0.6, -0.3]
    assert got["paths"]["object"][0] == [0.6, -0.3]
