"""``python -m tests.helpers.kill_at N[:SIGNAL] impb-args...``: an ``impb`` command in this
process that sends itself a real signal (SIGKILL unless ``:INT`` or ``:TERM``) when its learner
is about to execute iteration ``N + 1`` (replayed iterations do not count: they never execute).
A fixed, deterministic point of death (or of Ctrl-C, or of preemption) for the resume tests,
without a hook in the product's code."""

from __future__ import annotations

import os
import signal
import sys

from worker.learners.algorithms import Learner


def main() -> int:
    where, _, name = sys.argv[1].partition(":")
    at, sig = int(where), getattr(signal, f"SIG{name or 'KILL'}")
    step = Learner.step

    def killing_step(self: Learner):  # type: ignore[no-untyped-def]
        if getattr(self, "iteration_", 0) == at:
            os.kill(os.getpid(), sig)
        return step(self)

    Learner.step = killing_step  # type: ignore[method-assign]
    from worker.cli.main import main as impb

    return impb(sys.argv[2:])


if __name__ == "__main__":
    sys.exit(main())
