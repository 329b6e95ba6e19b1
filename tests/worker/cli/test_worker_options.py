"""``impb worker`` and ``impb slurm``: every option with its default, type and help, as the
parsers in worker/cli/worker.py and worker/cli/slurm.py build them, and ``--help`` listing them
all (a real process)."""

from __future__ import annotations

import argparse
import subprocess
import sys
from typing import Any

import pytest

from worker.checkpoint import CHECKPOINT_COST_FACTOR, DEFAULT_CHECKPOINT_EVERY
from worker.cli import worker as worker_cli
from worker.cli.main import build_parser
from worker.remote import agent, slurm

ENV = ("IMPB_SERVER", "IMPB_TOKEN", "IMPB_TOKEN_FILE")

# flag -> (default, type's name, metavar, help)
WORKER_OPTIONS: dict[str, tuple[Any, str | None, str | None, str | None]] = {
    "--server": (None, None, None, "server URL ($IMPB_SERVER)"),
    "--token": (None, None, None, "API token ($IMPB_TOKEN)"),
    "--token-file": (
        None,
        None,
        None,
        "read the token from this file instead ($IMPB_TOKEN_FILE; `impb slurm` uses it)",
    ),
    "--checkpoint-every": (
        DEFAULT_CHECKPOINT_EVERY,
        "non_negative_int",
        "N",
        f"iterations between checkpoints (default {DEFAULT_CHECKPOINT_EVERY}; 0: none)",
    ),
    "--checkpoint-cost-factor": (
        CHECKPOINT_COST_FACTOR,
        "non_negative_float",
        "F",
        "a periodic checkpoint no sooner than F times the last one's cost after it "
        f"(default {CHECKPOINT_COST_FACTOR:g}; 0: at every --checkpoint-every)",
    ),
    "--max-runs": (None, "positive_int", None, "exit after this many runs"),
    "--idle-exit": (None, "float", "SECONDS", "exit after this long without a run"),
    "--name": (None, None, None, "worker name (default host-pid)"),
    "--batch-size": (500, "positive_int", None, "records per upload"),
    "--parent-pid": (
        None,
        "positive_int",
        None,
        "stop when this process ends, however it ends (impb serve sets it)",
    ),
}
SLURM_OPTIONS: dict[str, tuple[Any, str | None, str | None, str | None]] = {
    "--server": (None, None, None, "($IMPB_SERVER)"),
    "--token": (None, None, None, "an admin token ($IMPB_TOKEN)"),
    "--workers": (1, "positive_int", None, "array tasks (one worker each)"),
    "--partition": (None, None, None, None),
    "--time": (None, None, None, "time limit per task, Slurm syntax (1-00:00:00)"),
    "--cpus-per-task": (1, "positive_int", None, None),
    "--idle-exit": (600.0, "float", "SECONDS", "a worker exits when idle"),
    "--job-name": ("impb-workers", None, None, None),
    "--sbatch": (
        [],
        None,
        "LINE",
        "an extra #SBATCH line, e.g. --sbatch=--account=lab (repeatable)",
    ),
    "--checkpoint-every": (None, "positive_int", "N", None),
    "--state-dir": (None, None, None, f"token, script, logs ({slurm.DEFAULT_STATE_DIR})"),
    "--dry-run": (False, None, None, "print the script, submit nothing"),
    "--worker-args": ("", None, "ARGS", "more `impb worker` arguments (quoted)"),
    "--job": (None, None, None, "status: the array's job id (default: the last)"),
}


def _options(parser: argparse.ArgumentParser) -> dict[str, tuple[Any, ...]]:
    return {
        action.option_strings[-1]: (
            action.default,
            getattr(action.type, "__name__", None),
            action.metavar,
            action.help,
        )
        for action in parser._actions
        if action.option_strings and action.dest != "help"
    }


def _subcommand(name: str) -> argparse.ArgumentParser:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    parser: argparse.ArgumentParser = sub.choices[name]
    return parser


@pytest.fixture
def no_env(monkeypatch: pytest.MonkeyPatch) -> None:
    """The options' defaults read these variables when the parser is built."""
    for name in ENV:
        monkeypatch.delenv(name, raising=False)


def test_impb_worker_has_every_option_with_its_default_and_help(no_env: None) -> None:
    parser = _subcommand("worker")
    assert _options(parser) == WORKER_OPTIONS
    assert parser.get_default("func") is agent.run_from_args


def test_impb_slurm_has_every_option_with_its_default_and_help(no_env: None) -> None:
    parser = _subcommand("slurm")
    assert _options(parser) == SLURM_OPTIONS
    action = next(a for a in parser._actions if a.dest == "action")
    assert (action.choices, action.default, action.nargs) == (("submit", "status"), "submit", "?")
    assert parser.get_default("func") is slurm.run_from_args


def test_the_options_default_to_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("IMPB_SERVER", "http://127.0.0.1:9")
    monkeypatch.setenv("IMPB_TOKEN", "t")
    monkeypatch.setenv("IMPB_TOKEN_FILE", "/nonexistent/token")
    worker = _subcommand("worker").parse_args([])
    assert (worker.server, worker.token, worker.token_file) == (
        "http://127.0.0.1:9",
        "t",
        "/nonexistent/token",
    )
    array = _subcommand("slurm").parse_args([])
    assert (array.server, array.token) == ("http://127.0.0.1:9", "t")


@pytest.mark.parametrize(
    ("command", "options"), [("worker", WORKER_OPTIONS), ("slurm", SLURM_OPTIONS)]
)
def test_help_lists_every_option(command: str, options: dict[str, Any]) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "worker.cli", command, "--help"],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    ).stdout
    assert out.startswith(f"usage: impb {command} ")
    assert [flag for flag in options if flag not in out] == []


def test_impb_worker_alone_describes_itself_with_the_agent_s_first_line(
    no_env: None, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "200")  # argparse wraps at the terminal's width
    with pytest.raises(SystemExit) as exited:
        worker_cli.main(["--help"])
    assert exited.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: impb worker ")
    assert (agent.__doc__ or "").splitlines()[0] in out


def test_impb_worker_alone_needs_a_server_and_a_token(
    no_env: None, capsys: pytest.CaptureFixture[str]
) -> None:
    assert worker_cli.main([]) == 2
    assert "--server and --token" in capsys.readouterr().err
