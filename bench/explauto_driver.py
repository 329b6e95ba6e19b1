"""explauto's SAGG-RIAC timed in CPU seconds; run with explauto's own interpreter, never ours.

    .bench/explauto-1.4.0/bin/python bench/explauto_driver.py ITERATIONS [--seed 0]

explauto's goal babbling as its own agents loop it: the ``tree`` interest model (SAGG-RIAC's
region tree) samples a goal, the exact nearest-neighbour sensorimotor model inverts it, the
7-joint ``simple_arm`` executes it (kinematics only, one outcome space: cheaper per iteration
than impb-lab's arm world), and both models learn the outcome. Ten random motor commands first
give the inverse model something to invert (untimed). explauto draws from numpy's global
generator, which is seeded here so that runs repeat. Prints one JSON line: ``cpu``.
This file imports nothing from impb-lab: it runs in explauto's venv (``bench.explauto_env``).
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ["OMP_NUM_THREADS"] = "1"
os.environ["OPENBLAS_NUM_THREADS"] = "1"

import numpy as np
from explauto.environment import environments
from explauto.interest_model import interest_models
from explauto.sensorimotor_model import sensorimotor_models

BOOTSTRAP = 10


def run(iterations: int, seed: int) -> float:
    """CPU seconds of ``iterations`` goal-babbling steps after the bootstrap."""
    np.random.seed(seed)  # explauto has no generator argument: its global one, seeded
    env_cls, env_configs, _ = environments["simple_arm"]
    env = env_cls(**env_configs["default"])
    im_cls, im_configs = interest_models["tree"]
    sm_cls, sm_configs = sensorimotor_models["nearest_neighbor"]
    sm = sm_cls(env.conf, **sm_configs["exact"])
    im = im_cls(env.conf, env.conf.s_dims, **im_configs["default"])
    for m in env.random_motors(n=BOOTSTRAP):
        sm.update(m, env.update(m))
    cpu0 = time.process_time()
    for _ in range(iterations):
        goal = im.sample()
        m = sm.inverse_prediction(goal)
        s = env.update(m)
        sm.update(m, s)
        im.update(np.hstack((m, goal)), np.hstack((m, s)))
    return time.process_time() - cpu0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("iterations", type=int)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print(json.dumps({"cpu": run(args.iterations, args.seed)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
