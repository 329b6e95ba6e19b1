"""A git worktree of a reference commit, for benchmarks that time old code beside the new.

``checkout(commit)`` returns ``.bench/ref-<commit>`` (git-ignored), made with ``git worktree add
--detach`` the first time and reused after: the reference is real code from the repository's
history, run with the current venv, so both sides share the interpreter and the libraries and
differ only in impb-lab's own code. ``import_worker(root)`` makes ``worker`` import from such a
tree (first on ``sys.path``, ahead of the editable install) and checks that it did.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = "47337ee"  # the commit the speed targets are ratios to


def checkout(commit: str = REFERENCE) -> Path:
    """The worktree of ``commit`` under ``.bench/``, created if absent, checked to be at it."""
    tree = ROOT / ".bench" / f"ref-{commit}"
    git = ["git", "-C", str(ROOT)]
    want = subprocess.run(
        [*git, "rev-parse", "--verify", f"{commit}^{{commit}}"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    if not (tree / ".git").exists():
        tree.parent.mkdir(exist_ok=True)
        # --force: also when a deleted copy is still registered (no prune: the repository's
        # other worktrees are not this benchmark's to tidy)
        subprocess.run(
            [*git, "worktree", "add", "--force", "--detach", str(tree), want],
            check=True,
            capture_output=True,
        )
    head = subprocess.run(
        ["git", "-C", str(tree), "rev-parse", "HEAD"], check=True, capture_output=True, text=True
    ).stdout.strip()
    if head != want:
        raise RuntimeError(f"{tree} is at {head[:12]}, not {commit}: remove it to remake it")
    return tree


def import_worker(root: Path) -> ModuleType:
    """``worker`` imported from ``root`` (raises if another copy was found first)."""
    sys.path.insert(0, str(root))
    import worker

    where = Path(worker.__file__ or "").resolve()
    if not where.is_relative_to(root.resolve()):
        raise RuntimeError(f"worker imported from {where}, not from {root}")
    return worker
