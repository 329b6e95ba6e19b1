"""The pusher world's own tests, as a plugin's author writes them: the lab's conformance check,
then what makes this world the Pusher (the object moves only when pushed, the state carries over
between primitives, the same seed gives the same episode log)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from impb_pusher import PUSHER
from impb_pusher.engine import Pusher, minimum_jerk

from worker.plugins import registry
from worker.runner import run
from worker.settings import RunSettings
from worker.testing import check_learner, check_world

# A policy that lowers the hand beside the object, then sweeps it across the object (found once
# by a seeded random search; the tests assert what the physics does with it).
SWEEP = np.array(
    [
        [0.8, 1.0, -0.1, -0.8],
        [-0.1, 0.1, 0.6, 1.0],
    ]
)
HIGH = np.array([[0.0, -1.0, -1.0, -1.0], [0.5, -1.0, -1.0, -1.0]])  # the hand high above


def test_the_installed_world_is_this_declaration() -> None:
    assert registry.world("pusher") is PUSHER


def test_the_declaration_loads_no_engine() -> None:
    """The server imports the declaration (settings, shape, benchmark); only workers import
    MuJoCo."""
    code = (
        "import sys, impb_pusher; "
        "impb_pusher.PUSHER.shape(impb_pusher.PusherSettings()); "
        "impb_pusher.PUSHER.benchmark(impb_pusher.PusherSettings()); "
        "print(sorted(m for m in sys.modules if m.startswith(('mujoco', 'impb_pusher.engine'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_it_conforms() -> None:
    check_world(PUSHER)


def test_the_paper_s_learners_conform_in_it() -> None:
    check_learner(registry.learner("IM-PB"), world=PUSHER, iterations=60)


def test_a_hand_kept_high_leaves_the_object_where_it_starts() -> None:
    ex = Pusher().execute(HIGH)
    assert ex.reached[:, 0].all()
    assert not ex.reached[:, 1:].any()
    assert np.isnan(ex.outcomes[:, 3:]).all()


def test_a_sweep_across_the_object_pushes_it() -> None:
    world = Pusher()
    ex = world.execute(SWEEP, trajectory=True)
    assert ex.reached[-1, 1] and ex.reached[-1, 2], ex.outcomes
    start = np.array([world.config.object_x, world.config.object_y])
    # The push is the last primitive's displacement of the object: where it ended minus where
    # the first primitive left it.
    before = ex.outcomes[0, 3:5] if ex.reached[0, 1] else start
    np.testing.assert_allclose(ex.outcomes[-1, 5:7], ex.outcomes[-1, 3:5] - before)
    assert ex.trajectory is not None
    assert ex.trajectory.fingertip.shape == (2 * world.config.steps_per_primitive, 3)
    # The trajectory's last step is the record's fingertip.
    np.testing.assert_array_equal(ex.trajectory.fingertip[-1], ex.outcomes[-1, 0:3])


def test_the_state_carries_over_between_primitives() -> None:
    """A primitive starts where the previous one left the arm: the same last primitive after
    two different first ones ends elsewhere (the reference starts from the current angles, and
    the arm's velocity carries over)."""
    world = Pusher()
    last = np.array([[0.3, 0.0, 0.0, 0.0]])
    a = world.execute(np.vstack([[[-1.0, -1.0, 0.0, -1.0]], last]))
    b = world.execute(np.vstack([[[1.0, 1.0, -1.0, 0.0]], last]))
    assert not np.array_equal(a.outcomes[1, 0:3], b.outcomes[1, 0:3])


def test_the_reference_is_smooth_and_holds_its_target() -> None:
    s = minimum_jerk(50)
    assert s[0] > 0 and np.all(np.diff(s) >= 0) and s[-1] == 1.0
    assert np.all(s[40:] == 1.0)


def test_a_policy_of_the_wrong_shape_is_refused_naming_it() -> None:
    with pytest.raises(ValueError, match="policy"):
        Pusher().execute(np.zeros((2, 7)))
    with pytest.raises(ValueError, match="policy"):
        Pusher().execute(np.zeros((11, 4)))


def test_a_bad_setting_is_refused_naming_the_field() -> None:
    with pytest.raises(ValueError, match=r"world\.kp"):
        RunSettings.model_validate({"world_name": "pusher", "world": {"kp": -1}})


def _log(seed: int) -> list[bytes]:
    settings = RunSettings.model_validate(
        {
            "algorithm": "IM-PB",
            "world_name": "pusher",
            "seed": seed,
            "iterations": 120,
            "evaluation": {"early": [0], "every": 120, "analysis_goals": 20},
        }
    )
    batches: list[bytes] = []
    run(settings, on_batch=lambda b: batches.append(b.to_bytes()), batch_size=40)
    return batches


def test_the_same_seed_gives_the_same_episode_log() -> None:
    """Two whole runs of one seed upload the same batches, bit for bit (on this machine: the
    world declares itself not CPU-independent)."""
    first = _log(3)
    assert len(first) == 3
    assert _log(3) == first
    assert _log(4) != first
