"""Tracking tonal peaks across frames and segmenting tracks into events.

:class:`ToneTracker` links the tonal peaks of consecutive frames into
tracks by frequency continuity: a peak continues the track whose predicted
frequency (last frequency plus the recent glide rate times the elapsed time)
is nearest, within a gate of ``gate_hz + glide_rel_per_s * f * dt`` (the
second term follows Doppler glides of a pass-by, whose rate peaks at
``f0 V^2 / (c d)``). A track survives up to ``max_gap_frames`` frames
without a peak.

A closed track becomes a :class:`Event` when it lasted ``min_duration_s``.
Start and end are read where the tone power crosses ``edge_fraction`` of the
track's peak power, interpolated between frames: a tone switched on at the
centre of a window gives ``edge_fraction`` of its steady main-lobe power
(:func:`edge_power_fraction`, 0.45-0.47 for Hann and +-2..4 bins), so the crossing
marks the true onset, not the first frame that merely overlaps it. The
resolution of the duration is about half a window: tones shorter than that
read as about half a window long.

:class:`EventBuilder` groups tracks that overlap in time and whose
frequencies are integer multiples k f0 (k >= 2, within a relative
tolerance) into one event of the fundamental with ``harmonics_hz``.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.signal import get_window

from squeal_ros.validation import check_int, check_real

__all__ = ['Event', 'EventBuilder', 'Track', 'ToneTracker', 'TrackingConfig', 'edge_power_fraction']


@lru_cache(maxsize=16)
def edge_power_fraction(window: str = 'hann', half_width_bins: int = 2) -> float:
    """Main-lobe power of a tone switched on at the window centre over that of the steady tone.

    Computed from the window (4096 points, tone 0.25 bin off a bin centre):
    sum of the +- ``half_width_bins`` bins around the peak: 0.447 for Hann
    and +-2 bins, 0.472 for +-4 bins (a coherent half window gives 1/4 in
    the peak bin; the spread of the truncated tone into the neighbouring
    bins brings the lobe sum towards the energy fraction 1/2).
    """
    n = 4096
    w = get_window(window, n, fftbins=True)
    k = np.arange(n)
    x = np.sin(2.0 * np.pi * 100.25 * k / n)

    def lobe(sig: NDArray[np.float64]) -> float:
        p = np.abs(np.fft.rfft(sig * w)) ** 2
        i = int(np.argmax(p))
        return float(p[i - half_width_bins:i + half_width_bins + 1].sum())

    return lobe(x * (k >= n // 2)) / lobe(x)


@dataclass(frozen=True)
class TrackingConfig:
    """Track and event parameters.

    Attributes:
        max_gap_frames: frames without a peak that a track survives.
        gate_hz: fixed part of the association gate, Hz.
        glide_rel_per_s: frequency change per second allowed on top, relative
            to the frequency (Doppler glides, chirps), 1/s.
        min_duration_s: minimum duration of continuous tone, s (default 50 ms).
        edge_fraction: power fraction of the peak at which start and end are
            read; ``None``: :func:`edge_power_fraction` of the window.
        harmonic_tolerance_rel: relative tolerance of k f0 for harmonics.
        max_harmonic: highest harmonic number k looked for.
        min_overlap: fraction of the shorter track that must overlap in time
            for a harmonic relation.
        max_event_delay_s: an event waits at most this long after its end for
            overlapping open tracks (possible harmonics), s.
    """

    max_gap_frames: int = 2
    gate_hz: float = 12.0
    glide_rel_per_s: float = 0.15
    min_duration_s: float = 0.05
    edge_fraction: float | None = None
    harmonic_tolerance_rel: float = 0.01
    max_harmonic: int = 6
    min_overlap: float = 0.5
    max_event_delay_s: float = 2.0

    def __post_init__(self) -> None:
        check_int('tracking.max_gap_frames', self.max_gap_frames, 0, 20)
        check_real('tracking.gate_hz', self.gate_hz, 0.0, 1000.0, lo_open=True, unit='Hz')
        check_real('tracking.glide_rel_per_s', self.glide_rel_per_s, 0.0, 10.0, unit='1/s')
        check_real('tracking.min_duration_s', self.min_duration_s, 0.0, 60.0, unit='s')
        if self.edge_fraction is not None:
            check_real('tracking.edge_fraction', self.edge_fraction, 0.0, 1.0, lo_open=True, hi_open=True)
        check_real('tracking.harmonic_tolerance_rel', self.harmonic_tolerance_rel, 0.0, 0.2)
        check_int('tracking.max_harmonic', self.max_harmonic, 1, 50)
        check_real('tracking.min_overlap', self.min_overlap, 0.0, 1.0)
        check_real('tracking.max_event_delay_s', self.max_event_delay_s, 0.0, 600.0, unit='s')


@dataclass(frozen=True)
class Event:
    """A detected event: a tonal squeal (a tone with its harmonics) or flanging noise.

    Attributes:
        start_s, end_s: start and end, s of stream time.
        kind: ``'squeal'`` or ``'flanging'``.
        frequency_hz: dominant frequency (at the peak level) for squeal; the
            spectral centroid above the split frequency for flanging, Hz.
        level_db: peak level of the tone (flanging: of the high band), dB re
            20 uPa (dBFS for uncalibrated input).
        prominence_db: maximum tone-to-noise ratio (or band excess), dB; for
            flanging the maximum high/low band-power ratio, dB.
        harmonics_hz: median frequencies of the harmonic tracks, Hz.
        frequency_min_hz, frequency_max_hz: frequency range of the track, Hz.
        n_frames: frames with a detection.
        track_id: id of the fundamental's track (-1 for flanging).
        matched_frequency_hz: the predicted frequency that explains the
            event (k f_p for a harmonic k), Hz, or ``None``.
        matched_label: label (mode) of the predicted tone, or ``None``.
        matched_harmonic: k of the match, or ``None``.
        frequency_error_hz: measured minus predicted frequency, Hz, or ``None``.
        level_difference_db: measured minus predicted level, dB, or ``None``.
        source_frequency_hz, source_method, source_note, implied_speed_m_s: the
            source frequency of the tone (:mod:`squeal_ros.detection.doppler`), Hz,
            how it was found, what limited it, and the speed its glide implies, m/s.
        matched_rank, frequency_error_percent, match_confidence: rank of the matched
            predicted tone, (source - predicted) / predicted in %, confidence [0, 1].
        history: (times_s, frequencies_hz) of the fundamental's track (not serialised).
    """

    start_s: float
    end_s: float
    kind: str
    frequency_hz: float
    level_db: float
    prominence_db: float
    harmonics_hz: tuple[float, ...] = ()
    frequency_min_hz: float = math.nan
    frequency_max_hz: float = math.nan
    n_frames: int = 0
    track_id: int = -1
    matched_frequency_hz: float | None = None
    matched_label: str | None = None
    matched_harmonic: int | None = None
    frequency_error_hz: float | None = None
    level_difference_db: float | None = None
    source_frequency_hz: float | None = None
    source_method: str | None = None
    source_note: str | None = None
    implied_speed_m_s: float | None = None
    matched_rank: int | None = None
    frequency_error_percent: float | None = None
    match_confidence: float | None = None
    history: tuple = field(default=(), repr=False, compare=False)

    @property
    def duration_s(self) -> float:
        """end_s - start_s, s."""
        return self.end_s - self.start_s

    def to_dict(self) -> dict[str, Any]:
        """JSON form, with the keys of :data:`squeal_ros.wire.EVENT_KEYS` in that order."""
        def num(v: float | None, nd: int = 4) -> float | None:
            return None if v is None or not math.isfinite(v) else round(float(v), nd)
        return {
            'start_s': num(self.start_s), 'end_s': num(self.end_s), 'kind': self.kind,
            'frequency_hz': num(self.frequency_hz, 3), 'level_db': num(self.level_db, 2),
            'prominence_db': num(self.prominence_db, 2), 'harmonics_hz': [num(h, 3) for h in self.harmonics_hz],
            'matched_frequency_hz': num(self.matched_frequency_hz, 3),
            'matched_label': self.matched_label, 'matched_harmonic': self.matched_harmonic,
            'frequency_error_hz': num(self.frequency_error_hz, 3),
            'level_difference_db': num(self.level_difference_db, 2),
            'duration_s': num(self.duration_s), 'frequency_min_hz': num(self.frequency_min_hz, 3),
            'frequency_max_hz': num(self.frequency_max_hz, 3), 'n_frames': self.n_frames,
            'source_frequency_hz': num(self.source_frequency_hz, 3), 'source_method': self.source_method,
            'source_note': self.source_note or None, 'implied_speed_m_s': num(self.implied_speed_m_s, 2),
            'matched_rank': self.matched_rank, 'frequency_error_percent': num(self.frequency_error_percent, 3),
            'match_confidence': num(self.match_confidence, 3),
        }


@dataclass
class Track:
    """A tone followed across frames (mutable while open).

    Attributes:
        id: track number, unique per tracker.
        frames, times_s, frequencies_hz, levels_db, powers_pa2, prominences_db:
            one entry per frame with a detection.
        missed: consecutive frames without a detection.
        match_cache: (frequency, match, epoch, frames, source) of the last matching of the open
            track, kept by the detector to avoid matching every frame anew.
    """

    id: int
    frames: list[int] = field(default_factory=list)
    times_s: list[float] = field(default_factory=list)
    frequencies_hz: list[float] = field(default_factory=list)
    levels_db: list[float] = field(default_factory=list)
    powers_pa2: list[float] = field(default_factory=list)
    prominences_db: list[float] = field(default_factory=list)
    missed: int = 0
    match_cache: tuple | None = field(default=None, repr=False, compare=False)

    def add(self, frame: int, time_s: float, f: float, level: float, power: float, prominence: float) -> None:
        self.frames.append(frame)
        self.times_s.append(time_s)
        self.frequencies_hz.append(f)
        self.levels_db.append(level)
        self.powers_pa2.append(power)
        self.prominences_db.append(prominence)
        self.missed = 0

    def predict(self, time_s: float) -> float:
        """Frequency expected at ``time_s``, Hz: last frequency plus the recent glide."""
        f = self.frequencies_hz
        if len(f) < 3:
            return f[-1]
        dt = self.times_s[-1] - self.times_s[-3]
        rate = (f[-1] - f[-3]) / dt if dt > 0 else 0.0
        return f[-1] + rate * (time_s - self.times_s[-1])

    def span_s(self) -> float:
        """Time from the first to the last detection, s."""
        return self.times_s[-1] - self.times_s[0]

    def edges_s(self, fraction: float, hop_s: float, reference_frames: int = 6) -> tuple[float, float]:
        """Start and end, s, where the power crosses ``fraction`` of its level at onset and offset.

        The reference of the start is the largest power of the first
        ``reference_frames`` detections (a switched-on tone reaches its steady
        power within one window), that of the end the largest of the last
        ones. A slowly varying tone (the 1/r envelope of a pass-by) therefore
        keeps its whole audible span, while a switched tone's edges sit at its
        true onset and offset. When the first (last) detection is already above
        the fraction the crossing lies in the frame interval before (after) it:
        half a hop is taken.
        """
        p = np.asarray(self.powers_pa2)
        t = np.asarray(self.times_s)
        k = max(1, int(reference_frames))

        def crossing(power: NDArray, times: NDArray) -> float:
            thr = fraction * power[:k].max()
            i = int(np.flatnonzero(power >= thr)[0])
            if i == 0:
                return float(times[0] - 0.5 * (times[1] - times[0] if times.size > 1 else hop_s))
            return float(times[i - 1] + (thr - power[i - 1]) / (power[i] - power[i - 1]) * (times[i] - times[i - 1]))

        start = crossing(p, t)
        end = crossing(p[::-1], t[::-1])
        return start, end


class ToneTracker:
    """Links per-frame tonal peaks into tracks.

    Args:
        config: the :class:`TrackingConfig`.
        hop_s: frame hop, s.
    """

    def __init__(self, config: TrackingConfig, hop_s: float) -> None:
        self.config = config
        self.hop_s = check_real('hop_s', hop_s, 0.0, 1.0, lo_open=True, unit='s')
        self._next_id = 0
        self.open: list[Track] = []

    def reset(self) -> list[Track]:
        """Close every open track and return them."""
        closed, self.open = self.open, []
        return closed

    def update(self, frame: int, time_s: float, frequencies_hz: Sequence[float], levels_db: Sequence[float],
               powers_pa2: Sequence[float], prominences_db: Sequence[float]) -> list[Track]:
        """Add the peaks of one frame; return the tracks that closed.

        Args:
            frame: frame index (recorded; missed frames are counted from the times).
            time_s: frame time, s.
            frequencies_hz, levels_db, powers_pa2, prominences_db: the peaks
                (Hz, dB, Pa^2, dB; sequences or arrays).
        """
        cfg = self.config
        if not self.open and len(frequencies_hz) == 0:
            return []
        # Few peaks and tracks per frame: plain floats are faster than numpy calls on tiny arrays.
        freqs = [float(f) for f in frequencies_hz]
        peaks = list(zip(freqs, map(float, levels_db), map(float, powers_pa2), map(float, prominences_db)))
        max_gap = cfg.max_gap_frames
        closed: list[Track] = []
        pairs = []
        for ti, tr in enumerate(self.open):
            if self._skipped(tr, time_s) > max_gap:
                continue
            fp = tr.predict(time_s)
            gate = cfg.gate_hz + cfg.glide_rel_per_s * fp * (time_s - tr.times_s[-1])
            for ci, f in enumerate(freqs):
                d = abs(f - fp)
                if d <= gate:
                    pairs.append((d, ti, ci))
        pairs.sort()
        used_t: set[int] = set()
        used_c: set[int] = set()
        for _, ti, ci in pairs:
            if ti in used_t or ci in used_c:
                continue
            used_t.add(ti)
            used_c.add(ci)
            self.open[ti].add(frame, time_s, *peaks[ci])
        still = []
        for ti, tr in enumerate(self.open):
            if ti not in used_t:
                tr.missed = self._skipped(tr, time_s) + 1
                if tr.missed > cfg.max_gap_frames:
                    closed.append(tr)
                    continue
            still.append(tr)
        for ci, peak in enumerate(peaks):
            if ci not in used_c:
                tr = Track(self._next_id)
                self._next_id += 1
                tr.add(frame, time_s, *peak)
                still.append(tr)
        self.open = still
        return closed

    def _skipped(self, track: Track, time_s: float) -> int:
        # Frames missing between the track's last detection and ``time_s``: counted from the
        # times, so that a dropout (frames restarting later) counts as the frames it lost.
        return round((time_s - track.times_s[-1]) / self.hop_s) - 1

    def confirmed(self, track: Track) -> bool:
        """Whether an (open or closed) track lasted the minimum duration: span plus one hop."""
        return track.span_s() + self.hop_s >= self.config.min_duration_s - 1e-9 and len(track.frames) >= 2


@dataclass
class _Pending:
    track: Track
    start_s: float
    end_s: float


class EventBuilder:
    """Turns closed tracks into events, grouping harmonics with their fundamental.

    Args:
        config: the :class:`TrackingConfig`.
        hop_s: frame hop, s.
        edge_fraction: power fraction for start/end (see :class:`TrackingConfig`).
    """

    def __init__(self, config: TrackingConfig, hop_s: float, edge_fraction: float) -> None:
        self.config = config
        self.hop_s = hop_s
        self.edge_fraction = edge_fraction
        self._pending: list[_Pending] = []

    def add(self, track: Track) -> None:
        """Queue a closed track; tracks shorter than the minimum duration are dropped."""
        start, end = track.edges_s(self.edge_fraction, self.hop_s)
        if len(track.frames) < 2 or end - start < self.config.min_duration_s - 1e-9:
            return
        self._pending.append(_Pending(track, start, end))

    def settle(self, now_s: float, open_tracks: list[Track], flush: bool = False) -> list[Event]:
        """Events whose tracks can no longer gain a harmonic (or all with ``flush``)."""
        if not self._pending:
            return []
        first_open = min((tr.times_s[0] for tr in open_tracks), default=math.inf)
        ready = [p for p in self._pending
                 if flush or p.end_s < first_open or now_s - p.end_s > self.config.max_event_delay_s]
        if not ready:
            return []
        ids = {id(p) for p in ready}
        self._pending = [p for p in self._pending if id(p) not in ids]
        return self._group(ready)

    def _group(self, items: list[_Pending]) -> list[Event]:
        cfg = self.config
        items = sorted(items, key=lambda p: float(np.median(p.track.frequencies_hz)))
        fundamentals: list[tuple[_Pending, list[float]]] = []
        for p in items:
            host = None
            for fund, harmonics in fundamentals:
                ratio = _overlap_ratio(fund, p, cfg.min_overlap)
                if ratio is None:
                    continue
                k = round(ratio)
                if 2 <= k <= cfg.max_harmonic and abs(ratio - k) <= cfg.harmonic_tolerance_rel * k:
                    host = harmonics
                    break
            if host is not None:
                host.append(float(np.median(p.track.frequencies_hz)))
            else:
                fundamentals.append((p, []))
        events = [_event(p, harmonics) for p, harmonics in fundamentals]
        return sorted(events, key=lambda e: (e.start_s, e.frequency_hz))


def _overlap_ratio(fund: _Pending, other: _Pending, min_overlap: float) -> float | None:
    """Median of f_other / f_fund over their common time, or None if they overlap too little."""
    lo = max(fund.start_s, other.start_s)
    hi = min(fund.end_s, other.end_s)
    shorter = min(fund.end_s - fund.start_s, other.end_s - other.start_s)
    if hi <= lo or (hi - lo) < min_overlap * shorter:
        return None
    t_o = np.asarray(other.track.times_s)
    sel = (t_o >= lo) & (t_o <= hi)
    if not np.any(sel):
        return None
    f_f = np.interp(t_o[sel], fund.track.times_s, fund.track.frequencies_hz)
    return float(np.median(np.asarray(other.track.frequencies_hz)[sel] / f_f))


def _event(p: _Pending, harmonics: list[float]) -> Event:
    tr = p.track
    i = int(np.argmax(tr.powers_pa2))
    return Event(start_s=p.start_s, end_s=p.end_s, kind='squeal', frequency_hz=tr.frequencies_hz[i],
                 level_db=tr.levels_db[i], prominence_db=float(np.max(tr.prominences_db)),
                 harmonics_hz=tuple(sorted(harmonics)), frequency_min_hz=float(np.min(tr.frequencies_hz)),
                 frequency_max_hz=float(np.max(tr.frequencies_hz)), n_frames=len(tr.frames), track_id=tr.id,
                 history=(tuple(tr.times_s), tuple(tr.frequencies_hz)))

