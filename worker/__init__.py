"""Everything a compute node needs: the world, the learners, the evaluation, the runner and the
HTTP client of the server's worker API. Nothing here imports ``server``."""

__version__ = "0.1.0"
