"""Everything a compute node needs: the world, the learners, the evaluation, the runner and the
HTTP client of the server's worker API. Nothing here imports ``server``.

``from worker import Lab`` is the notebook client's public name (``worker/remote/lab.py``),
loaded on first use so a compute node never pays for it.
"""

from typing import Any

__version__ = "0.1.0"
__all__ = ["Lab", "__version__"]


def __getattr__(name: str) -> Any:
    if name == "Lab":
        from worker.remote.lab import Lab

        return Lab
    raise AttributeError(f"module 'worker' has no attribute {name!r}")
