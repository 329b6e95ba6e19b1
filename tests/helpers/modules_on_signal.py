"""``python -m tests.helpers.modules_on_signal OUT impb-args...``: an ``impb`` command (``serve``,
typically) in this process that, on SIGUSR1, writes the names of the modules it has loaded to
``OUT`` (one a line, sorted).

The isolation test (tests/server/test_no_engine_in_server.py) asks a real server process which
modules it holds after serving every page of a run, from outside: the product keeps no endpoint
or hook for it. Like ``tests.helpers.worker_with``, a test-only entry point wrapping the product's
own command.
"""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path
from types import FrameType


def write_modules(out: Path) -> None:
    """``sorted(sys.modules)`` to ``out``, whole or not at all (written beside it, then renamed)."""
    part = out.with_name(out.name + ".part")
    part.write_text("".join(f"{name}\n" for name in sorted(sys.modules)))
    os.replace(part, out)


def main(argv: list[str]) -> int:
    out, impb_args = Path(argv[0]), argv[1:]

    def on_signal(signum: int, frame: FrameType | None) -> None:
        write_modules(out)

    signal.signal(signal.SIGUSR1, on_signal)
    from worker.cli.main import main as impb

    return int(impb(impb_args) or 0)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
