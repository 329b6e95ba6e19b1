"""The arm world's declaration: the paper's 3-joint arm registered as a plugin like any other
(``pyproject.toml``, entry point ``impb.worlds``: ``arm``; docs/plugins.md).

Light by design: the server imports it for the arm's settings, shapes and benchmark; the engine
(``worker.world.world``, its numba kernels) is named by ``implementation`` and loaded by workers.
"""

from __future__ import annotations

import numpy as np

from worker.plugins.declarations import PolicySpace, WorldDeclaration, WorldShape
from worker.world.benchmark import benchmark_points
from worker.world.config import WorldConfig
from worker.world.spaces import outcome_spaces

__all__ = ["ARM", "MAX_POLICY_SIZE", "arm_shape"]

MAX_POLICY_SIZE = 100
"""The longest policy the arm executes: the bound of the learners' ``max_policy_size``."""


def _parameters(config: WorldConfig) -> tuple[str, ...]:
    """Per joint, its forcing-term weights then its goal angle; then the primitive's height."""
    per_joint = [f"w{b}" for b in range(config.n_basis)] + ["g"]
    return tuple(f"j{j}.{p}" for j in range(config.n_joints) for p in per_joint) + ("z",)


def arm_shape(config: WorldConfig) -> WorldShape:
    names = _parameters(config)
    policy = PolicySpace(names, (-1.0,) * len(names), (1.0,) * len(names), MAX_POLICY_SIZE)
    return WorldShape(policy, outcome_spaces(config))


def _benchmark(config: WorldConfig) -> tuple[np.ndarray, ...]:
    return benchmark_points(outcome_spaces(config))


ARM = WorldDeclaration(
    name="arm",
    version="1.0",
    label="3-joint arm (IM-PB, IRC 2018)",
    description="The paper's planar arm with a pen, a floor, two joysticks and a video-game "
    "character: six interrelated outcome spaces (docs/model.md, 'The world').",
    settings=WorldConfig,
    shape=arm_shape,
    benchmark=_benchmark,
    implementation="worker.world.world:World",
    cpu_independent=True,
    features=frozenset({"sequences", "procedures"}),
    analysis_spaces=(0, 1, 2),
    view="worker.world:view/arm-view.js",
    claims="worker.evaluation.claims:check_claims",
    engine_modules=(
        "worker.world.world",
        "worker.world.contacts",
        "worker.world.kinematics",
        "worker.world.dmp",
    ),
    order=0,
)
