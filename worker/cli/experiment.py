"""``impb run`` and ``impb reproduce``: runs on this machine, no server needed."""

from __future__ import annotations

import argparse
import json
import os
import shlex
import signal
import sys
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from worker.cli.arguments import add_checkpoint_options, non_negative_int, positive_int
from worker.errors import CliError
from worker.learners.declarations import ALGORITHMS as PAPER_ALGORITHMS
from worker.plugins import registry
from worker.settings import DEFAULT_WORLD, RunSettings, algorithms

PAPER_SEEDS = 5  # the paper's runs per algorithm


def _error(message: str) -> CliError:
    return CliError(message)


def validation_message(exc: ValidationError) -> str:
    """The first pydantic error as one line that names the field."""
    first = exc.errors()[0]
    where = ".".join(str(p) for p in first["loc"]) or "settings"
    more = f" (and {exc.error_count() - 1} more)" if exc.error_count() > 1 else ""
    return f"{where}: {first['msg']}{more}"


def settings_from(args: argparse.Namespace, base: dict[str, Any] | None = None) -> RunSettings:
    """RunSettings from a config file's data and the command line (flags win)."""
    data = dict(base or {})
    for key, field in (
        ("algorithm", "algorithm"),
        ("seed", "seed"),
        ("iterations", "iterations"),
        ("world", "world_name"),
    ):
        value = getattr(args, key, None)
        if value is not None:
            data[field] = value
    try:
        return RunSettings.model_validate(data)
    except ValidationError as exc:
        raise _error(validation_message(exc)) from None


def read_config(path: str | None) -> dict[str, Any]:
    if path is None:
        return {}
    try:
        data = json.loads(Path(path).read_text())
    except OSError as exc:
        raise _error(f"--config {path}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise _error(f"--config {path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    if not isinstance(data, dict):
        raise _error(f"--config {path}: expected a JSON object of settings")
    return data


def _fresh_dir(path: str, force: bool) -> Path:
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise _error(f"--out {path}: exists and is not a directory")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise _error(f"--out {path}: directory is not empty (use --force to overwrite)")
    out.mkdir(parents=True, exist_ok=True)
    return out


class StopFlag:
    """First Ctrl-C asks the run to stop cleanly; a second one interrupts at once."""

    def __init__(self) -> None:
        self.stop = False
        self._previous: Any = None

    def __enter__(self) -> StopFlag:
        self._previous = signal.signal(signal.SIGINT, self._handle)
        self._previous_term = signal.signal(signal.SIGTERM, self._terminate)
        return self

    def __exit__(self, *exc: object) -> None:
        signal.signal(signal.SIGINT, self._previous)
        signal.signal(signal.SIGTERM, self._previous_term)

    def _terminate(self, signum: int, frame: object) -> None:
        self.stop = True  # SIGTERM (a batch system's preemption): stop, checkpoint, exit

    def _handle(self, signum: int, frame: object) -> None:
        if self.stop:
            raise KeyboardInterrupt
        self.stop = True
        print("\nstopping after this iteration (Ctrl-C again to abort)", file=sys.stderr)

    def __call__(self) -> bool:
        return self.stop


def _resume_command(out: Path) -> str:
    return f"impb run --resume {shlex.quote(str(out))}"


def cmd_run(args: argparse.Namespace) -> int:
    from worker.cli.progress import ProgressBar
    from worker.experiment.local_resume import LocalRun
    from worker.experiment.results import write_run

    if args.resume is not None:
        local = LocalRun.reopen(Path(args.resume))
        settings = local.settings
    else:
        if args.algorithm is None or args.out is None:
            raise _error("--algorithm and --out are needed (or --resume DIR)")
        settings = settings_from(args, read_config(args.config))
        local = LocalRun.create(_fresh_dir(args.out, args.force), settings)
    out = local.directory
    bar = ProgressBar(f"{settings.algorithm} seed {settings.seed}")
    try:
        with StopFlag() as stop:
            output, log = local.execute(
                on_progress=bar,
                should_stop=stop,
                analysis_workers=args.workers,
                checkpoint_every=args.checkpoint_every,
                checkpoint_cost_factor=args.checkpoint_cost_factor,
            )
    except KeyboardInterrupt:  # the second Ctrl-C: its last checkpoint is where it resumes
        bar.close()
        print(f"to continue it: {_resume_command(out)}", file=sys.stderr)
        raise
    bar.close()
    write_run(out, settings, output, log)
    if output.complete:
        local.finish()
    final = output.curves["global"][-1] if output.curves.get("global") else float("nan")
    state = "complete" if output.complete else "INCOMPLETE (stopped early)"
    print(
        f"{state}: {output.iterations_done} iterations in {output.seconds:.1f} s, "
        f"final global error {final:.4f}; results in {out}"
    )
    if not output.complete:
        print(f"to continue it: {_resume_command(out)}")
    return 0 if output.complete else 130


def cmd_reproduce(args: argparse.Namespace) -> int:
    from worker.experiment.reproduce import reproduce

    unknown = [a for a in args.algorithms if a not in algorithms()]
    if unknown:
        raise _error(
            f"--algorithms: unknown {unknown[0]!r} (choose from {', '.join(algorithms())})"
        )
    base = read_config(args.config)
    base["iterations"] = args.iterations
    evaluation = dict(base.get("evaluation", {}))
    evaluation["analysis_goals"] = args.analysis_goals
    base["evaluation"] = evaluation
    try:
        RunSettings.model_validate({**base, "algorithm": "IM-PB"})
    except ValidationError as exc:
        raise _error(validation_message(exc)) from None
    if args.summary_only:
        out = Path(args.out)
        if not (out / "runs").is_dir():
            raise _error(f"--out {args.out}: holds no runs to summarize")
    else:
        out = _fresh_dir(args.out, args.force)
    reproduce(
        out,
        base=base,
        algorithms=args.algorithms,
        seeds=_seeds(args, out),
        jobs=args.jobs,
        analyse=args.analyse,
        summary_only=args.summary_only,
    )
    return 0


def _seeds(args: argparse.Namespace, out: Path) -> list[int]:
    """``--seeds N`` as seeds 0..N-1; without it, for ``--summary-only``, the seeds the
    directory's ``experiment.json`` (``impb export``) or earlier ``summary.json`` records, else
    the paper's five."""
    if args.seeds is not None:
        return list(range(args.seeds))
    if args.summary_only:
        for name in ("experiment.json", "summary.json"):
            path = out / name
            try:
                seeds = json.loads(path.read_text()).get("seeds") if path.exists() else None
            except (OSError, ValueError, AttributeError):
                raise _error(f"{path}: not a JSON object with the experiment's seeds") from None
            if isinstance(seeds, list) and seeds and all(isinstance(s, int) for s in seeds):
                return seeds
    return list(range(PAPER_SEEDS))


def _threads(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value == 0 or value < -1:
        raise argparse.ArgumentTypeError(f"must be -1 (all cores) or at least 1, got {value}")
    return value


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    r = sub.add_parser("run", help="one run on this machine, results in a directory")
    r.add_argument(
        "--algorithm",
        choices=algorithms(),
        help="an installed learner (impb plugins lists them); required unless --resume",
    )
    r.add_argument(
        "--world",
        choices=list(registry.worlds()),
        metavar="NAME",
        help=f"an installed world: {', '.join(registry.worlds())} (default {DEFAULT_WORLD})",
    )
    r.add_argument("--seed", type=non_negative_int, default=0)
    r.add_argument("--iterations", type=positive_int, default=None, help="default 25000")
    r.add_argument("--config", help="JSON file of settings (learner, world, evaluation)")
    r.add_argument("--out", help="result directory (required unless --resume)")
    r.add_argument(
        "--resume",
        metavar="DIR",
        help="continue the stopped or killed run in DIR from its last checkpoint",
    )
    add_checkpoint_options(r)
    r.add_argument("--force", action="store_true", help="write into a non-empty --out")
    r.add_argument(
        "--workers", type=_threads, default=1, help="threads for the analysis (-1: all cores)"
    )
    r.set_defaults(func=cmd_run)

    p = sub.add_parser("reproduce", help="the paper's experiment: 4 algorithms x seeds")
    p.add_argument("--iterations", type=positive_int, default=25_000)
    p.add_argument(
        "--seeds",
        type=positive_int,
        default=None,
        help=f"seeds 0..N-1 (default {PAPER_SEEDS}; with --summary-only, the seeds of the "
        "directory's experiment.json or summary.json)",
    )
    p.add_argument("--jobs", type=positive_int, default=os.cpu_count() or 1)
    # The paper's four by default, whatever other learners are installed (any installed one
    # may be named).
    p.add_argument(
        "--algorithms",
        nargs="+",
        default=list(PAPER_ALGORITHMS),
        metavar="NAME",
        help=f"default: the paper's {' '.join(PAPER_ALGORITHMS)}",
    )
    p.add_argument("--analysis-goals", type=non_negative_int, default=1_000_000)
    p.add_argument(
        "--analyse",
        choices=("IM-PB", "all", "none"),
        default="IM-PB",
        help="which runs get the policy-size analysis (the paper shows IM-PB's)",
    )
    p.add_argument("--config", help="JSON file of shared settings")
    p.add_argument("--out", required=True)
    p.add_argument("--force", action="store_true")
    p.add_argument(
        "--summary-only", action="store_true", help="summarize the runs already in --out again"
    )
    p.set_defaults(func=cmd_reproduce)
