"""Age, rate, counts and last error of one input stream (no rclpy: times come from the caller)."""
from __future__ import annotations

import math
from collections import deque
from typing import Any

from squeal_ros.validation import check_real

__all__ = ['InputMonitor']


class InputMonitor:
    """Age, rate, counts and last error of one input stream.

    Args:
        name: input name used in diagnostics, e.g. ``'speed'``.
        timeout_s: a value older than this is stale, s.
        rate_window_s: window of the rate estimate, s.
    """

    def __init__(self, name: str, timeout_s: float, rate_window_s: float = 2.0) -> None:
        self.name = name
        self.timeout_s = check_real(f'{name}.timeout_s', timeout_s, 0.0, 3600.0, lo_open=True, unit='s')
        self.rate_window_s = rate_window_s
        self.value: Any = None
        self.last_good_s: float | None = None
        self.first_good_s: float | None = None
        self.last_seen_s: float | None = None
        self.received = 0
        self.rejected = 0
        self.last_error = ''
        self.last_error_s: float | None = None
        # Arrival times within the rate window; bounded by the window, so by rate x window.
        self._arrivals: deque[float] = deque(maxlen=100000)

    def _arrive(self, now_s: float) -> None:
        self.received += 1
        self.last_seen_s = now_s
        self._arrivals.append(now_s)
        while self._arrivals and now_s - self._arrivals[0] > self.rate_window_s:
            self._arrivals.popleft()

    def accept(self, now_s: float, value: Any) -> None:
        """A good value arrived at ``now_s``."""
        self._arrive(now_s)
        self.value = value
        self.last_good_s = now_s
        if self.first_good_s is None:
            self.first_good_s = now_s

    def reject(self, now_s: float, reason: str) -> None:
        """A bad value arrived: counted and remembered, the last good value is kept."""
        self._arrive(now_s)
        self.rejected += 1
        self.last_error = reason
        self.last_error_s = now_s

    def age_s(self, now_s: float) -> float:
        """Age of the last good value, s (inf when none yet)."""
        return math.inf if self.last_good_s is None else now_s - self.last_good_s

    def fresh(self, now_s: float) -> bool:
        """A good value younger than the timeout exists."""
        return self.age_s(now_s) <= self.timeout_s

    def rate_hz(self, now_s: float) -> float:
        """Messages per second over the rate window (good and bad), Hz."""
        while self._arrivals and now_s - self._arrivals[0] > self.rate_window_s:
            self._arrivals.popleft()
        return len(self._arrivals) / self.rate_window_s

    def recent_error(self, now_s: float, within_s: float) -> str:
        """The last error if it happened within ``within_s``, else ''."""
        if self.last_error_s is None or now_s - self.last_error_s > within_s:
            return ''
        return self.last_error

    def summary(self, now_s: float) -> dict[str, str]:
        """Key/values for diagnostics: age, rate, counts, last error."""
        age = self.age_s(now_s)
        return {
            f'{self.name} age [s]': 'never' if math.isinf(age) else f'{age:.3f}',
            f'{self.name} rate [Hz]': f'{self.rate_hz(now_s):.2f}',
            f'{self.name} received': str(self.received),
            f'{self.name} rejected': str(self.rejected),
            f'{self.name} last error': self.last_error or 'none',
        }
