"""``impb worker``'s options: a worker process that claims and executes runs from a server
(``worker.remote.agent``, which reads the parsed options in ``run_from_args``)."""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

from worker.cli.arguments import add_checkpoint_options, positive_int
from worker.remote import agent


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--server", default=os.environ.get("IMPB_SERVER"), help="server URL ($IMPB_SERVER)"
    )
    p.add_argument("--token", default=os.environ.get("IMPB_TOKEN"), help="API token ($IMPB_TOKEN)")
    p.add_argument(
        "--token-file",
        default=os.environ.get("IMPB_TOKEN_FILE"),
        help="read the token from this file instead ($IMPB_TOKEN_FILE; `impb slurm` uses it)",
    )
    add_checkpoint_options(p)
    p.add_argument("--max-runs", type=positive_int, default=None, help="exit after this many runs")
    p.add_argument(
        "--idle-exit",
        type=float,
        default=None,
        metavar="SECONDS",
        help="exit after this long without a run",
    )
    p.add_argument("--name", default=None, help="worker name (default host-pid)")
    p.add_argument("--batch-size", type=positive_int, default=500, help="records per upload")
    p.add_argument(
        "--parent-pid",
        type=positive_int,
        default=None,
        help="stop when this process ends, however it ends (impb serve sets it)",
    )


def register(subparsers: Any) -> None:
    """Add ``impb worker`` to the ``impb`` command."""
    p = subparsers.add_parser("worker", help="claim and execute runs from a server")
    add_arguments(p)
    p.set_defaults(func=agent.run_from_args)


def main(argv: list[str] | None = None) -> int:
    """``impb worker`` alone, without the rest of the ``impb`` command."""
    doc = agent.__doc__ or ""
    parser = argparse.ArgumentParser(prog="impb worker", description=doc.splitlines()[0])
    add_arguments(parser)
    return agent.run_from_args(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
