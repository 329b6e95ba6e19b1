"""``python -m tests.helpers.kill_at N[:SIGNAL] impb-args...``: an ``impb`` command in this
process that sends itself a real signal (SIGKILL unless ``:INT`` or ``:TERM``) when the runner
is about to execute iteration ``N + 1`` (replayed iterations do not count: they never execute).
A fixed, deterministic point of death (or of Ctrl-C, or of preemption) for the resume tests,
without a hook in the product's code."""

from __future__ import annotations

import os
import signal
import sys

import worker.runner
from worker.learners.algorithms import Learner
from worker.protocol import EpisodeRecord
from worker.world import World


def main() -> int:
    where, _, name = sys.argv[1].partition(":")
    at, sig = int(where), getattr(signal, f"SIG{name or 'KILL'}")
    step = worker.runner.step  # the runner's one iteration: produce, execute, perceive

    def killing_step(learner: Learner, world: World) -> EpisodeRecord:
        if getattr(learner, "iteration_", 0) == at:
            os.kill(os.getpid(), sig)
        return step(learner, world)

    worker.runner.step = killing_step
    from worker.cli.main import main as impb

    return impb(sys.argv[2:])


if __name__ == "__main__":
    sys.exit(main())
