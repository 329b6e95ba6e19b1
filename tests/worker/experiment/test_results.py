"""A result directory written before ``learner.progress`` existed is read back as the ``memory``
run it was, by every reader (``read_run``, ``read_settings``, ``impb run --resume``), while a
new request without the key gets the default.

``settings_before_progress.json`` is a ``settings.json`` such a run wrote (SAGG-RIAC, seed 2,
of the published experiment, as ``impb reproduce`` left it), kept as it was.
"""

from __future__ import annotations

import json
from pathlib import Path

from tests.helpers.golden import recorded as _recorded
from worker.cli.main import main
from worker.experiment.results import read_log, read_run, read_settings
from worker.learners.config import LearnerConfig
from worker.settings import RunSettings

OLD = Path(__file__).with_name("settings_before_progress.json")


def old_dir(tmp_path: Path, **changes: object) -> Path:
    data = json.loads(OLD.read_text())
    assert "progress" not in data["learner"]  # the file predates the setting
    data.update(changes)
    directory = tmp_path / "old-run"
    directory.mkdir()
    (directory / "settings.json").write_text(json.dumps(data, indent=1))
    return directory


def test_an_old_result_dir_reads_back_as_memory(tmp_path: Path) -> None:
    directory = old_dir(tmp_path)
    read = read_run(directory)
    assert read["settings"]["learner"]["progress"] == "memory"
    written = json.loads(OLD.read_text())
    assert {k: v for k, v in read["settings"]["learner"].items() if k != "progress"} == written[
        "learner"
    ]
    settings = read_settings(directory)
    assert settings.learner.progress == "memory"
    # ... and it was analysed at its gamma alone: no further reading is claimed for it.
    assert settings.evaluation.analysis_gammas == ()
    assert read["settings"]["evaluation"]["analysis_gammas"] == []
    dumped = settings.model_dump(
        mode="json", exclude={"learner": {"progress"}, "evaluation": {"analysis_gammas"}}
    )
    assert dumped == written


def test_new_settings_without_the_key_get_the_default(tmp_path: Path) -> None:
    data = json.loads(OLD.read_text())
    assert RunSettings.model_validate(data).learner.progress == "sgim-acts"
    assert LearnerConfig().progress == "sgim-acts"
    directory = tmp_path / "new"
    directory.mkdir()
    (directory / "settings.json").write_text(
        json.dumps(RunSettings(algorithm="IM-PB").model_dump())
    )
    assert read_settings(directory).learner.progress == "sgim-acts"
    assert read_run(directory)["settings"]["learner"]["progress"] == "sgim-acts"


def test_resuming_an_old_run_dir_runs_memory_bit_for_bit(tmp_path: Path, capsys) -> None:
    """An old run stopped early (no checkpoint left) resumes from scratch as the memory run it
    was: its log is the golden ``memory`` one, not the default measure's."""
    directory = old_dir(tmp_path, seed=0, iterations=600)
    assert main(["run", "--resume", str(directory)]) == 0
    log = read_log(directory).digest()
    assert log == _recorded("memory")["SAGG-RIAC-seed0-600"]["log"]
    assert log != _recorded("sgim-acts")["SAGG-RIAC-seed0-600"]["log"]
    saved = json.loads((directory / "settings.json").read_text())
    assert saved["learner"]["progress"] == "memory"  # rewritten with the measure named
    capsys.readouterr()
