"""Evaluation of a run (docs/model.md, "The evaluation"): the benchmark grid, the incremental
evaluation curves, the policy-size analysis, and the figures drawn from them.

Everything here works on plain numpy arrays (outcomes and sizes per space), not on the learners'
memory class, so that it can be tested on hand-built data and reused on stored runs.
"""
