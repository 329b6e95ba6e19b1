"""Resuming a run on another kind of CPU: refused for a world whose runs differ by CPU.

A world declares whether its runs are the same bits on any CPU (``WorldDeclaration.
cpu_independent``; the arm is, docs/determinism.md). For one that is not, a kept log (and the
checkpoint it ends at) continued on a CPU of another model would splice two machines' numbers
into one run: a claim by such a worker is handed the run with resuming disabled, so the attempt
starts from scratch and its whole log is one CPU's, and the run says so (``runs.resume_note``,
shown on its page). A claim is not refused outright: a run then never waits for one model of
CPU that may never come back.

Each claim records its worker's CPU model on the run (``runs.cpu``), so a kept log's CPU is the
run's ``cpu`` whenever the log is resumed. A CPU model not given (an empty string) matches none.
"""

from __future__ import annotations

from server.db.models import Run
from worker.plugins import registry


def cpu_independent(world: str) -> bool:
    """Whether the world's runs are the same bits on any CPU (a world the server lacks is not
    known to be)."""
    try:
        return registry.world(world).cpu_independent
    except registry.UnknownPluginError:
        return False


def refusal(run: Run, cpu: str) -> str | None:
    """Why the attempt a worker of CPU model ``cpu`` claims may not resume ``run``'s kept log,
    or None when it may (or nothing is kept)."""
    if run.resume_from <= 0 or cpu_independent(run.world):
        return None
    if cpu and run.cpu == cpu:
        return None
    made_on = run.cpu or "an unrecorded CPU"
    here = cpu or "an unrecorded CPU"
    return (
        f"attempt {run.attempts} started from scratch instead of resuming at iteration "
        f"{run.resume_from}: the kept log was made on {made_on}, this worker runs on {here}, and "
        f"world {run.world} does not give the same results on every CPU"
    )
