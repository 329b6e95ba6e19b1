"""``impb study DIR`` as a user runs it: the CLI in a process of its own, from the checkout."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from tests.helpers.procs import ROOT


def impb_study(directory: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "worker.cli", "study", str(directory)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
