"""The one exception the conformance checks raise."""

from __future__ import annotations


class ConformanceError(AssertionError):
    """A plugin breaks the plugin contract; the message names the plugin, the check and what it
    found, so that a failing test of a plugin's author says what to fix.

    An ``AssertionError`` so that pytest shows it as a failed assertion of the author's test."""

    def __init__(self, plugin: str, check: str, message: str) -> None:
        super().__init__(f"{plugin}: {check}: {message}")
        self.plugin = plugin
        self.check = check
