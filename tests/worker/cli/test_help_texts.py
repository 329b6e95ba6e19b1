"""Every ``impb`` command's ``--help``, the server's commands and nested ones included, as a
terminal shows it: plain text, no reST double backquotes."""

from __future__ import annotations

import argparse
from collections.abc import Iterator

from worker.cli.main import build_parser


def parsers(parser: argparse.ArgumentParser) -> Iterator[argparse.ArgumentParser]:
    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                yield from parsers(sub)


def test_no_help_text_shows_rest_markup() -> None:
    every = list(parsers(build_parser()))
    assert {"sweep", "reproduce", "serve"} <= {p.prog.split()[-1] for p in every}
    for parser in every:
        text = parser.format_help()
        assert "``" not in text, f"{parser.prog}: {text}"
