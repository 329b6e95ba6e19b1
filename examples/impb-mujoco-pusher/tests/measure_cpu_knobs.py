"""What the cross-CPU test's knobs (``tests/helpers/cpu_settings.py``: OpenBLAS kernels, NumPy's
and glibc's SIMD dispatch, the numba target) change in the pusher world, measured on this
machine: ``python examples/impb-mujoco-pusher/tests/measure_cpu_knobs.py`` from the lab's
checkout. Not a test (what a knob changes depends on the CPU, and the suite asserts nothing
CPU-dependent): the README's "Determinism" reports its output.

Each setting runs, in a child process, 300 random policies through the engine and a 150-iteration
IM-PB run in the world, and prints the digests of the outcomes and of the uploaded batches; a
setting whose digests differ from the default's changed the bits.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT))

from tests.helpers.cpu_settings import CONTROLLED, SETTINGS  # noqa: E402

CHILD = """
import hashlib, json, numpy as np
from impb_pusher.engine import Pusher
from worker.runner import run
from worker.settings import RunSettings
rng = np.random.default_rng(0)
world = Pusher()
h = hashlib.sha256()
for _ in range(300):
    h.update(world.execute(rng.uniform(-1, 1, (int(rng.integers(1, 6)), 4))).outcomes.tobytes())
settings = RunSettings.model_validate({"algorithm": "IM-PB", "world_name": "pusher", "seed": 0,
    "iterations": 150, "evaluation": {"early": [0], "every": 150, "analysis_goals": 100}})
batches = hashlib.sha256()
run(settings, on_batch=lambda b: batches.update(b.to_bytes()))
print(json.dumps({"world": h.hexdigest()[:16], "run": batches.hexdigest()[:16]}))
"""


def measure(extra: dict[str, str]) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in CONTROLLED}
    env.update(extra)
    env.update({"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"})
    done = subprocess.run(
        [sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True
    )
    result: dict[str, str] = json.loads(done.stdout.strip().splitlines()[-1])
    return result


def main() -> None:
    base = measure({})
    print(f"default: world {base['world']}, run {base['run']}")
    for name, extra in SETTINGS.items():
        if name == "default":
            continue
        got = measure(extra)
        changed = [k for k in ("world", "run") if got[k] != base[k]]
        print(f"{name}: {'changes ' + ' and '.join(changed) if changed else 'changes nothing'}")


if __name__ == "__main__":
    main()
