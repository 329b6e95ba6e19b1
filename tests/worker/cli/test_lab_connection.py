"""``impb sweep`` and ``impb export`` without a token or a server say which option, which
variable, and where ``impb serve`` keeps the admin token, in one line, not a traceback."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

IMPB = [sys.executable, "-m", "worker.cli"]


def impb(args: list[str], env: dict[str, str], cwd: Path) -> subprocess.CompletedProcess[str]:
    clean = {k: v for k, v in os.environ.items() if k not in ("IMPB_SERVER", "IMPB_TOKEN")}
    return subprocess.run(
        [*IMPB, *args], capture_output=True, text=True, cwd=cwd, env={**clean, **env}, check=False
    )


@pytest.mark.parametrize("command", ["sweep", "export"])
def test_no_token_names_the_option_the_variable_and_the_file(command: str, tmp_path: Path):
    (tmp_path / "grid.json").write_text(json.dumps({"algorithms": ["IM-PB"], "seeds": 1}))
    args = ["sweep", "grid.json"] if command == "sweep" else ["export", "3", "--out", "x"]
    res = impb([*args, "--server", "http://127.0.0.1:9"], {}, tmp_path)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    line = res.stderr.strip()
    assert len(line.splitlines()) == 1
    assert line.startswith(f"impb {command}: error: no token")
    assert "--token" in line and "IMPB_TOKEN" in line and "data/token" in line
    assert "Lab(" not in line
    res = impb(args, {"IMPB_TOKEN": "t"}, tmp_path)  # and no server
    assert res.returncode == 2 and "--server" in res.stderr and "IMPB_SERVER" in res.stderr
    assert "Lab(" not in res.stderr
