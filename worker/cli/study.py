"""``impb study DIR``: the sensitivity study's report from an experiment ``impb export`` wrote."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from worker.errors import CliError


def _main(args: argparse.Namespace) -> int:
    from worker.experiment.study import grid_of, load, report, to_markdown
    from worker.experiment.study_design import DesignError
    from worker.experiment.study_figures import write_final_error_map, write_study_curves

    directory = Path(args.directory)
    if not (directory / "experiment.json").exists() or not (directory / "runs").is_dir():
        raise CliError(f"{directory}: not an exported experiment (impb export writes one)")
    try:
        rep = report(directory)
    except DesignError as exc:
        raise CliError(f"{directory}: {exc}") from None
    (directory / "study.json").write_text(json.dumps(rep, indent=1, default=str))
    (directory / "study.md").write_text(to_markdown(rep))
    runs = load(directory, list(grid_of(directory)))
    write_study_curves(directory / "figures" / "study_curves.svg", runs)
    write_final_error_map(directory / "figures" / "study_final_errors.svg", rep["final"])
    print(to_markdown(rep))
    return 0


def register(sub: Any) -> None:
    p = sub.add_parser("study", help="the sensitivity study's tables and figures from an export")
    p.add_argument("directory", help="a directory written by impb export")
    p.set_defaults(func=_main)
