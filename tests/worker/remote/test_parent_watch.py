"""A worker bound to its parent ends when the parent is SIGKILLed: by the kernel's parent-death
signal (Linux), and by the fallback watch of the parent pid alone. Real process trees: a parent
process starts the child and is then killed."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from tests.helpers import process_tree as pt
from tests.helpers.procs import ROOT, wait_for

PARENT = textwrap.dedent(
    """
    import subprocess, sys, time
    child = subprocess.Popen([sys.executable, "-c", sys.argv[1], sys.argv[2]])
    print(child.pid, flush=True)
    time.sleep(600)
    """
)
PDEATHSIG_ONLY = textwrap.dedent(
    """
    import signal, sys, threading
    from worker.remote.parent_watch import _pdeathsig
    assert _pdeathsig(signal.SIGTERM)
    open(sys.argv[1], "w").write("armed")
    threading.Event().wait(600)
    """
)
WATCH_ONLY = textwrap.dedent(
    """
    import sys, os, threading
    import worker.remote.parent_watch as pw
    pw._pdeathsig = lambda sig: False  # as where prctl does not exist
    stop = threading.Event()
    pw.exit_with_parent(os.getppid(), stop, every=0.1, grace=60)
    open(sys.argv[1], "w").write("armed")
    stop.wait()
    open(sys.argv[1], "w").write("stopped cleanly")
    """
)
WATCH_STUCK = textwrap.dedent(
    """
    import sys, os, threading
    import worker.remote.parent_watch as pw
    pw._pdeathsig = lambda sig: False
    pw.exit_with_parent(os.getppid(), threading.Event(), every=0.1, grace=0.5)
    open(sys.argv[1], "w").write("armed")
    threading.Event().wait(600)  # never looks at the event: the watch exits it outright
    """
)


def _tree(child_code: str, note: Path) -> tuple[subprocess.Popen[bytes], int]:
    parent = subprocess.Popen(
        [sys.executable, "-c", PARENT, child_code, str(note)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert parent.stdout is not None
    child = int(parent.stdout.readline())
    wait_for(lambda: note.exists() and note.read_text().startswith("armed"), 60, "the child")
    return parent, child


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="prctl is Linux's")
@pytest.mark.parametrize("code", [PDEATHSIG_ONLY, WATCH_ONLY, WATCH_STUCK])
def test_the_child_ends_when_its_parent_is_sigkilled(tmp_path: Path, code: str) -> None:
    note = tmp_path / "note"
    parent, child = _tree(code, note)
    try:
        assert pt.state(child) not in (None, "Z")
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=10)
        wait_for(lambda: pt.state(child) in (None, "Z"), 60, "the child to end")
        if code is WATCH_ONLY:
            assert note.read_text() == "stopped cleanly"  # through the worker's own stop
    finally:
        if pt.state(child) not in (None, "Z"):
            os.kill(child, signal.SIGKILL)
