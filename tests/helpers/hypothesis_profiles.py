"""The hypothesis profiles of the whole suite (``ci``, ``dev``, ``explore``: see
``tests/conftest.py``), registered and the one chosen by the environment loaded on import."""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings


def explore_factor() -> int:
    return max(1, int(os.environ.get("HYPOTHESIS_EXPLORE_FACTOR", "10")))


# hypothesis loads a built-in ``ci`` profile of its own when it detects CI; every profile here is
# built from hypothesis' plain defaults instead, so that the choice below is the only one.
BASE = settings.get_profile("default")
UNTIMED = {"deadline": None, "suppress_health_check": [HealthCheck.too_slow]}
settings.register_profile("ci", BASE, derandomize=True, database=None, print_blob=True, **UNTIMED)
settings.register_profile("dev", BASE, derandomize=False, **UNTIMED)
settings.register_profile(
    "explore",
    BASE,
    derandomize=False,
    print_blob=True,
    max_examples=BASE.max_examples * explore_factor(),
    **UNTIMED,
)

PROFILE = os.environ.get("HYPOTHESIS_PROFILE") or (
    "ci" if os.environ.get("CI", "").lower() == "true" else "dev"
)
settings.load_profile(PROFILE)
