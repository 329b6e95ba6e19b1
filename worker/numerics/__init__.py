"""Arithmetic whose bits do not depend on the CPU: elementary functions and the small linear
algebra of the learners, written out in a fixed order and compiled (docs/determinism.md); and
the sample standard deviation every summary of runs reports (``sample_std``)."""
