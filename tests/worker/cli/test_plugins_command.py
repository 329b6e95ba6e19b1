"""``impb plugins`` and ``impb run``'s plugin options, in a real ``impb`` process whose
``PYTHONPATH`` holds a test distribution's metadata (a world, a learner and a broken entry
point; ``tests.helpers.registered_plugins``), as an installed plugin package would."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from tests.helpers import registered_plugins as test_plugins
from worker.learners.declarations import ALGORITHMS
from worker.plugins import registry

ROOT = Path(__file__).resolve().parents[3]
IMPB = shutil.which("impb", path=str(Path(sys.executable).parent)) or "impb"


def _impb(*args: str, plugins: Path | None = None) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    if plugins is not None:
        # The distribution's metadata, and the repository for the module it names.
        paths = [str(plugins), str(ROOT), env.get("PYTHONPATH")]
        env["PYTHONPATH"] = os.pathsep.join(filter(None, paths))
    return subprocess.run(
        [IMPB, *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120
    )


def test_impb_plugins_lists_the_installed_worlds_and_learners_with_their_versions() -> None:
    out = _impb("plugins")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == "worlds:" and lines[1].startswith("  arm 1.0: ")
    learners = lines[lines.index("learners:") + 1 :]
    # The paper's four at 1.0, then any other installed learner (the example plugin, ./dev).
    assert [line.split()[0] for line in learners] == list(registry.learners())
    assert [line.split()[0] for line in learners][:4] == list(ALGORITHMS)
    assert all(line.split()[1] == "1.0:" for line in learners[:4])
    assert "broken" not in out.stdout


def test_impb_plugins_shows_a_new_plugin_and_a_broken_entry_point(tmp_path: Path) -> None:
    plugins = test_plugins.write_distribution(tmp_path, broken=True)
    out = _impb("plugins", plugins=plugins)
    assert out.returncode == 1  # an entry point failed to load
    assert f"  {test_plugins.WORLD_NAME} 0.3: A plane (test world)" in out.stdout
    assert f"  {test_plugins.LEARNER_NAME} 0.7: " in out.stdout
    broken = out.stdout.split("broken (not loaded):\n", 1)[1]
    assert "Missing" in broken and "no_such_module_x" in broken
    data = json.loads(_impb("plugins", "--json", plugins=plugins).stdout)
    assert list(data["worlds"]) == test_plugins.worlds_with_the_tests()
    assert data["worlds"]["arm"] == "1.0" and data["worlds"][test_plugins.WORLD_NAME] == "0.3"
    assert data["learners"][test_plugins.LEARNER_NAME] == "0.7"
    assert len(data["broken"]) == 1


def test_impb_run_takes_any_installed_learner_and_world(tmp_path: Path) -> None:
    plugins = test_plugins.write_distribution(tmp_path)
    usage = _impb("run", "--help", plugins=plugins).stdout
    assert test_plugins.LEARNER_NAME in usage and "--world NAME" in usage
    assert ", ".join(test_plugins.worlds_with_the_tests()) in usage
    refused = _impb("run", "--algorithm", "Nope", "--out", str(tmp_path / "o"), plugins=plugins)
    assert refused.returncode == 2
    assert all(name in refused.stderr for name in (*ALGORITHMS, test_plugins.LEARNER_NAME))
    world = _impb("run", "--world", "moon", "--algorithm", "IM-PB", plugins=plugins)
    assert world.returncode == 2 and f"'{test_plugins.WORLD_NAME}'" in world.stderr
    # The world reaches the settings: IM-PB is refused on a world without procedures.
    needs = _impb(
        "run",
        "--world",
        test_plugins.WORLD_NAME,
        "--algorithm",
        "IM-PB",
        "--out",
        str(tmp_path / "o"),
        plugins=plugins,
    )
    assert needs.returncode == 2 and "procedures" in needs.stderr, needs.stderr
