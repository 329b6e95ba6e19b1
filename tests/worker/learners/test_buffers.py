"""The buffers' process-wide memory settings (``return_freed_memory``)."""

from __future__ import annotations


def test_a_learner_process_gives_numpy_no_huge_page_advice() -> None:
    """``return_freed_memory`` (run by ``make_learner``) turns numpy's huge-page advice off:
    under it a large buffer's untouched capacity is made resident 2 MB at a time."""
    from numpy._core import multiarray

    from worker.learners.buffers import return_freed_memory

    return_freed_memory()
    assert not multiarray._get_madvise_hugepage()
