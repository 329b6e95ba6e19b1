"""The pusher's speed figures (README, "Speed"): ``python -m impb_pusher.bench``.

Three figures, each on one core: MuJoCo's own ``mj_step`` on the model (the physics alone), the
physics steps per second inside ``Pusher.execute`` (with the primitives' references, the PD
servos and the records: what a run pays), and the wall time of a whole IM-PB run of
``--iterations`` (25,000 by default, the paper's length) through ``worker.runner.run``.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from impb_pusher.engine import Pusher
from worker.runner import run
from worker.settings import RunSettings

__all__ = ["main", "physics_steps_per_second", "run_seconds", "world_steps_per_second"]


def physics_steps_per_second(steps: int = 20_000) -> float:
    world = Pusher()
    data = mujoco.MjData(world.model)
    start = time.perf_counter()
    mujoco.mj_step(world.model, data, nstep=steps)
    return steps / (time.perf_counter() - start)


def world_steps_per_second(policies: int = 400, seed: int = 0) -> float:
    """Random policies of 1 to 5 primitives, as the learners' random strategy draws them."""
    world = Pusher()
    rng = np.random.default_rng(seed)
    sizes = rng.integers(1, 6, policies)
    batch = [rng.uniform(-1.0, 1.0, (int(n), 4)) for n in sizes]
    start = time.perf_counter()
    for policy in batch:
        world.execute(policy)
    elapsed = time.perf_counter() - start
    return float(sizes.sum()) * world.config.steps_per_primitive / elapsed


def run_seconds(iterations: int, algorithm: str = "IM-PB", seed: int = 0) -> float:
    settings = RunSettings.model_validate(
        {
            "algorithm": algorithm,
            "world_name": "pusher",
            "seed": seed,
            "iterations": iterations,
            "evaluation": {"early": [0], "every": iterations, "analysis_goals": 0},
        }
    )
    start = time.perf_counter()
    run(settings)
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m impb_pusher.bench", description=__doc__)
    parser.add_argument("--iterations", type=int, default=25_000, help="the IM-PB run's length")
    args = parser.parse_args(argv)
    if args.iterations < 1:
        parser.error("--iterations must be at least 1")
    print(f"mujoco {mujoco.__version__}")
    print(f"mj_step alone: {physics_steps_per_second():,.0f} physics steps/s")
    print(f"inside Pusher.execute: {world_steps_per_second():,.0f} physics steps/s")
    seconds = run_seconds(args.iterations)
    print(
        f"IM-PB, {args.iterations:,} iterations, one core: {seconds:,.0f} s "
        f"({args.iterations / seconds:,.0f} iterations/s)"
    )


if __name__ == "__main__":
    main()
