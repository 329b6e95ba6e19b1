"""Conformance checks a plugin's author runs in their own tests, as scikit-learn's
``check_estimator`` (docs/plugin-testing.md)::

    from worker.plugins import registry
    from worker.testing import check_learner, check_world

    def test_my_world_conforms():
        check_world(MY_WORLD)

    def test_my_learner_conforms():
        check_learner(registry.learner("My-Learner"))              # in the arm
        check_learner(registry.learner("My-Learner"), world=MY_WORLD)

Each raises ``ConformanceError``, an ``AssertionError`` whose message names the plugin, the check
and what it found (``learner 'X': determinism: two learners of the same settings and seed 0
differ at record 3 (iteration 4): policy``). The lab runs both on every installed plugin
(tests/worker/testing/).
"""

from worker.testing.errors import ConformanceError
from worker.testing.learner_checks import check_learner
from worker.testing.world_checks import check_world

__all__ = ["ConformanceError", "check_learner", "check_world"]
