"""``impb plugins``: the worlds and learners this machine can run (docs/plugins.md), with their
versions, and the entry points that failed to load (a broken plugin never stops the others)."""

from __future__ import annotations

import argparse
import json

from worker.plugins import registry


def lines() -> list[str]:
    """The listing ``impb plugins`` prints: worlds, then learners, then what did not load."""
    out = ["worlds:"]
    for name, w in registry.worlds().items():
        extra = f" [{', '.join(sorted(w.features))}]" if w.features else ""
        out.append(f"  {name} {w.version}: {w.label}{extra}")
    out.append("learners:")
    for name, lr in registry.learners().items():
        extra = f" (needs {', '.join(sorted(lr.needs))})" if lr.needs else ""
        out.append(f"  {name} {lr.version}: {lr.label}{extra}")
    broken = registry.broken()
    if broken:
        out.append("broken (not loaded):")
        out += [f"  {b}" for b in broken]
    return out


def cmd_plugins(args: argparse.Namespace) -> int:
    if args.json:
        print(json.dumps({**registry.installed(), "broken": registry.broken()}, indent=2))
    else:
        print("\n".join(lines()))
    return 1 if registry.broken() else 0


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "plugins",
        help="list the installed worlds and learners with their versions, and broken plugins",
        description="The worlds (impb.worlds) and learners (impb.learners) installed here; "
        "exits 1 when an entry point failed to load.",
    )
    p.add_argument("--json", action="store_true", help="as JSON: names, versions, broken")
    p.set_defaults(func=cmd_plugins)
