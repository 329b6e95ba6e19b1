"""Which processes exist, from ``/proc``: the children of a process, their command lines and
environments, and whether a pid is gone (exited and reaped, not a zombie)."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

PROC = Path("/proc")


def _stat(pid: int) -> list[str] | None:
    try:
        text = (PROC / str(pid) / "stat").read_text()
    except (FileNotFoundError, ProcessLookupError, PermissionError):
        return None
    # "pid (comm) state ppid ...": comm may hold spaces and parentheses.
    return text[text.rindex(")") + 2 :].split()


def state(pid: int) -> str | None:
    """The kernel's state letter (R, S, Z, ...) or None when the pid no longer exists."""
    fields = _stat(pid)
    return None if fields is None else fields[0]


def gone(pid: int) -> bool:
    """Exited and reaped: no ``/proc`` entry at all (a zombie still has one)."""
    return state(pid) is None


def cmdline(pid: int) -> list[str]:
    try:
        raw = (PROC / str(pid) / "cmdline").read_bytes()
    except (FileNotFoundError, ProcessLookupError):
        return []
    return [a.decode() for a in raw.split(b"\0") if a]


def environ(pid: int) -> dict[str, str]:
    raw = (PROC / str(pid) / "environ").read_bytes()
    pairs = (a.decode(errors="replace").partition("=") for a in raw.split(b"\0") if a)
    return {k: v for k, _, v in pairs}


def workers_named(prefix: str) -> dict[int, str]:
    """Live (non-zombie) ``impb worker`` processes whose ``--name`` starts with ``prefix``."""
    out: dict[int, str] = {}
    for entry in os.listdir(PROC):
        if not entry.isdigit():
            continue
        pid = int(entry)
        args = cmdline(pid)
        if "worker" not in args or "--name" not in args or state(pid) in (None, "Z"):
            continue
        name = args[args.index("--name") + 1] if args.index("--name") + 1 < len(args) else ""
        if name.startswith(prefix):
            out[pid] = name
    return out


PR_SET_CHILD_SUBREAPER = 36


def _subreaper(on: bool) -> None:
    import ctypes
    import ctypes.util

    libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    if libc.prctl(PR_SET_CHILD_SUBREAPER, int(on), 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_CHILD_SUBREAPER)")


@contextlib.contextmanager
def adopting_orphans() -> Iterator[None]:
    """Make this process the subreaper of its descendants while the block runs.

    A process whose parent dies is handed to the nearest subreaper ancestor, else to PID 1.
    Whether that one reaps is the machine's business: a CI harness that is a subreaper and
    waits only for its own child leaves every orphan a zombie (a test of "the workers end"
    once failed so, where PID 1 reaped them). Adopted here, the orphans are this process's
    children: :func:`reap` collects them and their exit status, on every machine alike."""
    _subreaper(True)
    try:
        yield
    finally:
        _subreaper(False)


def reap(pid: int) -> int | None:
    """The exit status of child ``pid`` if it has ended (reaping it), else None.

    A signal's death is ``-signum``, as :class:`subprocess.Popen` says it."""
    try:
        got, status = os.waitpid(pid, os.WNOHANG)
    except ChildProcessError:
        raise AssertionError(f"pid {pid} is not a child of this process") from None
    if got == 0:
        return None
    return os.waitstatus_to_exitcode(status)
