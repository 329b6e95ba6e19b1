"""``impb slurm``'s options: a Slurm job array of workers for a server, or its status
(``worker.remote.slurm``, which reads the parsed options in ``run_from_args``)."""

from __future__ import annotations

import argparse
import os

from worker.cli.arguments import positive_int
from worker.remote import slurm
from worker.remote.slurm import DEFAULT_STATE_DIR


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("slurm", help="submit a Slurm job array of workers, or show its status")
    p.add_argument("action", nargs="?", choices=("submit", "status"), default="submit")
    p.add_argument("--server", default=os.environ.get("IMPB_SERVER"), help="($IMPB_SERVER)")
    p.add_argument(
        "--token", default=os.environ.get("IMPB_TOKEN"), help="an admin token ($IMPB_TOKEN)"
    )
    p.add_argument("--workers", type=positive_int, default=1, help="array tasks (one worker each)")
    p.add_argument("--partition", default=None)
    p.add_argument("--time", default=None, help="time limit per task, Slurm syntax (1-00:00:00)")
    p.add_argument("--cpus-per-task", type=positive_int, default=1)
    p.add_argument(
        "--idle-exit", type=float, default=600.0, metavar="SECONDS", help="a worker exits when idle"
    )
    p.add_argument("--job-name", default="impb-workers")
    p.add_argument(
        "--sbatch",
        action="append",
        default=[],
        metavar="LINE",
        help="an extra #SBATCH line, e.g. --sbatch=--account=lab (repeatable)",
    )
    p.add_argument("--checkpoint-every", type=positive_int, default=None, metavar="N")
    p.add_argument("--state-dir", default=None, help=f"token, script, logs ({DEFAULT_STATE_DIR})")
    p.add_argument("--dry-run", action="store_true", help="print the script, submit nothing")
    p.add_argument(
        "--worker-args", default="", metavar="ARGS", help="more `impb worker` arguments (quoted)"
    )
    p.add_argument("--job", default=None, help="status: the array's job id (default: the last)")
    p.set_defaults(func=slurm.run_from_args)
