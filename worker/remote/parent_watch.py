"""A worker that ends with the process that started it (``impb serve``), however that one ends.

A local worker left behind by a SIGKILLed server would keep working against the next server on
the same port (one more stray each crash). Two mechanisms, because neither is enough alone:

- Linux's ``prctl(PR_SET_PDEATHSIG, SIGTERM)``: the kernel sends SIGTERM when the parent dies,
  even by SIGKILL; SIGTERM is the worker's clean stop (it gives its run back). Set here, in the
  child, after ``exec``: the parent may already be gone by then, hence the ``getppid`` check
  right after it. (The kernel watches the parent *thread* that forked: ``impb serve`` starts
  its workers from its main thread.)
- Everywhere: a thread that polls ``getppid()`` and stops the worker when it changes, then
  exits the process outright if the clean stop has not ended it within ``grace`` seconds.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import os
import signal
import sys
import threading

log = logging.getLogger("impb.worker")

PR_SET_PDEATHSIG = 1
POLL_SECONDS = 1.0
GRACE_SECONDS = 30.0


def _pdeathsig(sig: int) -> bool:
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return bool(libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0)
    except (OSError, AttributeError):
        return False


def exit_with_parent(
    parent_pid: int,
    shutdown: threading.Event,
    every: float = POLL_SECONDS,
    grace: float = GRACE_SECONDS,
) -> None:
    """Stop (``shutdown``) when ``parent_pid`` is no longer this process's parent."""
    if not _pdeathsig(signal.SIGTERM):
        log.info("no PR_SET_PDEATHSIG here: watching the parent process instead")
    threading.Thread(
        target=_watch, args=(parent_pid, shutdown, every, grace), daemon=True, name="parent"
    ).start()


def _watch(parent_pid: int, shutdown: threading.Event, every: float, grace: float) -> None:
    while os.getppid() == parent_pid:
        if shutdown.wait(every):
            return  # stopping anyway
    log.warning("parent process %s is gone: stopping", parent_pid)
    shutdown.set()
    threading.Event().wait(grace)
    log.error("still running %.0f s after the parent died: exiting", grace)
    os._exit(3)
