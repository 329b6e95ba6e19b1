"""The rate a run reports leaves out its warm-up (the kernels' compilation in its first
iteration, a resumed run's replay), so its ETA is the time its iterations take: measured on a
clock the test moves by hand."""

from __future__ import annotations

import pytest

from worker.rate_clock import RateClock, eta_seconds, format_seconds


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_the_warm_up_is_not_in_the_rate() -> None:
    clock = Clock()
    rate = RateClock(clock)
    assert not rate.marked and rate.rate(0) == 0.0  # no rate before the mark: unknown
    clock.now = 30.0  # the first iteration compiled the kernels for 30 s
    rate.mark(1)
    assert rate.rate(1) == 0.0  # nothing measured yet
    clock.now = 32.0  # then 200 iterations in 2 s
    assert rate.rate(201) == pytest.approx(100.0)
    # Counted from the start, the same run would say under 7 it/s and an ETA 15 times too long.
    assert eta_seconds(201, 1001, rate.rate(201)) == pytest.approx(8.0)


def test_eta_is_unknown_without_a_rate_or_nothing_left() -> None:
    assert eta_seconds(10, 100, 0.0) is None
    assert eta_seconds(100, 100, 50.0) is None
    assert eta_seconds(0, 100, 50.0) == pytest.approx(2.0)


@pytest.mark.parametrize(
    ("seconds", "text"), [(0.4, "0s"), (42, "42s"), (804, "13m 24s"), (7500, "2h 05m")]
)
def test_seconds_read_at_a_glance(seconds: float, text: str) -> None:
    assert format_seconds(seconds) == text
