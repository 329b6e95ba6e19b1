"""``python -m tests.helpers.worker_with MODULE:FUNCTION impb-args...``: an ``impb`` command in
this process whose workers run ``FUNCTION`` instead of ``worker.runner.run``.

The function is handed to the agent in-process (``Agent(..., run_fn=FUNCTION)``, the agent's own
parameter), so the product has no flag for it. ``impb-args`` are any ``impb`` command's:
``worker ...`` runs one worker; ``serve ...`` starts its local workers as this same command, and
``slurm ...`` writes this same command into the job script, so their workers run ``FUNCTION`` too.
The run functions used: ``bench.synthetic:run`` (random policies in the real world, optionally
slowed), ``tests.helpers.slow_runner:run`` (the real learners, slowed after each upload) and
``tests.helpers.run_fns:by_seed`` (the real learners, failing the ways a run can for two seeds).
Like ``tests.helpers.kill_at``, a test-only entry point with no hook in the product's code.
"""

from __future__ import annotations

import importlib
import sys
from dataclasses import dataclass
from typing import Any

SYNTHETIC = "bench.synthetic:run"
SLOW_RUNNER = "tests.helpers.slow_runner:run"
BY_SEED = "tests.helpers.run_fns:by_seed"


def impb_command(run_fn: str | None = None) -> list[str]:
    """The ``impb`` command to start (in a subprocess): the product's, or this module's with
    ``run_fn`` (``MODULE:FUNCTION``) as its workers' run function."""
    if run_fn is None:
        return [sys.executable, "-m", "worker.cli"]
    return [sys.executable, "-m", "tests.helpers.worker_with", run_fn]


def load(target: str) -> Any:
    """``MODULE:FUNCTION`` imported."""
    module, _, name = target.partition(":")
    return getattr(importlib.import_module(module), name)


def main(argv: list[str]) -> int:
    target, impb_args = argv[0], argv[1:]
    fn = load(target)
    command = (sys.executable, "-m", "tests.helpers.worker_with", target)

    from worker.cli.main import main as impb
    from worker.remote import agent, slurm

    class AgentWith(agent.Agent):
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            kwargs["run_fn"] = fn
            super().__init__(*args, **kwargs)

    @dataclass(frozen=True)
    class ArraySpecWith(slurm.ArraySpec):
        impb: tuple[str, ...] = command

    agent.Agent = AgentWith  # type: ignore[misc]
    slurm.ArraySpec = ArraySpecWith  # type: ignore[misc]
    if impb_args[:1] == ["serve"]:  # only then: a worker alone loads no server code
        from server import local_workers

        local_workers.IMPB = command
    return impb(impb_args)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
