"""The log of one run's attempt, as the worker sends it to the server (``PUT .../log``).

A logging handler on the root logger while the run executes collects the worker's own lines,
the warnings (``logging.captureWarnings``) and the traceback of a failure, keeping the last
``max_chars`` characters so that a chatty run cannot grow the worker's memory; the server keeps a
tail of its own size (``Settings.run_log_bytes``).
"""

from __future__ import annotations

import logging
import threading
from collections import deque

FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"


class RunLog(logging.Handler):
    """Lines logged while attached; ``version`` grows with each line so a sender knows when
    there is something new."""

    def __init__(self, max_chars: int = 256 * 1024, level: int = logging.INFO) -> None:
        super().__init__(level)
        self.max_chars = max_chars
        self.setFormatter(logging.Formatter(FORMAT))
        self._lines: deque[str] = deque()
        self._chars = 0
        self._lock_lines = threading.Lock()
        self.version = 0
        self.dropped = 0

    def emit(self, record: logging.LogRecord) -> None:
        try:
            line = self.format(record) + "\n"
        except Exception:  # a bad format string must not break the run
            self.handleError(record)
            return
        self.add(line)

    def add(self, line: str) -> None:
        with self._lock_lines:
            self._lines.append(line)
            self._chars += len(line)
            while self._chars > self.max_chars and len(self._lines) > 1:
                gone = self._lines.popleft()
                self._chars -= len(gone)
                self.dropped += 1
            self.version += 1

    def text(self) -> str:
        with self._lock_lines:
            head = f"[{self.dropped} earlier lines dropped]\n" if self.dropped else ""
            return head + "".join(self._lines)

    def __enter__(self) -> RunLog:
        logging.getLogger().addHandler(self)
        logging.captureWarnings(True)
        return self

    def __exit__(self, *exc: object) -> None:
        logging.captureWarnings(False)
        logging.getLogger().removeHandler(self)
