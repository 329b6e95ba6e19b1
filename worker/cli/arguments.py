"""The argparse types of every ``impb`` command's number options, in one place, so that a count
that must be at least 1 (``--iterations``, ``--seeds``, ``--jobs``) and a value where 0 has a
meaning (``--seed 0``, ``--analysis-goals 0``, ``--checkpoint-every 0``) are told apart the same
way everywhere. argparse puts the option's name before the message: ``argument --jobs: must be
at least 1, got 0``. The checkpoint options, which ``impb run`` and ``impb worker`` share, are
added by one function here too.
"""

from __future__ import annotations

import argparse

from worker.checkpoint import CHECKPOINT_COST_FACTOR, DEFAULT_CHECKPOINT_EVERY


def _whole_number(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None


def non_negative_int(text: str) -> int:
    """A whole number, 0 included (a seed, a count that may be zero)."""
    value = _whole_number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must not be negative, got {value}")
    return value


def non_negative_float(text: str) -> float:
    """A finite number, 0 included (a factor that may be zero)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value >= 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


def add_checkpoint_options(parser: argparse.ArgumentParser) -> None:
    """``--checkpoint-every`` and ``--checkpoint-cost-factor`` (the runner's checkpoint
    schedule, ``worker.runner``), the same for every command that runs a learner."""
    parser.add_argument(
        "--checkpoint-every",
        type=non_negative_int,
        default=DEFAULT_CHECKPOINT_EVERY,
        metavar="N",
        help=f"iterations between checkpoints (default {DEFAULT_CHECKPOINT_EVERY}; 0: none)",
    )
    parser.add_argument(
        "--checkpoint-cost-factor",
        type=non_negative_float,
        default=CHECKPOINT_COST_FACTOR,
        metavar="F",
        help="a periodic checkpoint no sooner than F times the last one's cost after it "
        f"(default {CHECKPOINT_COST_FACTOR:g}; 0: at every --checkpoint-every)",
    )


def positive_int(text: str) -> int:
    """A whole number of at least 1 (iterations, seeds, jobs, workers)."""
    value = _whole_number(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def plain_text(doc: str | None) -> str:
    """A module's docstring as a command's ``--help`` description: without the reST literal
    marks (double backquotes), which a terminal shows as they are."""
    return (doc or "").replace("``", "")
