"""Bounded audio intake: numbering the samples of a stream that carries no sample counter."""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

from numpy.typing import NDArray

from squeal_ros.validation import check_fields, check_sample_rate, spec

__all__ = ['AudioBlock', 'AudioIntake', 'IntakeConfig']


@dataclass(frozen=True)
class AudioBlock:
    """One audio block taken from the intake.

    Attributes:
        samples: the samples (input units), 1-D float32 or float64.
        first_sample: stream index of the first sample (gaps and drops make jumps).
        arrival_s: arrival time, s of the caller's clock.
    """

    samples: NDArray[Any]
    first_sample: int
    arrival_s: float


@dataclass(frozen=True)
class IntakeConfig:
    """Bounds of the audio intake (the detector node's ``queue_blocks`` and ``gap_tolerance_s``)."""

    max_blocks: int = spec(32, 'audio blocks queued at most; the oldest is dropped beyond', '', 1, 10000)
    gap_tolerance_s: float = spec(0.25, 'an audio block later than the samples received explain by this is a gap',
                                  's', 0.0, 60.0, lo_open=True)

    def __post_init__(self) -> None:
        check_fields(self, 'intake')


_DEFAULT = IntakeConfig()


class AudioIntake:
    """Bounded queue of audio blocks with stream numbering from arrival times.

    Float32MultiArray carries no sample counter, so the intake numbers the
    samples itself: each block continues the previous one, unless the stream
    has lost time (a gap in the publisher's stream longer than
    ``gap_tolerance_s``), in which case the count jumps by the missing time.
    The detector sees the jump as a dropout and restarts its analysis there.
    The expected arrival is anchored on the earliest arrival seen
    (``origin = min(arrival - samples / fs)``) so that network jitter does
    not accumulate.

    A late block alone does not prove lost time: a subscriber that was not
    scheduled for a while (a busy executor, a loaded computer) receives the
    backlog late and then in a burst, with nothing missing. So a block later
    than ``gap_tolerance_s`` is held, with the blocks after it, until either
    one of them arrives on time again (a stall: no gap, the held blocks are
    numbered continuously) or ``gap_tolerance_s`` has passed with every
    block still late (lost time: the count jumps by the smallest lateness
    seen, before the first held block). A held block therefore waits at most
    ``gap_tolerance_s`` (plus the caller's polling period when the stream
    stops: :meth:`take` with ``now_s`` releases it), and at most
    ``max_blocks`` blocks are held. A pause followed by a burst faster than
    real time that makes up for it (a backlog delivered) is no gap: sample
    counting cannot tell it from lost audio followed by a fast replay.

    The queue holds at most ``max_blocks``; when full, the oldest block is
    dropped (counted in :attr:`dropped_blocks`, samples in
    :attr:`dropped_samples`) and its samples leave a gap in the numbering.

    Args:
        sample_rate_hz: nominal sample rate, Hz.
        max_blocks: queue bound.
        gap_tolerance_s: lateness that counts as lost time, s.
    """

    def __init__(self, sample_rate_hz: float, max_blocks: int = _DEFAULT.max_blocks,
                 gap_tolerance_s: float = _DEFAULT.gap_tolerance_s) -> None:
        self.sample_rate_hz = check_sample_rate(sample_rate_hz)
        cfg = IntakeConfig(max_blocks, gap_tolerance_s)   # checks the ranges
        self.max_blocks = int(cfg.max_blocks)
        self.gap_tolerance_s = float(cfg.gap_tolerance_s)
        self._queue: deque[AudioBlock] = deque()
        self._held: list[tuple[float, NDArray[Any]]] = []
        self._origin_s: float | None = None
        self.next_sample = 0
        self.dropped_blocks = 0
        self.dropped_samples = 0
        self.gaps = 0
        self.gap_samples = 0
        self.stalls = 0
        self.high_water = 0

    def __len__(self) -> int:
        return len(self._queue) + len(self._held)

    def _lateness(self, arrival_s: float, first: int, n: int) -> float:
        assert self._origin_s is not None
        return arrival_s - (self._origin_s + (first + n) / self.sample_rate_hz)

    def offer(self, now_s: float, samples: NDArray[Any]) -> None:
        """Number and enqueue a block that arrived at ``now_s`` (drops the oldest when full)."""
        n = int(samples.shape[0])
        if self._origin_s is None:
            self._origin_s = now_s - n / self.sample_rate_hz
        held_n = sum(int(s.shape[0]) for _, s in self._held)
        late = self._lateness(now_s, self.next_sample + held_n, n)
        if not self._held and late <= self.gap_tolerance_s:
            self._enqueue(now_s, samples)
            return
        self._held.append((now_s, samples))
        if late <= self.gap_tolerance_s:
            self.stalls += 1
            self._release(gap=0)
        else:
            # More late blocks than the queue holds: decide now (the hold must stay bounded too).
            self.poll(now_s, force=len(self._held) > self.max_blocks)

    def poll(self, now_s: float, force: bool = False) -> None:
        """Release held blocks as lost time once they have waited ``gap_tolerance_s`` (or now: ``force``)."""
        if not self._held or (not force and now_s - self._held[0][0] < self.gap_tolerance_s):
            return
        first, least = self.next_sample, math.inf
        for arrival, s in self._held:
            least = min(least, self._lateness(arrival, first, int(s.shape[0])))
            first += int(s.shape[0])
        missing = max(int(round(least * self.sample_rate_hz)), 1)
        self.gaps += 1
        self.gap_samples += missing
        self._release(gap=missing)

    def _release(self, gap: int) -> None:
        self.next_sample += gap
        held, self._held = self._held, []
        for arrival, s in held:
            self._enqueue(arrival, s)

    def _enqueue(self, arrival_s: float, samples: NDArray[Any]) -> None:
        n = int(samples.shape[0])
        assert self._origin_s is not None
        self._origin_s = min(self._origin_s, arrival_s - (self.next_sample + n) / self.sample_rate_hz)
        self._queue.append(AudioBlock(samples, self.next_sample, arrival_s))
        self.next_sample += n
        if len(self._queue) > self.max_blocks:
            old = self._queue.popleft()
            self.dropped_blocks += 1
            self.dropped_samples += int(old.samples.shape[0])
        self.high_water = max(self.high_water, len(self._queue))

    def take(self, now_s: float | None = None) -> AudioBlock | None:
        """The oldest released block, or None (``now_s``: release held blocks that waited long enough)."""
        if now_s is not None:
            self.poll(now_s)
        return self._queue.popleft() if self._queue else None

    def reset(self) -> None:
        """Empty the queue and restart the numbering (counters are kept)."""
        self._queue.clear()
        self._held.clear()
        self._origin_s = None
        self.next_sample = 0
