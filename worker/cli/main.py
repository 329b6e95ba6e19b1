"""The ``impb`` command. Sub-commands of the worker side are defined here or in their module;
the server adds its own (``serve``, ``db``, ``token``) through the ``impb.commands`` entry-point
group, so this package never imports the server."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from importlib.metadata import entry_points

from worker.cli.arguments import non_negative_int, positive_int
from worker.errors import CliError


def _demo(args: argparse.Namespace) -> int:
    from worker.cli.demo import describe

    for line in describe(args.policies, args.seed, args.size):
        print(line)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="impb", description="impb-lab: intrinsically motivated procedure babbling, tracked."
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    demo = sub.add_parser("demo", help="execute a few random policies and print what they reach")
    demo.add_argument("--policies", type=positive_int, default=8)
    demo.add_argument("--seed", type=non_negative_int, default=0)
    demo.add_argument("--size", type=positive_int, default=3, help="primitives per policy")
    demo.set_defaults(func=_demo)
    _register_optional(sub)
    return parser


def _register_optional(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Sub-commands defined in their own modules, and those of the server's distribution
    (the ``impb.commands`` entry points): this package never imports the server itself."""
    from worker.cli.experiment import register as register_runs
    from worker.cli.export import register as register_export
    from worker.cli.plugins import register as register_plugins
    from worker.cli.slurm import register as register_slurm
    from worker.cli.study import register as register_study
    from worker.cli.sweep import register as register_sweep
    from worker.cli.worker import register as register_agent

    register_runs(sub)
    register_sweep(sub)
    register_export(sub)
    register_study(sub)
    register_agent(sub)
    register_slurm(sub)
    register_plugins(sub)
    for ep in entry_points(group="impb.commands"):
        ep.load()(sub)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except CliError as exc:
        print(f"impb {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"impb {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
