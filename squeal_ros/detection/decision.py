"""Friction-modifier application decision: a plain state machine on stream time.

The detector feeds one observation per analysed frame: whether tonal squeal
is present, whether it matches a predicted tone, whether the site is active
(a train passing), and whether the input is valid and unclipped. Two rules
ask for an application of friction modifier:

- ``duration``: the relevant squeal (matched squeal, or by ``policy =
  'any_tonal'`` any tonal squeal) lasts ``min_duration_s``; absences shorter
  than ``bridge_gap_s`` do not break it. Hysteresis: after a request the rule
  re-arms only when the squeal has been absent for ``release_s``.
- ``recurrence``: the relevant squeal occurred on at least N of the last M
  trains. A train is a pass-by: an interval of activity ended by a quiet gap
  of ``train_gap_s``, or the interval between explicit :meth:`train_start`
  and :meth:`train_end` calls. Hysteresis: after a request the rule re-arms
  when fewer than N of the last M trains squealed.

Limits, since over-application lowers the wheel/rail adhesion: at least
``min_interval_s`` between requests and at most ``max_per_hour`` in any
3600 s. No request while the input is invalid, clipped or stale (the
injected clock runs more than ``stale_after_s`` ahead of the observed
stream time). A rule that is due but blocked gives one :class:`Suppression`
per cause and stays due, so that it is granted once the cause is gone.

All times are stream seconds passed in by the caller (or read from the
injected clock); nothing here reads the wall clock.
"""
from __future__ import annotations

from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from squeal_ros.validation import ParameterError, check_fields, check_int, spec

__all__ = ['POLICIES', 'SEGMENTATIONS', 'DecisionConfig', 'FrictionModifierDecision', 'Request', 'Suppression']

#: Which squeal counts: only squeal matched to a predicted tone, or any tonal squeal.
POLICIES = ('matched', 'any_tonal')
#: How trains are delimited.
SEGMENTATIONS = ('activity', 'explicit')

_HOUR_S = 3600.0


@dataclass(frozen=True)
class DecisionConfig:
    """Parameters of the friction-modifier decision (times in s).

    Attributes:
        policy: ``'matched'`` or ``'any_tonal'``.
        use_duration: enable the duration rule.
        min_duration_s: squeal duration that asks for an application, s.
        bridge_gap_s: absences up to this long do not end a squeal run, s.
        release_s: absence that re-arms the duration rule after a request, s.
        use_recurrence: enable the N-of-M-trains rule.
        recurrence_n, recurrence_m: N and M of the recurrence rule.
        segmentation: ``'activity'`` (quiet gaps) or ``'explicit'`` (caller's
            :meth:`FrictionModifierDecision.train_start` / ``train_end``).
        train_gap_s: quiet time that ends a train (activity segmentation), s.
        min_interval_s: minimum time between two requests, s.
        max_per_hour: maximum number of requests in any 3600 s.
        stale_after_s: input older than this (clock minus stream time) is stale, s.
        min_match_confidence: with policy ``'matched'``, squeal counts only while
            its match confidence (:mod:`squeal_ros.detection.matching`) is at least
            this, [0, 1]. 0.4: through the Doppler window (factor 0.7: a live
            track before its glide shows) a tone counts if it is at least about
            a seventh as likely as the most likely one (0.7 (1 + p/p_max)/2 >= 0.4);
            once the glide gives its source frequency, any predicted tone counts
            within a third of its uncertainty (least likely: 0.5 exp(-z^2/2) >= 0.4).
    """

    policy: str = spec('matched', 'which squeal asks for friction modifier: matched or any_tonal', choices=POLICIES)
    use_duration: bool = spec(True, 'request when the squeal lasts min_duration_s')
    min_duration_s: float = spec(2.0, 'squeal duration that requests an application', 's', 0.0, 3600.0)
    bridge_gap_s: float = spec(0.5, 'absences up to this long do not end a squeal run', 's', 0.0, 60.0)
    release_s: float = spec(5.0, 'squeal absence that re-arms the request (hysteresis)', 's', 0.0, 3600.0)
    use_recurrence: bool = spec(True, 'also request when squeal recurs on recurrence_n of the last recurrence_m '
                                      'trains')
    recurrence_n: int = spec(3, 'N of the N-of-M-trains rule (<= recurrence_m)', '', 1, 100)
    recurrence_m: int = spec(5, 'M of the N-of-M-trains rule', '', 1, 100)
    segmentation: str = spec('activity', 'how trains are delimited: activity (quiet gaps) or explicit',
                             choices=SEGMENTATIONS)
    train_gap_s: float = spec(10.0, 'quiet time that ends a train', 's', 0.0, 3600.0, lo_open=True)
    min_interval_s: float = spec(120.0, 'minimum time between two requests', 's', 0.0, 86400.0)
    max_per_hour: int = spec(10, 'most requests in any 3600 s', '', 1, 3600)
    stale_after_s: float = spec(2.0, 'audio that waited longer than this in the queue cannot cause a request', 's',
                                0.0, 3600.0, lo_open=True)
    min_match_confidence: float = spec(0.4, "with policy matched, squeal counts only from this match confidence "
                                            "(detection/matching.py)", '', 0.0, 1.0)

    def __post_init__(self) -> None:
        check_fields(self, 'decision')
        check_int('decision.recurrence_n', self.recurrence_n, 1, self.recurrence_m)


@dataclass(frozen=True)
class Request:
    """A request to apply friction modifier.

    Attributes:
        time_s: stream time of the request, s.
        rule: ``'duration'`` or ``'recurrence'``.
        reason: one-line human-readable reason.
        fields: machine-readable reason (rule, policy, thresholds, measured
            values, frequencies), JSON-serialisable.
    """

    time_s: float
    rule: str
    reason: str
    fields: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON form: time_s, rule, reason and the fields."""
        return {'time_s': self.time_s, 'rule': self.rule, 'reason': self.reason, **dict(self.fields)}


@dataclass(frozen=True)
class Suppression:
    """A due request that was not granted.

    Attributes:
        time_s: stream time, s.
        rule: the rule that was due.
        cause: ``'invalid'``, ``'clipped'``, ``'stale'``, ``'min_interval'`` or ``'max_per_hour'``.
        reason: human-readable text naming the values and limits.
        fields: machine-readable details.
    """

    time_s: float
    rule: str
    cause: str
    reason: str
    fields: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {'time_s': self.time_s, 'rule': self.rule, 'cause': self.cause, 'reason': self.reason,
                **dict(self.fields)}


class FrictionModifierDecision:
    """The decision state machine.

    Args:
        config: the :class:`DecisionConfig`.
        clock: optional callable returning "now" in stream seconds (e.g. the
            node clock mapped to the audio stream); used only to judge staleness.
    """

    def __init__(self, config: DecisionConfig, clock: Callable[[], float] | None = None) -> None:
        if not isinstance(config, DecisionConfig):
            raise ParameterError('config', type(config).__name__, 'a DecisionConfig')
        self.config = config
        self._clock = clock
        self.reset()

    def reset(self) -> None:
        """Forget all history (requests, trains, runs)."""
        self._last_t: float | None = None
        self._run_start: float | None = None
        self._last_relevant: float | None = None
        self._detail: Mapping[str, Any] = {}
        self._duration_armed = True
        self._recurrence_armed = True
        self._train_open = False
        self._train_start = 0.0
        self._train_last_active = 0.0
        self._train_squeal = False
        self._trains: deque[bool] = deque(maxlen=self.config.recurrence_m)
        self._requests: list[Request] = []
        self._last_suppression: dict[str, str] = {}
        self._inputs_ok = True
        self._blocker: str | None = None

    # --- read-only state ----------------------------------------------------
    @property
    def requests(self) -> tuple[Request, ...]:
        """All granted requests so far."""
        return tuple(self._requests)

    @property
    def trains(self) -> tuple[bool, ...]:
        """Squeal flag of the last M closed trains, oldest first."""
        return tuple(self._trains)

    @property
    def run_duration_s(self) -> float:
        """Length of the current relevant squeal run, s (0 when none)."""
        if self._run_start is None or self._last_relevant is None:
            return 0.0
        return self._last_relevant - self._run_start

    @property
    def state(self) -> str:
        """``'inhibited'``, ``'latched'`` (request made, waiting for release), ``'squeal'`` or ``'idle'``."""
        if not self._inputs_ok:
            return 'inhibited'
        if not self._duration_armed or not self._recurrence_armed:
            return 'latched'
        return 'squeal' if self.run_duration_s > 0.0 else 'idle'

    def is_stale(self, now_s: float | None = None) -> bool:
        """True when the latest observation is older than ``stale_after_s`` at ``now_s`` (or the clock)."""
        now = now_s if now_s is not None else (self._clock() if self._clock is not None else None)
        if now is None:
            return False
        if self._last_t is None:
            return True
        return now - self._last_t > self.config.stale_after_s

    # --- explicit train boundaries -----------------------------------------
    def train_start(self, time_s: float) -> None:
        """Start a train (explicit segmentation); an open train is closed first."""
        if self._train_open:
            self._close_train()
        self._train_open = True
        self._train_start = self._train_last_active = float(time_s)
        self._train_squeal = False

    def train_end(self, time_s: float) -> tuple[list[Request], list[Suppression]]:
        """End the current train (explicit segmentation) and apply the recurrence rule now."""
        if self._train_open:
            self._train_last_active = float(time_s)
            self._close_train()
        return self._evaluate(float(time_s))

    def _close_train(self) -> None:
        self._trains.append(self._train_squeal)
        self._train_open = False
        self._train_squeal = False

    # --- observations ---------------------------------------------------------
    def observe(self, time_s: float, *, squeal: bool, matched: bool = False, activity: bool = False,
                valid: bool = True, clipped: bool = False, detail: Mapping[str, Any] | None = None,
                match_confidence: float = 1.0) -> tuple[list[Request], list[Suppression]]:
        """Feed one observation (one analysed frame) and return new requests and suppressions.

        Args:
            time_s: stream time of the observation, s (non-decreasing).
            squeal: tonal squeal present (a confirmed tone).
            matched: the squeal matches a predicted tone.
            match_confidence: confidence of that match, [0, 1] (policy ``'matched'``
                counts it only from ``min_match_confidence`` on).
            activity: the site is active (e.g. level above the train threshold).
            valid: the input block was valid.
            clipped: the input block was clipped.
            detail: machine-readable facts on the squeal (frequency_hz,
                matched_frequency_hz, label, ...) copied into the reason.
        """
        cfg = self.config
        t = float(time_s)
        if self._last_t is not None and t < self._last_t:
            valid = False  # time ran backwards: this observation cannot be placed
        else:
            self._last_t = t
        stale = self.is_stale() if self._clock is not None else False
        self._inputs_ok = valid and not clipped and not stale
        self._blocker = 'invalid' if not valid else 'clipped' if clipped else 'stale' if stale else None
        if not valid:
            # A refused block carries no spectrum: it counts neither as squeal nor as silence.
            return self._evaluate(t)
        # A clipped block still shows the squeal (clipping means it is loud) but its levels are
        # wrong: it counts as evidence and blocks the request until the clipping stops.
        relevant = self.counts(squeal, matched, match_confidence)
        if relevant:
            if self._last_relevant is None or t - self._last_relevant > cfg.bridge_gap_s:
                self._run_start = t
            self._last_relevant = t
            if detail:
                self._detail = dict(detail)
        elif self._last_relevant is not None:
            absent = t - self._last_relevant
            if absent > cfg.bridge_gap_s:
                self._run_start = None
            if absent >= cfg.release_s:
                self._duration_armed = True
        if cfg.segmentation == 'activity':
            if activity or squeal:
                if not self._train_open:
                    self._train_open = True
                    self._train_start = t
                    self._train_squeal = False
                self._train_last_active = t
            elif self._train_open and t - self._train_last_active >= cfg.train_gap_s:
                self._close_train()
        if self._train_open and relevant:
            self._train_squeal = True
        return self._evaluate(t)

    def counts(self, squeal: bool, matched: bool = False, match_confidence: float = 1.0) -> bool:
        """Whether an observation's squeal is the one the rules count (policy ``'matched'``: matched
        with at least ``min_match_confidence``; ``'any_tonal'``: any); only its ``detail`` is kept."""
        if self.config.policy == 'matched':
            return bool(matched and match_confidence >= self.config.min_match_confidence)
        return bool(squeal)

    def finish(self, time_s: float) -> tuple[list[Request], list[Suppression]]:
        """End of the stream: close the open train and evaluate once more."""
        if self._train_open:
            self._close_train()
        return self._evaluate(float(time_s))

    # --- rules ------------------------------------------------------------------
    def _squeal_trains(self) -> int:
        return sum(self._trains)

    def _evaluate(self, t: float) -> tuple[list[Request], list[Suppression]]:
        # Runs every frame: the run's length is taken only where the duration rule can be due.
        cfg = self.config
        k = self._squeal_trains()
        if k < cfg.recurrence_n:
            self._recurrence_armed = True
        duration_due = (cfg.use_duration and self._duration_armed and self._run_start is not None
                        and self._last_relevant == t and self.run_duration_s >= cfg.min_duration_s)
        recurrence_due = cfg.use_recurrence and self._recurrence_armed and k >= cfg.recurrence_n
        if not (duration_due or recurrence_due):
            if self._last_suppression:
                self._last_suppression.clear()
            return [], []
        due = []
        run = self.run_duration_s
        cause, why = self._blocked(t)
        if cause is not None and all(self._last_suppression.get(rule) == cause for rule, is_due in
                                     (('duration', duration_due), ('recurrence', recurrence_due)) if is_due):
            # Still blocked by the same cause: every due rule was reported suppressed already, and a
            # held squeal lands here every frame until the block ends (no reason text to build).
            return [], []
        if duration_due:
            squeal = 'matched squeal' if cfg.policy == 'matched' else 'tonal squeal'
            text = f'{squeal}{_describe(self._detail)} lasted {run:.2f} s >= {cfg.min_duration_s:.2f} s'
            due.append(('duration', text, {'duration_s': round(run, 4), 'min_duration_s': cfg.min_duration_s}))
        if recurrence_due:
            text = (f'squeal on {k} of the last {len(self._trains)} trains '
                    f'(rule: {cfg.recurrence_n} of {cfg.recurrence_m})')
            due.append(('recurrence', text, {'trains_with_squeal': k, 'trains_considered': len(self._trains),
                                             'recurrence_n': cfg.recurrence_n, 'recurrence_m': cfg.recurrence_m}))
        base = {'policy': cfg.policy, **{key: v for key, v in self._detail.items()}}
        if cause is not None:
            sups = []
            for rule, text, fields in due:
                if self._last_suppression.get(rule) != cause:
                    self._last_suppression[rule] = cause
                    sups.append(Suppression(t, rule, cause, f'{text}, but {why}',
                                            {'rule': rule, **base, **fields}))
            return [], sups
        self._last_suppression.clear()
        rule, text, fields = due[0]
        others = [d[0] for d in due[1:]]
        request = Request(t, rule, text, {'rule': rule, **base, **fields, 'also_due': others})
        self._requests.append(request)
        # One application answers every rule that was due.
        for r in [rule] + others:
            if r == 'duration':
                self._duration_armed = False
            else:
                self._recurrence_armed = False
        return [request], []

    def _blocked(self, t: float) -> tuple[str | None, str]:
        cfg = self.config
        blocker = self._blocker
        if blocker == 'invalid':
            return blocker, 'the input is invalid'
        if blocker == 'clipped':
            return blocker, 'the input is clipped'
        if blocker == 'stale':
            return blocker, f'the input is stale (older than {cfg.stale_after_s:g} s)'
        if self._requests:
            since = t - self._requests[-1].time_s
            if since < cfg.min_interval_s:
                return 'min_interval', f'the last request was {since:.1f} s ago < min interval {cfg.min_interval_s:g} s'
        recent = sum(1 for r in self._requests if t - r.time_s < _HOUR_S)
        if recent >= cfg.max_per_hour:
            return 'max_per_hour', f'{recent} requests in the last hour >= max {cfg.max_per_hour}'
        return None, ''


def _describe(detail: Mapping[str, Any]) -> str:
    parts = []
    if detail.get('frequency_hz') is not None:
        parts.append(f' at {detail["frequency_hz"]:.1f} Hz')
    if detail.get('matched_frequency_hz') is not None:
        label = f', {detail["label"]}' if detail.get('label') else ''
        parts.append(f' (predicted {detail["matched_frequency_hz"]:.1f} Hz{label})')
    return ''.join(parts)
