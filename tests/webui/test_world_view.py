"""The arm world's dashboard view (``worker/world/view/arm-view.js``) in headless Chromium, served
by a real server at ``/plugins/worlds/arm/view.js``: the trajectories it computes in the browser
are the ones ``World(config).execute(policy, trajectory=True)`` gives in this process, for random
policies, for policies that grab, carry, drop and break the pen, draw, move both joysticks and
the character, and for worlds other than the default one (docs/world-views.md).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from tests.helpers.browser import Server
from worker.world import World
from worker.world.config import WorldConfig

pytestmark = pytest.mark.timeout(240)

VIEW = "/plugins/worlds/arm/view.js"
TOLERANCE = 1e-9  # absolute, on values of order 1
DISCRETE = ("hand", "pen_functional", "drawing", "steps_per_primitive")

# A trajectory's events, read from the world's own trajectory, that the policies must cover.
EVENTS = {
    "grabs the pen": lambda t: 1 in t["hand"],
    "breaks the pen": lambda t: not all(t["pen_functional"]),
    "draws": lambda t: any(t["drawing"]),
    "drops the pen on a joystick": lambda t: any(
        a == 1 and b == 0 and ok
        for a, b, ok in zip(t["hand"], t["hand"][1:], t["pen_functional"][1:], strict=False)
    ),
    "moves joystick 1": lambda t: 2 in t["hand"],
    "moves joystick 2": lambda t: 3 in t["hand"],
    "moves the character": lambda t: any(c != [0.0, 0.0] for c in t["character"]),
}

OTHER_WORLDS = [
    WorldConfig(
        n_joints=2,
        reset_angles=(0.4, -0.3),
        link_length=0.45,
        n_basis=9,  # nine terms: numpy sums them pairwise, as the view must
        steps=37,
        floor=-0.1,
        reset_height=0.1,
        alpha=3.0,
        K=150.0,
        pen_rest=(0.3, 0.5, 0.0),
        grab_radius=0.2,
        joystick1_centre=(-0.5, -0.4, 0.1),
        joystick_half_side=0.25,
        break_press=0.1,
    ),
    WorldConfig(
        n_joints=10,
        reset_angles=(0.1,) * 10,
        link_length=0.09,
        steps=20,
        dt=0.05,
        tau=1.5,
        weight_scale=2.0,
        goal_scale=1.0,
    ),
]


def _policies(config: WorldConfig, seed: int, tries: int) -> tuple[list[np.ndarray], set[str]]:
    """Random policies from a seeded generator, then, for each event, the first three of
    ``tries`` more (half of them pressing towards the floor) whose execution shows it."""
    rng = np.random.default_rng(seed)
    p = config.primitive_size
    chosen = [rng.uniform(-1, 1, (int(rng.integers(1, 5)), p)) for _ in range(30)]
    world = World(config)
    counts = dict.fromkeys(EVENTS, 0)
    for i in range(tries):
        policy = rng.uniform(-1, 1, (int(rng.integers(1, 6)), p))
        if i % 2:
            policy[:, -1] = rng.uniform(-1, 0, len(policy))
        traj = world.execute(policy, trajectory=True).trajectory
        assert traj is not None
        shown = [e for e, test in EVENTS.items() if counts[e] < 3 and test(traj.to_dict())]
        if shown:
            chosen.append(policy)
            for e in shown:
                counts[e] += 1
    return chosen, {e for e, c in counts.items() if c}


def _mismatches(expected: Any, got: Any, path: str) -> list[str]:
    """Where ``got`` differs from ``expected``: floats by more than ``TOLERANCE``, anything else
    (booleans, the hand, a line's absence, lengths) at all."""
    if isinstance(expected, list):
        if not isinstance(got, list) or len(got) != len(expected):
            return [f"{path}: {got!r:.80} for {expected!r:.80}"]
        return [
            m
            for i, (e, g) in enumerate(zip(expected, got, strict=True))
            for m in _mismatches(e, g, f"{path}[{i}]")
        ][:5]
    if isinstance(expected, float) and not isinstance(got, bool) and isinstance(got, int | float):
        ok = math.isfinite(got) and abs(got - expected) <= TOLERANCE
        return [] if ok else [f"{path}: {got!r} for {expected!r}"]
    same = type(got) is type(expected) and got == expected
    return [] if same else [f"{path}: {got!r} for {expected!r}"]


def _in_the_browser(page: Any, server: Server, cases: list[dict[str, Any]]) -> list[Any]:
    page.goto(f"{server.url}/")
    return page.evaluate(
        """async ([url, cases]) => {
            const view = await import(url);
            return cases.map((c) => view.execute(c.policy, c.world));
        }""",
        [VIEW, cases],
    )


def _compare(page: Any, server: Server, config: WorldConfig, policies: list[np.ndarray]) -> None:
    world = World(config)
    settings = config.model_dump(mode="json")
    cases = [{"policy": p.tolist(), "world": settings} for p in policies]
    got = _in_the_browser(page, server, cases)
    assert len(got) == len(policies)
    for i, (policy, answer) in enumerate(zip(policies, got, strict=True)):
        execution = world.execute(policy, trajectory=True)
        assert execution.trajectory is not None
        expected = execution.trajectory.to_dict()
        assert sorted(answer["trajectory"]) == sorted(expected)
        for key in DISCRETE:
            assert answer["trajectory"][key] == expected[key], (i, key)
        lines = [line is None for line in answer["trajectory"]["line"]]
        assert lines == [line is None for line in expected["line"]], i
        bad = _mismatches(expected, answer["trajectory"], f"policy {i}")
        records = [[None if v != v else float(v) for v in r] for r in execution.outcomes]
        bad += _mismatches(records, answer["outcomes"], f"policy {i} outcomes")
        assert bad == [], bad


def test_the_view_replays_the_default_arm_as_the_world_executes_it(
    page: Any, server: Server
) -> None:
    policies, events = _policies(WorldConfig(), seed=2018, tries=6000)
    assert events == set(EVENTS)  # every contact rule is exercised
    _compare(page, server, WorldConfig(), policies)


@pytest.mark.parametrize("config", OTHER_WORLDS, ids=["two-joints", "ten-joints"])
def test_the_view_follows_the_runs_world_settings(
    page: Any, server: Server, config: WorldConfig
) -> None:
    policies, events = _policies(config, seed=7, tries=3000)
    assert {"moves joystick 1", "moves joystick 2"} & events or "grabs the pen" in events
    _compare(page, server, config, policies)


def test_the_view_loads_under_the_policy_and_refuses_a_malformed_policy(
    page: Any, server: Server
) -> None:
    """Imported by a page under the CSP (no violation); a policy of the wrong width or outside
    [-1, 1] is an error naming it, as ``worker/world/policy.py`` refuses it."""
    page.add_init_script(
        """window.__csp = []; document.addEventListener('securitypolicyviolation',
        (e) => window.__csp.push(e.violatedDirective + ' ' + e.blockedURI));"""
    )
    page.goto(f"{server.url}/")
    errors = page.evaluate(
        """async ([url, world]) => {
            const view = await import(url);
            const fail = (policy) => {
                try { view.execute(policy, world); return null; } catch (e) { return e.message; }
            };
            return [fail([[0.5, 0.5]]), fail([Array(13).fill(2)]), fail([]),
                    view.primitiveSize(world)];
        }""",
        [VIEW, WorldConfig().model_dump(mode="json")],
    )
    assert errors[0] and "13" in errors[0]
    assert errors[1] and "[-1, 1]" in errors[1]
    assert errors[2] and "empty" in errors[2]
    assert errors[3] == WorldConfig().primitive_size
    assert page.evaluate("() => window.__csp") == []
