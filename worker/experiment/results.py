"""A run's result directory: what ``impb run`` writes and ``impb reproduce`` reads back.

Every file is an open format, documented here and in docs/service.md:

- ``settings.json``  the RunSettings (algorithm, seed, iterations, learner, world, evaluation);
                     read back, one without ``learner.progress`` (written before the setting
                     existed) means the ``memory`` measure it ran (``read_settings``);
- ``status.json``    ``{"complete", "iterations_done", "seconds", "version"}``; ``complete`` is
                     false for a run stopped early (Ctrl-C) and the other files then hold what
                     was done up to that point;
- ``episodes.npz``   the episode log in columns (worker.protocol.EpisodeBatch fields: iteration,
                     strategy, mode, goal_space, goal, exploration, proc_spaces, proc_subtasks,
                     sizes, and the flattened per-primitive ``policies`` and ``outcomes``);
- ``curves.json``    the evaluation curves ``{"iterations", "spaces": {name: [..]}, "global"}``;
- ``curves.csv``     the same as a table: iteration, global, Omega0..Omega5;
- ``analysis.json``  the policy-size histograms at ``learner.gamma``, further readings (gamma 1
                     by default) under ``readings`` (absent keys when no analysis was run);
- ``regions.json``   the interest model's final regions per space (empty for random learners).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

from worker import __version__
from worker.protocol import EpisodeBatch, stored_settings
from worker.runner import RunOutput
from worker.settings import RunSettings


def run_dir(out: Path, algorithm: str, seed: int) -> Path:
    """Where ``impb reproduce`` puts one run of its experiment directory."""
    return out / "runs" / f"{algorithm}-seed{seed}"


def write_run(directory: Path, settings: RunSettings, output: RunOutput, log: EpisodeBatch) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    # Removed first and written last: a status saying complete vouches for every other file,
    # even over an earlier run's directory (``--force``) or if a write below fails.
    (directory / "status.json").unlink(missing_ok=True)
    _write_json(directory / "settings.json", settings.model_dump(mode="json"))
    (directory / "episodes.npz").write_bytes(log.to_bytes())
    _write_json(directory / "curves.json", output.curves)
    write_curves_csv(directory / "curves.csv", output.curves)
    _write_json(directory / "analysis.json", output.analysis)
    _write_json(directory / "regions.json", output.regions)
    # Written last: a directory whose status says complete has every other file in place.
    _write_json(
        directory / "status.json",
        {
            "complete": output.complete,
            "iterations_done": output.iterations_done,
            "seconds": round(output.seconds, 3),
            "version": __version__,
        },
    )


def write_curves_csv(path: Path, curves: dict[str, Any]) -> None:
    names = list(curves.get("spaces", {}))
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["iteration", "global", *names])
        for k, it in enumerate(curves.get("iterations", [])):
            w.writerow([it, curves["global"][k], *(curves["spaces"][n][k] for n in names)])


def read_run(directory: Path) -> dict[str, Any]:
    """The JSON files of a run directory (not the episode log), keyed by file stem; the
    settings as the run meant them (``worker.protocol.stored_settings``)."""
    out: dict[str, Any] = {}
    for stem in ("settings", "status", "curves", "analysis", "regions"):
        path = directory / f"{stem}.json"
        out[stem] = json.loads(path.read_text()) if path.exists() else None
    out["settings"] = stored_settings(out["settings"])
    return out


def read_settings(directory: Path) -> RunSettings:
    """The ``RunSettings`` a run directory's ``settings.json`` records, as the run meant them
    (raises ``OSError``, ``ValueError`` or pydantic's ``ValidationError``)."""
    data = json.loads((directory / "settings.json").read_text())
    return RunSettings.model_validate(stored_settings(data))


def read_log(directory: Path) -> EpisodeBatch:
    return EpisodeBatch.from_bytes((directory / "episodes.npz").read_bytes())


def _write_json(path: Path, data: Any) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, sort_keys=False))
    tmp.replace(path)
