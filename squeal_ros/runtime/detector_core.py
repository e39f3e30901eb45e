"""What the detector decides, without ROS: the analysis, the request latch, its release and withdrawal.

:class:`DetectorCore` wraps the detection library's
:class:`~squeal_ros.detection.detector.Detector` with the state a
friction-modifier controller sees: the request is *latched* (True) from a
request of the decision logic until the squeal is released (the decision is
back in ``idle`` or in a new ``squeal`` run after its hysteresis) or the
audio goes stale (withdrawn). Every change of the latch is returned as a
:class:`RequestChange`, so the detector node publishes them on the request
topic and the offline analysis records them in its result bag: live and
offline give the same request/release sequence for the same audio.

It also counts the input issues (by kind, with the last one and its time)
that the node reports in its diagnostics, and builds the rows of the
detections table. Times are seconds of the caller's clock (the node clock
live, stream time offline); nothing here reads a clock itself.
"""
from __future__ import annotations

import math
import threading
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.detection.audio import INVALIDATING, IssueKind
from squeal_ros.detection.decision import Request, Suppression
from squeal_ros.detection.detector import Detector, DetectorConfig, DetectorUpdate
from squeal_ros.detection.matching import PredictedTone
from squeal_ros.detection.tracking import Event
from squeal_ros.wire import DETECTION_COLUMNS

__all__ = ['RELEASED', 'STALE_AUDIO', 'CoreStep', 'DetectorCore', 'RequestChange', 'detection_rows']

#: Reason of a release by the decision logic (squeal absent for ``release_s``).
RELEASED = 'squeal released'
#: Reason of a withdrawal because the audio input went stale.
STALE_AUDIO = 'audio stale'


@dataclass(frozen=True)
class RequestChange:
    """One change of the friction-modifier request latch.

    Attributes:
        time_s: when, s of the caller's clock.
        requested: the new state (True: apply friction modifier).
        reason: why (the decision's reason for a request, :data:`RELEASED` or :data:`STALE_AUDIO` or the
            caller's reason for a withdrawal).
    """

    time_s: float
    requested: bool
    reason: str


@dataclass
class CoreStep:
    """What one block (or the end of the stream) gave.

    Attributes:
        update: the detection library's update.
        rows: rows of the detections table (:data:`~squeal_ros.wire.DETECTION_COLUMNS`) when the block
            completed analysis frames, else None.
        changes: changes of the request latch, in order.
    """

    update: DetectorUpdate
    rows: NDArray[np.float64] | None = None
    changes: list[RequestChange] = field(default_factory=list)

    @property
    def events(self) -> tuple[Event, ...]:
        return self.update.events

    @property
    def requests(self) -> tuple[Request, ...]:
        return self.update.requests

    @property
    def suppressed(self) -> tuple[Suppression, ...]:
        return self.update.suppressed


class DetectorCore:
    """The detector with its request latch and issue counts (see the module docstring).

    Args:
        config: the detector's parameters.
        clock: stream-time clock for the decision's staleness check (see
            :class:`~squeal_ros.detection.detector.Detector`); None offline.
    """

    def __init__(self, config: DetectorConfig, clock: Callable[[], float] | None = None) -> None:
        self.detector = Detector(config, clock=clock)
        self._lock = threading.Lock()  # the latch is changed by the analysis and by the staleness watch
        self.requested = False
        self.active = True
        self.requests = 0
        self.last_request = 'none'
        self.last_suppression = 'none'
        self.state = 'idle'
        self.events_closed = 0
        self.issues: Counter[str] = Counter()
        self.last_issue = ''
        self.last_issue_s = -math.inf
        self.history: list[RequestChange] = []

    @property
    def sample_rate_hz(self) -> float:
        return self.detector.sample_rate_hz

    def rebuild(self, config: DetectorConfig, clock: Callable[[], float] | None = None) -> None:
        """New detector parameters: the analysis restarts, the latch and the counts are kept."""
        tones = self.detector.predicted
        self.detector = Detector(config, clock=clock)
        self.detector.set_predicted(tones)

    def set_predicted(self, tones: Sequence[PredictedTone]) -> None:
        self.detector.set_predicted(tones)

    def set_speed(self, speed_m_s: float) -> None:
        self.detector.set_speed(speed_m_s)

    # --- the latch --------------------------------------------------------------------------
    def _change(self, now_s: float, requested: bool, reason: str) -> list[RequestChange]:
        with self._lock:
            if requested == self.requested and not requested:
                return []
            self.requested = requested
            change = RequestChange(now_s, requested, reason)
            self.history.append(change)
            return [change]

    def withdraw(self, now_s: float, reason: str) -> list[RequestChange]:
        """Withdraw a standing request (no change when none stands)."""
        return self._change(now_s, False, reason)

    def watch(self, now_s: float, audio_fresh: bool) -> list[RequestChange]:
        """Periodic check: a standing request is withdrawn when the audio is stale."""
        if self.requested and not audio_fresh:
            return self.withdraw(now_s, STALE_AUDIO)
        return []

    def set_active(self, now_s: float, active: bool, reason: str = 'deactivated') -> list[RequestChange]:
        """An inactive core analyses but never requests; deactivation withdraws a standing request."""
        self.active = active
        return [] if active else self.withdraw(now_s, reason)

    # --- issues ------------------------------------------------------------------------------
    def note_issue(self, now_s: float, kind: str, message: str) -> None:
        """Count an input issue and remember it as the last one."""
        self.issues[kind] += 1
        self.last_issue = f'{kind}: {message}'
        self.last_issue_s = now_s

    def _note_report(self, now_s: float, update: DetectorUpdate) -> None:
        report = update.report
        if report is None:
            return
        for issue in report.issues:
            if issue.kind == IssueKind.DC_OFFSET:
                self.issues[issue.kind.value] += 1   # counted, not news: the spectra ignore DC
                continue
            level = 'refused' if issue.kind in INVALIDATING and issue.kind != IssueKind.CLIPPING else 'flagged'
            self.note_issue(now_s, issue.kind.value, f'{level}: {issue.message}')

    # --- streaming -----------------------------------------------------------------------------
    def push(self, samples: ArrayLike, now_s: float, first_sample: int | None = None,
             stream_now_s: float | None = None) -> CoreStep:
        """Analyse one block that the caller's clock saw at ``now_s``.

        Args:
            samples: the block, input units.
            now_s: the caller's clock, s (the time of the latch changes and of the rows' start times).
            first_sample: the block's first sample in the stream numbering (gaps make jumps).
            stream_now_s: stream time of ``now_s``, s; default the end of the latest frame.
        """
        update = self.detector.push(samples, first_sample=first_sample)
        step = self._step(now_s, update)
        if update.frames:
            last = update.frames[-1]
            stream_now = last.time_s if stream_now_s is None else stream_now_s
            step.rows = detection_rows(update.open_tracks, last, stream_now, now_s)
        return step

    def finish(self, now_s: float) -> CoreStep:
        """End of the stream: the final events (and a release the decision gives then)."""
        return self._step(now_s, self.detector.finish())

    def _step(self, now_s: float, update: DetectorUpdate) -> CoreStep:
        self._note_report(now_s, update)
        self.events_closed += len(update.events)
        for s in update.suppressed:
            self.last_suppression = f'{s.cause}: {s.reason}'
        self.state = update.state
        step = CoreStep(update)
        if update.requests and self.active:
            self.requests += len(update.requests)
            self.last_request = update.requests[-1].reason
            step.changes = self._change(now_s, True, self.last_request)
        elif self.requested and update.state in ('idle', 'squeal'):
            step.changes = self._change(now_s, False, RELEASED)
        return step


def detection_rows(open_tracks: Sequence[Any], last_frame: Any | None, stream_now_s: float,
                   clock_now_s: float) -> NDArray[np.float64]:
    """Rows of the detections table: the confirmed tracks seen in the latest frame.

    Args:
        open_tracks: :class:`~squeal_ros.detection.detector.TrackState` items.
        last_frame: the latest :class:`~squeal_ros.detection.detector.FrameResult` (None: no rows).
        stream_now_s: stream time of ``clock_now_s``, s.
        clock_now_s: the publishing clock's now, s; ``start_time_s`` is expressed on this clock.

    Returns:
        (n, 5) array in :data:`~squeal_ros.wire.DETECTION_COLUMNS` order; the prominence is the
        latest frame's tone-to-noise ratio of the track's peak, NaN when not found.
    """
    if last_frame is None:
        return np.zeros((0, len(DETECTION_COLUMNS)))
    rows = []
    freqs = np.asarray(last_frame.tone_frequencies_hz)
    for tr in open_tracks:
        if not tr.confirmed or tr.last_s != last_frame.time_s:
            continue
        hit = np.flatnonzero(freqs == tr.frequency_hz)
        prominence = last_frame.tone_prominences_db[hit[0]] if hit.size else math.nan
        matched = math.nan if tr.matched_frequency_hz is None else tr.matched_frequency_hz
        rows.append((tr.frequency_hz, tr.level_db, prominence, matched, clock_now_s - (stream_now_s - tr.start_s)))
    return np.asarray(rows, dtype=np.float64).reshape(-1, len(DETECTION_COLUMNS))
