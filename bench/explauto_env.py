"""explauto 1.4.0 in a virtual environment of its own, made on first use under ``.bench/``.

explauto is a reference to measure against, never a dependency of impb-lab: it targets old
Python and numpy, so it gets its own venv (git-ignored, beside the repository's code) and a few
mechanical patches that let it import on Python 3.11 (``collections.abc`` names, and numpy's
removed ``np.float``/``np.int``/``np.bool`` aliases). ``python()`` returns that venv's
interpreter, creating and patching it the first time (about a minute; PyPI must be reachable).
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VENV = ROOT / ".bench" / "explauto-1.4.0"
PACKAGES = ["explauto==1.4.0", "numpy<2", "scipy", "scikit-learn", "matplotlib<3.9"]
_ABC = re.compile(r"collections\.(MutableMapping|Mapping|Iterable|Sequence)\b")
_ALIASES = re.compile(r"np\.(float|int|bool)\b")


def _patch(package: Path) -> None:
    """Rewrite the names Python 3.10+ and numpy 1.24+ removed, in place (idempotent)."""
    for source in package.rglob("*.py"):
        text = source.read_text()
        new = _ABC.sub(r"collections.abc.\1", text)
        new = _ALIASES.sub(r"\1", new)
        if "collections.abc." in new:
            new = re.sub(
                r"^import collections$", "import collections, collections.abc", new, flags=re.M
            )
        if new != text:
            source.write_text(new)


def python() -> Path:
    """The explauto venv's interpreter, installed and patched if it is not there yet."""
    interpreter = VENV / "bin" / "python"
    stamp = VENV / ".patched"
    if stamp.exists():
        return interpreter
    if not interpreter.exists():
        subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
    pip = [str(interpreter), "-m", "pip", "install", "-q"]
    subprocess.run([*pip, "setuptools<58", "wheel"], check=True)
    subprocess.run([*pip, "--no-build-isolation", *PACKAGES], check=True)
    site = subprocess.run(
        [str(interpreter), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    _patch(Path(site) / "explauto")
    subprocess.run([str(interpreter), "-c", "import explauto"], check=True)
    stamp.touch()
    return interpreter


if __name__ == "__main__":
    print(python())
