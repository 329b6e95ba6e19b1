"""The number options of every ``impb`` command, parsed by the real ``impb`` parser (the server's
commands included, through their entry point): 0 where it has a meaning, at least 1 for a count,
and a refusal that names the option."""

from __future__ import annotations

import subprocess
import sys

import pytest

from worker.cli.main import build_parser

OUT = ["--out", "unused"]

# (command line, option, value parsed): 0 is a valid value of each.
ZERO_IS_VALID = [
    (["run", "--seed", "0"], "seed", 0),
    (["reproduce", "--analysis-goals", "0", *OUT], "analysis_goals", 0),
    (["run", "--checkpoint-every", "0"], "checkpoint_every", 0),
    (["worker", "--checkpoint-every", "0"], "checkpoint_every", 0),
    (["demo", "--seed", "0"], "seed", 0),
    (["serve", "--workers", "0"], "workers", 0),
    (["serve", "--worker-restarts", "0"], "worker_restarts", 0),
]

# (command line, option named in the refusal): each must be at least 1.
ZERO_IS_REFUSED = [
    (["run", "--iterations", "0"], "--iterations"),
    (["reproduce", "--iterations", "0", *OUT], "--iterations"),
    (["reproduce", "--seeds", "0", *OUT], "--seeds"),
    (["reproduce", "--jobs", "0", *OUT], "--jobs"),
    (["sweep", "grid.json", "--jobs", "0"], "--jobs"),
    (["sweep", "grid.json", "--extend", "0"], "--extend"),
    (["worker", "--batch-size", "0"], "--batch-size"),
    (["worker", "--max-runs", "0"], "--max-runs"),
    (["slurm", "--workers", "0"], "--workers"),
    (["slurm", "--cpus-per-task", "0"], "--cpus-per-task"),
    (["demo", "--policies", "0"], "--policies"),
    (["export", "0", *OUT], "experiment"),
]

# (command line, option): a negative value is refused where 0 is valid.
NEGATIVE_IS_REFUSED = [
    (["run", "--seed", "-1"], "--seed"),
    (["reproduce", "--analysis-goals", "-5", *OUT], "--analysis-goals"),
    (["serve", "--workers", "-1"], "--workers"),
    (["serve", "--port", "-1"], "--port"),
]


@pytest.mark.parametrize(("argv", "dest", "value"), ZERO_IS_VALID)
def test_zero_is_accepted_where_it_has_a_meaning(argv: list[str], dest: str, value: int):
    assert getattr(build_parser().parse_args(argv), dest) == value


def _refusal(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(argv)
    assert exc.value.code == 2
    return capsys.readouterr().err


@pytest.mark.parametrize(("argv", "option"), ZERO_IS_REFUSED)
def test_zero_is_refused_for_a_count_naming_the_option(
    argv: list[str], option: str, capsys: pytest.CaptureFixture[str]
):
    err = _refusal(argv, capsys)
    assert f"argument {option}: must be at least 1, got 0" in err, err


@pytest.mark.parametrize(("argv", "option"), NEGATIVE_IS_REFUSED)
def test_a_negative_value_is_refused_naming_the_option(
    argv: list[str], option: str, capsys: pytest.CaptureFixture[str]
):
    err = _refusal(argv, capsys)
    assert f"argument {option}: must not be negative, got -" in err, err


def test_a_word_is_refused_as_a_whole_number(capsys: pytest.CaptureFixture[str]):
    err = _refusal(["reproduce", "--seeds", "five", *OUT], capsys)
    assert "argument --seeds: expected a whole number, got 'five'" in err, err


def test_the_command_exits_2_before_doing_anything(tmp_path):
    """The real command: ``impb reproduce --jobs 0`` refuses at once and writes nothing."""
    out = tmp_path / "out"
    res = subprocess.run(
        [sys.executable, "-m", "worker.cli", "reproduce", "--jobs", "0", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert res.returncode == 2
    assert "argument --jobs: must be at least 1, got 0" in res.stderr
    assert not out.exists()
