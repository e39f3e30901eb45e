"""Struck tones: a resonator struck again and again (a bell, a wheel ringing after impacts).

Squeal is a self-excited limit cycle: its amplitude grows at the mode's growth rate, saturates
and then holds, modulated by the contact conditions; it decays freely only when the instability
stops. A struck resonator is never driven between its strikes: after each sharp onset (the
strike, within the analysis window) its level falls at the constant rate of its free decay,
``8.69 zeta omega`` dB/s, the same after every strike, until the next strike. In dB the track
of a struck tone is a sawtooth: short steep rises, long straight falls of one slope.

:func:`struck_tone` looks for that pattern in a track's level history (one level per frame,
dB). A cycle is an onset, a run of at most :data:`ONSET_FRAMES` rising frames that together
rise by at least :data:`MIN_RISE_DB` (or the start of a stretch: the tone rose from below the
detection, unseen), followed by a fall to the next onset (or the track's end)
of at least :data:`MIN_DECAY_FRAMES` frames that is straight in dB (a least-squares line with an
rms residual of at most 0.1 dB plus 3 % of the fall), falls by at least 1 dB at 2 dB/s or
more, and starts at once (no plateau: its first step is already falling). It is a struck cycle
when its onset rises at least :data:`MIN_ASYMMETRY` times as fast as it then falls: the steepest
onset step over the hop against the fitted decay rate. A sinusoidal modulation rises and falls
alike (the steepest step of a sine is pi/2 times its mean slope, 1.6); a struck tone rises
within a frame or two and falls for the rest of the strike interval (3-11 times as fast in
the synthetic bells of 0.3-1.5 s strike intervals and 0.1-1.0 s decay times).

A track is a struck tone when it holds at least :data:`MIN_STRIKES` struck cycles (the last one
may still be falling), whose decay rates agree within a factor :data:`MAX_RATE_SPREAD`, and the
struck cycles cover at least :data:`MIN_COVERAGE` of the track. The test is conservative: it
asks for repeated strikes with one decay rate, so that a squeal that starts, holds and fades
once is never called struck, nor one with a regular (sinusoidal) modulation. Tracks with gaps
are judged on their contiguous stretches.

Units: s, dB, dB/s. No ROS.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ['MAX_RATE_SPREAD', 'MIN_ASYMMETRY', 'MIN_COVERAGE', 'MIN_DECAY_FRAMES', 'MIN_RISE_DB', 'MIN_STRIKES',
           'MEMORY_S', 'ONSET_FRAMES', 'StrikeMemory', 'StruckTone', 'struck_tone']

#: A track's values: its lists, or their arrays (:meth:`~squeal_ros.detection.tracking.Track.arrays`).
_Values = Sequence[float] | NDArray[np.float64]
#: Most frames of an onset (a strike rises within the 0.171 s analysis window: 3-4 hops of 50 ms).
ONSET_FRAMES = 3
#: Least rise of an onset, dB.
MIN_RISE_DB = 1.5
#: Least frames of a fall (points of the straight-line fit).
MIN_DECAY_FRAMES = 4
#: Least ratio of the steepest onset step to the decay rate.
MIN_ASYMMETRY = 2.0
#: Least struck cycles.
MIN_STRIKES = 3
#: Largest ratio of the fastest to the slowest decay rate of the struck cycles.
MAX_RATE_SPREAD = 1.5
#: Least share of the track covered by struck cycles.
MIN_COVERAGE = 0.6
#: How long ended tracks are remembered, s (three strikes of a bell struck every 1.5 s).
MEMORY_S = 4.0
#: Relative frequency tolerance of earlier tracks joined with a track.
_SAME_TONE_REL = 0.01
#: Slowest decay counted, dB/s (a decay time of 4.3 s).
_MIN_RATE_DB_S = 2.0
#: Least fall of a decay, dB.
_MIN_FALL_DB = 1.0
#: Largest rms deviation of a free decay from its straight line: absolute (level jitter), dB,
#: and relative to the fall (a sine's half-period deviates by 6-20 % of its fall, a decay by < 4 %).
_STRAIGHT_DB = 0.1
_STRAIGHT_REL = 0.03


@dataclass(frozen=True)
class StruckTone:
    """A track found to be a struck tone.

    Attributes:
        strikes: struck cycles found.
        decay_db_per_s: median decay rate of the struck cycles, dB/s (> 0).
        decay_time_s: the corresponding amplitude decay time, 8.69 / rate, s.
        interval_s: median time between the struck onsets, s (nan with fewer than two).
        coverage: share of the track covered by the struck cycles.
        note: one line for the event.
    """

    strikes: int
    decay_db_per_s: float
    decay_time_s: float
    interval_s: float
    coverage: float
    note: str


def struck_tone(times_s: ArrayLike, levels_db: ArrayLike, hop_s: float,
                min_strikes: int = MIN_STRIKES) -> StruckTone | None:
    """The struck-tone pattern of a track's level history (module docstring), or None.

    Args:
        times_s: frame times, s (increasing; where several levels share a frame time, as when the
            tracks of one tone that were heard at once are joined, the largest is the tone's).
        levels_db: tone level per frame, dB (any reference).
        hop_s: frame hop, s (frames further apart are a gap).
        min_strikes: struck cycles required.
    """
    t = np.asarray(times_s, float)
    lv = np.asarray(levels_db, float)
    if lv.size != t.size:
        return None
    if t.size > 1 and not bool(np.all(np.diff(t) > 0.0)):
        # One level per frame: a decay's straight-line fit over repeated times has no slope.
        order = np.argsort(t, kind='stable')
        t, first = np.unique(t[order], return_index=True)
        lv = np.maximum.reduceat(lv[order], first)
    n = t.size
    if n < min_strikes * (MIN_DECAY_FRAMES + 1):
        return None
    cycles: list[tuple[float, float, float]] = []    # (onset time, decay rate dB/s, covered s)
    breaks = np.flatnonzero(np.diff(t) > 1.5 * hop_s) + 1
    heard = 0.0
    for a, b in zip(np.concatenate(([0], breaks)), np.concatenate((breaks, [n]))):
        cycles += _cycles(t[a:b], lv[a:b], hop_s)
        heard += float(t[b - 1] - t[a])
    span = max(heard, hop_s)
    if len(cycles) < min_strikes:
        return None
    rates = np.array([c[1] for c in cycles])
    # The largest group of cycles with one decay rate: the strikes of one resonator.
    best: list[int] = []
    for r in rates:
        group = [i for i, q in enumerate(rates) if r <= q <= r * MAX_RATE_SPREAD]
        if len(group) > len(best):
            best = group
    if len(best) < min_strikes:
        return None
    covered = sum(cycles[i][2] for i in best) / span
    if covered < MIN_COVERAGE:
        return None
    rate = float(np.median(rates[best]))
    onsets = np.array([cycles[i][0] for i in best])
    interval = float(np.median(np.diff(onsets))) if onsets.size > 1 else math.nan
    tau = 20.0 / math.log(10.0) / rate
    note = (f'struck tone: {len(best)} sharp onsets each followed by a free decay at {rate:.1f} dB/s '
            f'(decay time {tau:.2f} s), every {interval:.2f} s, over {covered:.0%} of the track: '
            'a struck resonator (bell, ringing after impacts), not a self-excited squeal')
    return StruckTone(len(best), rate, tau, interval, covered, note)


def _cycles(t, lv, hop_s: float) -> list[tuple[float, float, float]]:
    """Struck cycles of one contiguous stretch: (onset time, decay rate, duration covered)."""
    n = t.size
    if n < MIN_DECAY_FRAMES + 1:
        return []
    d = np.diff(lv)
    # Onsets: maximal runs of rising steps, short and large enough. The stretch's start is one:
    # the tone rose there from below the detection, unseen.
    edges = np.flatnonzero(np.diff(np.concatenate(([0], (d > 0.0).astype(np.int8), [0]))))
    starts, peaks = edges[::2], edges[1::2]
    keep = (peaks - starts <= ONSET_FRAMES) & ((starts == 0) | (lv[peaks] - lv[starts] >= MIN_RISE_DB))
    onsets = list(zip(starts[keep].tolist(), peaks[keep].tolist()))      # (first frame, peak frame)
    if d[0] <= 0.0:
        onsets.insert(0, (0, 0))
    out = []
    # The refusals index single levels: a list's items cost less to read than an array's, but
    # converting a long track's levels costs more than reading the few levels of its few onsets
    # (a squeal's track of hundreds of frames has one or two); the values compared are the same.
    lvl = lv.tolist() if len(onsets) > 16 else lv
    for k, (start, peak) in enumerate(onsets):
        end = onsets[k + 1][0] if k + 1 < len(onsets) else n - 1
        m = end - peak + 1
        # Cheap refusals first: a noisy level has many short rises, few falls that qualify.
        if m < MIN_DECAY_FRAMES or lvl[peak + 1] >= lvl[peak] or lvl[peak] - lvl[end] < 0.5 * _MIN_FALL_DB:
            continue
        seg_t, seg_l = t[peak:end + 1] - t[peak], lv[peak:end + 1]
        # sum / count: the value of ndarray.mean without its call overhead (many short segments).
        tc = seg_t - seg_t.sum() / m
        slope = float(tc @ (seg_l - seg_l.sum() / m)) / float(tc @ tc)
        fall = -slope * float(seg_t[-1])
        if not (slope <= -_MIN_RATE_DB_S and fall >= _MIN_FALL_DB and seg_l[1] < seg_l[0]):
            continue
        resid = seg_l - seg_l.sum() / m - slope * tc
        if math.sqrt(float((resid * resid).sum()) / m) > _STRAIGHT_DB + _STRAIGHT_REL * fall:
            continue
        steepest = math.inf if start == 0 else float(np.max(d[start:peak])) / hop_s
        if steepest < MIN_ASYMMETRY * -slope:
            continue
        out.append((float(t[start]), float(-slope), float(t[end] - t[start])))
    return out


class StrikeMemory:
    """Recently ended tracks, so that strikes heard as separate tracks are judged together.

    Args:
        hop_s: frame hop, s.
        memory_s: how long an ended track is kept, s.
    """

    def __init__(self, hop_s: float, memory_s: float = MEMORY_S) -> None:
        self.hop_s = float(hop_s)
        self.memory_s = float(memory_s)
        self._items: list[tuple[float, float, Sequence[float], Sequence[float]]] = []  # (f, end, times, levels)

    def add(self, times_s: _Values, frequencies_hz: _Values, levels_db: _Values) -> None:
        """Remember an ended track (s, Hz, dB); tracks ended more than ``memory_s`` before it are dropped."""
        if len(times_s) == 0:
            return
        end = float(times_s[-1])
        self._items = [it for it in self._items if it[1] >= end - self.memory_s]
        self._items.append((float(np.median(frequencies_hz)), end, tuple(np.asarray(times_s, float).tolist()),
                            tuple(np.asarray(levels_db, float).tolist())))

    def clear(self) -> None:
        """Forget every track."""
        self._items.clear()

    def judge(self, times_s: _Values, frequencies_hz: _Values, levels_db: _Values,
              min_strikes: int = MIN_STRIKES) -> StruckTone | None:
        """:func:`struck_tone` of a track together with the remembered tracks at its frequency that
        ended before it started, at most ``memory_s`` earlier."""
        if len(times_s) == 0:
            return None
        t0 = float(times_s[0])
        ts: list[float] = []
        ls: list[float] = []
        f = None    # the track's median frequency, only if a remembered track ended in time (a long track's costs)
        for g, end, t, lv in self._items:
            if not (end < t0 and t0 - end <= self.memory_s):
                continue
            if f is None:
                f = float(np.median(frequencies_hz))
            if abs(g / f - 1.0) <= _SAME_TONE_REL:
                ts += t
                ls += lv
        if not ts:
            return struck_tone(times_s, levels_db, self.hop_s, min_strikes)
        order = np.argsort(np.concatenate((ts, times_s)), kind='stable')
        return struck_tone(np.concatenate((ts, times_s))[order], np.concatenate((ls, levels_db))[order],
                           self.hop_s, min_strikes)
