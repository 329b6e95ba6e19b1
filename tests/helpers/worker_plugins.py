"""``python -m tests.helpers.worker_plugins SPEC MODULE:FUNCTION impb-args...``: an ``impb``
command in this process whose plugin registry is changed as ``SPEC`` says, its workers running
``FUNCTION`` (``tests.helpers.worker_with``).

``SPEC`` is JSON: ``{"without": [names], "versions": {name: version}}``
(``tests.helpers.plugins.patch``). A worker started so lacks a learner, or has one at another
version, exactly as one whose environment was installed so: its claims say so and it can run
nothing else. A test-only entry point, like ``worker_with``, with no hook in the product.
"""

from __future__ import annotations

import json
import sys

from tests.helpers import worker_with
from tests.helpers.plugins import patch


def command(spec: dict[str, object], run_fn: str) -> list[str]:
    """The command to start (in a subprocess) before the ``impb`` arguments."""
    return [sys.executable, "-m", "tests.helpers.worker_plugins", json.dumps(spec), run_fn]


def main(argv: list[str]) -> int:
    spec = json.loads(argv[0])
    patch(without=spec.get("without", ()), versions=spec.get("versions"))
    return worker_with.main(argv[1:])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
