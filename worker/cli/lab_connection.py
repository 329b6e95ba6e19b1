"""The ``Lab`` of a command that talks to a server (``impb sweep``, ``impb export``), refused in
the command's own words: ``Lab``'s messages name its Python arguments, a command's user needs
its options, the variables and the file the token is kept in."""

from __future__ import annotations

import argparse
import os

from worker.errors import CliError
from worker.remote.lab import Lab, LabError

TOKEN_FILE = "data/token"
"""Where ``impb serve`` (``./dev serve``) keeps its admin token: ``token`` in its data
directory, ``./data`` unless ``--data-dir`` or ``IMPB_DATA_DIR`` say otherwise."""


def open_lab(args: argparse.Namespace) -> Lab:
    """A ``Lab`` on ``--server``/``$IMPB_SERVER`` with ``--token``/``$IMPB_TOKEN``; a
    ``CliError`` saying which is missing and where to find it."""
    if not (args.server or os.environ.get("IMPB_SERVER")):
        raise CliError("no server: give --server URL or set IMPB_SERVER")
    if not (args.token or os.environ.get("IMPB_TOKEN")):
        raise CliError(
            "no token: give --token TOKEN or set IMPB_TOKEN; the server's admin token is in "
            f"its data directory's token file ({TOKEN_FILE} for `impb serve` started here: "
            f"--token $(cat {TOKEN_FILE}))"
        )
    try:
        return Lab(args.server, args.token)
    except LabError as exc:
        raise CliError(str(exc)) from None
