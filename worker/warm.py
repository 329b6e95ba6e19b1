"""The worker's one warm-up: compile (or load from numba's cache) every compiled kernel of the
worker once, e.g. at install time (``./dev``), so that the many processes started next (workers,
tests, runs in parallel) load the kernels instead of each compiling them.

Each kernel module keeps its own ``warm`` beside its code (it knows how its kernels are called);
this module only lists them. The server's own kernel (``server.stores.episode_ndjson.warm``) is
warmed by the server's side: this package never imports the server.
"""

from __future__ import annotations

from collections.abc import Callable

from worker.evaluation import cell_search, weighted_search
from worker.learners import attained, entry_starts, interest_tree, memory_append, regression
from worker.learners.nn import build, index
from worker.world import world

WARM_UPS: tuple[Callable[[], None], ...] = (
    world.warm,  # kinematics, contacts and the elementary functions they call
    build.warm,  # the nearest-neighbour index's k-d tree build
    index.warm,  # its searches, through the index
    memory_append.warm,  # the episodic memory's writes
    entry_starts.warm,  # and its entries' starts' reader
    interest_tree.warm,  # the interest model's region trees
    regression.warm,  # the local linear regression and its solvers
    attained.warm,  # a goal's attained distance
    weighted_search.warm,  # the policy-size analysis' tree
    cell_search.warm,  # and its search, a grid cell of goals at a time
)


def warm() -> None:
    """Run every warm-up above."""
    for warm_up in WARM_UPS:
        warm_up()


if __name__ == "__main__":
    warm()
