"""The paper's four learners declared as plugins (``pyproject.toml``, entry points
``impb.learners``; docs/plugins.md): RandomPolicy, SAGG-RIAC, Random-PB and IM-PB.

Light by design: the server imports these for the learners' settings and what each reads; the
algorithms (``worker.learners.algorithms``, their numba kernels) are named by ``implementation``
and loaded by workers.
"""

from __future__ import annotations

from worker.learners.config import LearnerConfig, stored_section
from worker.learners.procedure_fields import procedure_record_fields
from worker.plugins.declarations import LearnerDeclaration

__all__ = ["ALGORITHMS", "IM_PB", "LEARNER_READS", "RANDOM_PB", "RANDOM_POLICY", "SAGG_RIAC"]

# The learner settings each algorithm reads, as data the server may import (it never imports
# the learners). Every algorithm keeps an episodic memory ranked by ``dn * gamma ** size``, draws
# random policies of up to ``max_random_size`` primitives and has its memory analysed up to
# ``max_policy_size``; the rest is what its strategies and interest model read
# (``worker/learners/algorithms.py``, ``strategies.py``, ``interest_model.py``). A grid's cells
# that differ only in settings an algorithm does not read are one run for that algorithm.
_COMMON = frozenset({"gamma", "max_random_size", "max_policy_size"})
_POLICY_OPTIMIZATION = frozenset(
    {"neighbours", "ridge", "local_noise", "distance_floor", "explore_base", "explore_slope"}
)
_INTEREST_MODEL = frozenset(
    {
        "progress",
        "interest_window",
        "split_threshold",
        "min_split_width",
        "p_mode1",
        "p_mode2",
        "p_mode3",
        "mode3_noise",
    }
)
# The procedures' shape (depth, arity) is read by both procedural learners; ``credit`` by the
# two with an interest model (its outcome points; IM-PB's procedural memory too).
_PROCEDURES = frozenset({"procedure_depth", "procedure_arity"})
LEARNER_READS: dict[str, frozenset[str]] = {
    "RandomPolicy": _COMMON,
    "Random-PB": _COMMON | _PROCEDURES | {"p_random_procedure"},
    "SAGG-RIAC": _COMMON | _POLICY_OPTIMIZATION | _INTEREST_MODEL | {"cost_policy", "credit"},
    "IM-PB": _COMMON
    | _POLICY_OPTIMIZATION
    | _INTEREST_MODEL
    | _PROCEDURES
    | {"cost_policy", "cost_procedure", "credit"},
}


def _declare(
    name: str, cls: str, label: str, strategies: tuple[str, ...], colour: str, order: int
) -> LearnerDeclaration:
    return LearnerDeclaration(
        name=name,
        version="1.0",
        label=label,
        settings=LearnerConfig,
        implementation=f"worker.learners.algorithms:{cls}",
        reads=LEARNER_READS[name],
        needs=frozenset({"sequences", "procedures"}) if "procedure" in strategies else frozenset(),
        strategies=strategies,
        record_fields_for=procedure_record_fields if "procedure" in strategies else None,
        colour=colour,
        stored=stored_section,
        order=order,
    )


RANDOM_POLICY = _declare(
    "RandomPolicy", "RandomPolicy", "Random policies", ("random",), "#495057", 0
)
SAGG_RIAC = _declare(
    "SAGG-RIAC", "SaggRiac", "SAGG-RIAC (Baranes & Oudeyer 2010)", ("policy",), "#2b8a3e", 1
)
RANDOM_PB = _declare(
    "Random-PB", "RandomPB", "Random procedure babbling", ("random", "procedure"), "#d9480f", 2
)
IM_PB = _declare(
    "IM-PB", "IMPB", "IM-PB (Duminy et al. 2018)", ("policy", "procedure"), "#1f5fbf", 3
)

ALGORITHMS: tuple[str, ...] = tuple(d.name for d in (RANDOM_POLICY, SAGG_RIAC, RANDOM_PB, IM_PB))
"""The paper's four learners, in the order its tables and figures list them."""
