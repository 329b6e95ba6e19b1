"""``python -m tests.worker.kill_at N impb-args...``: an ``impb`` command in this process that
kills itself with a real SIGKILL when its learner is about to execute iteration ``N + 1``
(replayed iterations do not count: they never execute). A fixed, deterministic point of death
for the resume tests, without a hook in the product's code."""

from __future__ import annotations

import os
import signal
import sys

from worker.learners.algorithms import Learner


def main() -> int:
    at = int(sys.argv[1])
    step = Learner.step

    def killing_step(self: Learner):  # type: ignore[no-untyped-def]
        if getattr(self, "iteration_", 0) == at:
            os.kill(os.getpid(), signal.SIGKILL)
        return step(self)

    Learner.step = killing_step  # type: ignore[method-assign]
    from worker.cli import main as impb

    return impb(sys.argv[2:])


if __name__ == "__main__":
    sys.exit(main())
