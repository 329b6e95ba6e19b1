"""The hypothesis profiles of the whole suite: one verdict on every machine in CI.

- ``ci`` (chosen when ``CI=true``, as CI sets it): derandomized (examples drawn from each test's
  name, the same on every machine and every run), no example database (nothing carried over
  from an earlier run), the blob to reproduce a failure printed.
- ``dev`` (the default elsewhere): random exploration, as hypothesis does by default, with the
  example database in ``.hypothesis/`` replaying earlier failures first.
- ``explore``: ``dev`` with every test's example budget multiplied by
  ``HYPOTHESIS_EXPLORE_FACTOR`` (default 10), to shake out rare crashes (docs/development.md,
  "Tests").

``HYPOTHESIS_PROFILE`` (or ``--hypothesis-profile``) picks one explicitly. No profile has a
deadline or the too-slow health check: both are timed verdicts, and the machines are shared.

The shared fixtures are plugins in ``tests/fixtures/`` (registered here, so no test imports one);
the helpers the tests import are in ``tests/helpers/``.
"""

from __future__ import annotations

import pytest
from hypothesis import settings

from tests.helpers.hypothesis_profiles import PROFILE, explore_factor

pytest_plugins = [
    "tests.fixtures.databases",
    "tests.fixtures.live_server",
    "tests.fixtures.markers",
    "tests.fixtures.procs",
]


def pytest_report_header() -> str:
    extra = f", budgets x{explore_factor()}" if PROFILE == "explore" else ""
    return f"hypothesis profile: {PROFILE}{extra}"


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Under ``explore``, multiply each property test's own ``max_examples`` (a test's
    ``@settings`` wins over any profile, so the profile alone could not raise it); tests without
    one take the profile's, already multiplied."""
    if PROFILE != "explore":
        return
    for item in items:
        test = getattr(item, "obj", None)
        own = getattr(test, "_hypothesis_internal_use_settings", None)
        if isinstance(own, settings) and own is not settings.default:  # the default: scaled
            scaled = settings(own, max_examples=own.max_examples * explore_factor())
            test._hypothesis_internal_use_settings = scaled  # type: ignore[union-attr]
