"""A real single-node Slurm for these tests: the one `./dev test` started (``$SLURM_CONF``), or
one started here by ``tests/slurm/cluster.sh`` (installing slurm-wlm and munge when absent) and
stopped at the end. The tests skip, saying why, only where Slurm cannot be installed."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
SCRIPT = HERE / "cluster.sh"


def _answers(conf: str) -> bool:
    if shutil.which("sinfo") is None:
        return False
    res = subprocess.run(
        ["sinfo", "-h", "-o", "%T"],
        env={**os.environ, "SLURM_CONF": conf},
        capture_output=True,
        text=True,
        timeout=20,
        check=False,
    )
    return res.returncode == 0 and any(s in res.stdout for s in ("idle", "mix", "alloc"))


@pytest.fixture(scope="session")
def slurm_conf() -> Iterator[str]:
    """The ``slurm.conf`` of a cluster that answers; exported as ``$SLURM_CONF``."""
    conf = os.environ.get("SLURM_CONF")
    if conf and _answers(conf):
        yield conf
        return
    state = Path(tempfile.mkdtemp(prefix="impb-slurm-"))
    res = subprocess.run(
        ["bash", str(SCRIPT), "start", str(state)],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    if res.returncode == 3:
        pytest.skip(f"Slurm cannot be installed here: {res.stderr.strip()}")
    if res.returncode != 0:
        raise RuntimeError(f"tests/slurm/cluster.sh start failed:\n{res.stdout}\n{res.stderr}")
    conf = str(state / "slurm.conf")
    previous = os.environ.get("SLURM_CONF")
    os.environ["SLURM_CONF"] = conf
    try:
        yield conf
    finally:
        subprocess.run(["bash", str(SCRIPT), "stop", str(state)], timeout=120, check=False)
        shutil.rmtree(state, ignore_errors=True)
        if previous is None:
            os.environ.pop("SLURM_CONF", None)
        else:
            os.environ["SLURM_CONF"] = previous
