"""Reference lubrication controller: a state machine on a caller-supplied clock.

A request (the rising edge of the detector's ``/friction_modifier/request``,
or a call of the ``/friction_modifier/apply`` service) starts an
application; the friction modifier then counts as *on the rail* for
``apply_duration_s``, after which it has been consumed by the passing
wheels and the state returns to off. Over-application lowers the
wheel/rail adhesion, so the controller also refuses:

- a request while an application is running (``'busy'``),
- a request less than ``lockout_s`` after the end of the last application
  (``'lockout'``),
- more than ``max_per_hour`` applications in any 3600 s (``'max_per_hour'``).

Times are seconds of any monotonic clock passed in by the caller; nothing
here reads the wall clock. No ROS imports.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from squeal_ros.validation import ParameterError, check_fields, check_real, spec

__all__ = ['Application', 'Lubricator', 'LubricatorConfig']

_HOUR_S = 3600.0


@dataclass(frozen=True)
class LubricatorConfig:
    """Timing of the reference controller.

    Attributes:
        apply_duration_s: time the modifier is on the rail after a request, s.
        lockout_s: minimum time from the end of an application to the next start, s.
        max_per_hour: most applications started in any 3600 s.
    """

    apply_duration_s: float = spec(30.0, 'time the friction modifier stays on the rail after a request', 's',
                                   0.0, 3600.0, lo_open=True)
    lockout_s: float = spec(10.0, 'minimum time from the end of an application to the next', 's', 0.0, 3600.0)
    max_per_hour: int = spec(20, 'most applications in any 3600 s', '', 1, 3600)

    def __post_init__(self) -> None:
        check_fields(self, 'lubricator')


@dataclass(frozen=True)
class Application:
    """Outcome of a request.

    Attributes:
        accepted: an application was started.
        reason: why it was or was not (``'applied'``, ``'busy'``, ``'lockout'``, ``'max_per_hour'``)
            followed by the numbers.
        start_s: start time of the application, s (None when refused).
    """

    accepted: bool
    reason: str
    start_s: float | None = None


class Lubricator:
    """The controller's state machine.

    Args:
        config: the :class:`LubricatorConfig`.
    """

    def __init__(self, config: LubricatorConfig | None = None) -> None:
        self.config = config if config is not None else LubricatorConfig()
        if not isinstance(self.config, LubricatorConfig):
            raise ParameterError('config', type(config).__name__, 'a LubricatorConfig')
        self._starts: deque[float] = deque()
        self._active_until: float | None = None
        self._last_end: float | None = None
        self._last_request = False
        self.applications = 0
        self.refusals = 0

    def active(self, now_s: float) -> bool:
        """True while the modifier is on the rail at ``now_s``."""
        if self._active_until is not None and now_s >= self._active_until:
            self._last_end = self._active_until
            self._active_until = None
        return self._active_until is not None

    def remaining_s(self, now_s: float) -> float:
        """Time left of the running application, s (0 when off)."""
        if not self.active(now_s) or self._active_until is None:   # active() first: it ends an expired one
            return 0.0
        return max(0.0, self._active_until - now_s)

    def apply(self, now_s: float) -> Application:
        """Start an application at ``now_s`` unless busy, locked out or over the hourly limit."""
        cfg = self.config
        t = check_real('now_s', now_s, unit='s')
        if self.active(t):
            self.refusals += 1
            return Application(False, f'busy: applying, {self.remaining_s(t):.1f} s left')
        if self._last_end is not None and t - self._last_end < cfg.lockout_s:
            self.refusals += 1
            return Application(False, f'lockout: last application ended {t - self._last_end:.1f} s ago '
                                      f'< {cfg.lockout_s:g} s')
        while self._starts and t - self._starts[0] >= _HOUR_S:
            self._starts.popleft()
        if len(self._starts) >= cfg.max_per_hour:
            self.refusals += 1
            return Application(False, f'max_per_hour: {len(self._starts)} applications in the last hour '
                                      f'>= {cfg.max_per_hour}')
        self._starts.append(t)
        self._active_until = t + cfg.apply_duration_s
        self.applications += 1
        return Application(True, f'applied for {cfg.apply_duration_s:g} s', t)

    def request(self, now_s: float, requested: bool) -> Application | None:
        """Feed the request flag; a rising edge (False/unknown -> True) calls :meth:`apply`.

        Returns the outcome on a rising edge, None otherwise.
        """
        rising = bool(requested) and not self._last_request
        self._last_request = bool(requested)
        return self.apply(now_s) if rising else None
