"""The worker's run log and the one-line reason of a failure."""

from __future__ import annotations

import logging
import warnings

import pytest
from pydantic import ValidationError

from worker.remote.agent import failure_text
from worker.remote.run_log import RunLog
from worker.settings import RunSettings


def test_run_log_collects_lines_and_warnings_and_keeps_its_tail() -> None:
    logger = logging.getLogger("impb.test.runlog")
    logger.setLevel(logging.INFO)
    with RunLog(max_chars=2000) as runlog:
        logger.info("first line")
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            warnings.warn("a warning the learner raised", stacklevel=1)
        for i in range(200):
            logger.info("line %d", i)
    logger.info("after the run: not in its log")
    text = runlog.text()
    assert len(text) <= 2000 + 40
    assert text.startswith("[") and "earlier lines dropped" in text.splitlines()[0]
    assert "line 199" in text and "first line" not in text
    assert "after the run" not in text
    with RunLog() as again, warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.warn("a warning the learner raised", stacklevel=1)
    assert "a warning the learner raised" in again.text()


def test_failure_text_names_a_settings_field_and_keeps_the_traceback() -> None:
    with pytest.raises(ValidationError) as info:
        RunSettings.model_validate({"algorithm": "IM-PB", "learner": {"gamma": -1}})
    kind, text = failure_text(info.value)
    first, _, rest = text.partition("\n\n")
    assert kind == "settings"
    assert first.startswith("settings rejected: learner.gamma: ")
    assert "Traceback (most recent call last):" in rest


def test_failure_text_of_an_error() -> None:
    try:
        raise RuntimeError("the arm left the table\nsecond line")
    except RuntimeError as exc:
        kind, text = failure_text(exc)
    assert kind == "error"
    # One line (``worker.errors.one_line``): the message's lines joined, and where it was raised.
    first = text.splitlines()[0]
    assert first.startswith("RuntimeError: the arm left the table second line (at test_run_log.py:")
    assert first.endswith(" in test_failure_text_of_an_error)")
    assert "Traceback (most recent call last):" in text
