"""Tracking tonal peaks across frames and segmenting tracks into events.

:class:`ToneTracker` links the tonal peaks of consecutive frames into
tracks by frequency continuity: a peak continues the track whose predicted
frequency (last frequency plus the recent glide rate times the elapsed time)
is nearest, within a gate of ``gate_hz + glide_rel_per_s * f * dt`` (the
second term follows Doppler glides of a pass-by, whose rate peaks at
``f0 V^2 / (c d)``). A track survives up to ``max_gap_frames`` frames
without a peak. A confirmed track that no peak continues asks ``extend``
for one found with a lower bar (the tone still audible:
:meth:`~squeal_ros.detection.tonal.TonalAnalyzer.continuations`); such
held detections extend the track and its event, but an episode's dropouts
are counted from the last detection that passed the rules. A confirmed track
that passed the narrowband criterion in none of its detections for
``release_s`` ends there (what it follows then is another source).

A closed track becomes a :class:`Event` when it lasted ``min_duration_s``.
Start and end are read where the tone power crosses ``edge_fraction`` of the
track's peak power, interpolated between frames: a tone switched on at the
centre of a window gives ``edge_fraction`` of its steady main-lobe power
(:func:`edge_power_fraction`, 0.45-0.47 for Hann and +-2..4 bins), so the crossing
marks the true onset, not the first frame that merely overlaps it. The
resolution of the duration is about half a window: tones shorter than that
read as about half a window long.

:class:`EventBuilder` makes one event per squeal episode: the tracks whose
detections overlap or leave dropouts of at most ``episode_gap_s`` between
them, provided the episode passed the narrowband (TNR) criterion for
``min_strong_s``. The event is that of its dominant tone (most energy);
tones at integer multiples k f (k >= 2, within a relative tolerance, over
their common time) are its ``harmonics_hz``, the other tones its
``partner_tones_hz``. Its start and end are the outer power-crossing edges.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from squeal_ros.detection.spectrum import get_window
from squeal_ros.validation import check_int, check_real

__all__ = ['Event', 'EventBuilder', 'Extend', 'Track', 'ToneTracker', 'TrackingConfig', 'edge_power_fraction',
           'ruled_detections', 'strong_frames']

#: What :meth:`ToneTracker.update` asks for the confirmed tracks no peak continued: given their
#: predicted frequencies and gate half widths (Hz), a (frequency Hz, level dB, power Pa^2,
#: prominence dB) peak or None per track.
Extend = Callable[[list[float], list[float]], Sequence['tuple[float, float, float, float] | None']]


def ruled_detections(times_s: Sequence[float] | NDArray[np.float64], frequencies_hz: Sequence[float] | NDArray[np.float64],
                     levels_db: Sequence[float] | NDArray[np.float64], held: Sequence[bool]
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The times (s), frequencies (Hz) and levels (dB) of the detections that passed the tonal rules,
    not ``held`` (:attr:`Track.held`, the held flags of :attr:`Event.history`): the level history a
    struck tone's straight free decays are judged on (the levels of the continuing peaks near the
    audibility limit scatter by a dB or two)."""
    keep = ~np.asarray(held, dtype=bool)
    return (np.asarray(times_s, dtype=np.float64)[keep], np.asarray(frequencies_hz, dtype=np.float64)[keep],
            np.asarray(levels_db, dtype=np.float64)[keep])


def strong_frames(min_strong_s: float, hop_s: float) -> int:
    """Frames that passing the narrowband criterion for ``min_strong_s`` takes at ``hop_s``: the nearest
    whole number (the 50 ms hop is rounded to whole samples, 49.977 ms at 11.025 and 22.05 kHz and
    49.988 ms at 32768 Hz: 0.2 s is four frames at every rate, not five at these)."""
    return math.floor(min_strong_s / hop_s + 0.5)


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
            overlapping open tracks (its harmonics and partners, or its own
            continuation), s; a squeal episode longer than this while another
            of its tones is still open is reported in parts.
        episode_gap_s: tones with at most this time without a detection
            between them (the time between two detections less one hop)
            belong to one squeal episode, s (a squealing wheel's tone drops
            out for a few frames as the contact conditions fluctuate, and its
            tones hand over to one another).
        min_strong_s: time, s, for which a squeal episode (and a track, for
            the frame-by-frame squeal flag) must pass the narrowband criterion
            (the ECMA-418-1 tone-to-noise ratio; the band rule when that is
            switched off), counted in hops of its detections that pass (the nearest whole
            number of hops, :func:`strong_frames`). Squeal
            is a sustained self-excited oscillation, prominent for a good part
            of its life; a faint steady tone near the criterion crosses it in
            a frame or two now and then. Weaker detections continue a tone but
            cannot make one.
        tone_merge_rel: tracks of one episode whose median frequencies follow
            one another within this relative distance are one tone (fragments
            of a tone cut by dropouts, also as it glides).
        resume_s: a tone that starts at most this long after a confirmed tone
            ended, within ``tone_merge_rel`` of the frequency that tone ended at,
            is that squeal coming back: one detection passing the narrowband
            criterion confirms it (not ``min_strong_s``), s; 0 switches this off.
            A curve's squeal is one wheel mode, excited wheelset after wheelset:
            the next wheelset of the bogie or the next bogie (2.5-7 m on) passes
            0.2-1.4 s later at 5-15 m/s, its tone often weaker or masked by the
            pass-by (kreischen.wav heard 1 s in 1.5 s in the pass-bys of
            bench_robustness.py: squeal found 67.8 -> 74.7 % in zug's, 70.8 -> 77.0 %
            in SR157's; the other cases and the synthetic false-alarm runs of
            bench_detection.py unchanged). Only a tone confirmed by
            ``min_strong_s`` itself opens this window (a resumed one does not:
            a faint steady tone cannot keep itself squeal).
        release_s: a confirmed track with no detection passing the narrowband
            criterion for longer than this ends there, s; 0 switches this off.
            Squeal is a limit cycle, prominent for a good part of its life;
            what its track follows for seconds on end after that (weaker
            band-rule detections and held peaks at its frequency) is another
            source at that frequency: a steady equipment tone, a wheel mode
            rung by the roughness. Without this bound a 2 s squeal followed a
            steady tone 30-35 dB weaker at its frequency for the remaining 16 s
            (its event and the frames' squeal flag, so a request would not
            release). A track that starts at the released tone's frequency right
            after it is a tone of its own: it must pass the criterion for
            ``min_strong_s`` (it resumes nothing) and does not hold the released
            episode open. 3 s is twice the shortest value that changed a case of
            bench_robustness.py (1.5 s: kreischen.wav 10 dB under zug's pass-by,
            squeal found 70.3 -> 65.7 %; 1.0 s: also kreischen clipped 20 dB over
            full scale cut in two; 2 s and 3 s: all 110 cases unchanged).
    """

    max_gap_frames: int = 2
    gate_hz: float = 12.0
    glide_rel_per_s: float = 0.15
    min_duration_s: float = 0.05
    edge_fraction: float | None = None
    harmonic_tolerance_rel: float = 0.01
    max_harmonic: int = 6
    min_overlap: float = 0.5
    max_event_delay_s: float = 60.0
    episode_gap_s: float = 0.3
    min_strong_s: float = 0.2
    tone_merge_rel: float = 0.02
    resume_s: float = 1.5
    release_s: float = 3.0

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
        check_real('tracking.episode_gap_s', self.episode_gap_s, 0.0, 10.0, unit='s')
        check_real('tracking.min_strong_s', self.min_strong_s, 0.0, 60.0, unit='s')
        check_real('tracking.tone_merge_rel', self.tone_merge_rel, 0.0, 0.2)
        check_real('tracking.resume_s', self.resume_s, 0.0, 60.0, unit='s')
        check_real('tracking.release_s', self.release_s, 0.0, 600.0, unit='s')


@dataclass(frozen=True)
class Event:
    """A detected event: a tonal squeal (a tone with its harmonics) or flanging noise.

    Attributes:
        start_s, end_s: start and end, s of stream time.
        kind: ``'squeal'`` or ``'flanging'``; ``'struck'``: a tonal event whose dominant tone is a
            struck resonator (a bell, a wheel ringing after impacts; see
            :mod:`squeal_ros.detection.struck`), which is no squeal (set by the detector).
        frequency_hz: dominant frequency (at the peak level) for squeal; the
            spectral centroid above the split frequency for flanging, Hz.
        level_db: peak level of the tone (flanging: of the high band), dB re
            20 uPa (dBFS for uncalibrated input).
        prominence_db: maximum tone-to-noise ratio (or band excess), dB; for
            flanging the maximum high/low band-power ratio, dB.
        harmonics_hz: median frequencies of the tones of the episode at
            integer multiples k f (k >= 2) of the dominant tone, Hz.
        partner_tones_hz: median frequencies of the episode's other
            simultaneous tones (neither the dominant tone nor its harmonics), Hz.
        frequency_min_hz, frequency_max_hz: frequency range of the dominant tone, Hz.
        n_frames: frames with a detection (of any tone of the episode).
        track_id: id of the dominant tone's loudest track (-1 for flanging).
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
        history: (times_s, frequencies_hz, levels_db, held) of the dominant tone's tracks, held: whether
            a continuing peak made the detection (not serialised).
    """

    start_s: float
    end_s: float
    kind: str
    frequency_hz: float
    level_db: float
    prominence_db: float
    harmonics_hz: tuple[float, ...] = ()
    partner_tones_hz: tuple[float, ...] = ()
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

    def tone_path(self, max_gap_s: float, half_frame_s: float = 0.0, ratio: float = 1.0
                  ) -> list[tuple[tuple[float, ...], tuple[float, ...]]]:
        """The course of the dominant tone for a picture: runs of (times_s, frequencies_hz).

        A squeal event spans its episode, partner tones included, while its dominant tone may sound
        in part of it only (kreischen.wav: the event from 1.96 s, its 3.3 kHz tone from 5.1 s); a
        line at the dominant frequency over the whole span would show a tone where there is none.
        The runs follow the dominant tone's detections (:attr:`history`), a new run where more
        than ``max_gap_s`` pass between two, each widened by ``half_frame_s`` at both ends (a
        detection stands for its frame, +- half a hop: a single one stays visible). Without a
        history (flanging, an event made elsewhere) the one run is the span at ``frequency_hz``.

        Args:
            max_gap_s: longest time between two detections drawn as one run, s.
            half_frame_s: widening of each run's ends, s.
            ratio: the frequencies are multiplied by it (a harmonic h: h / frequency_hz).
        """
        times = self.history[0] if self.history else ()
        if not times:
            at = self.frequency_hz * ratio
            return [((self.start_s, self.end_s), (at, at))]
        freqs = [v * ratio for v in self.history[1]]
        runs: list[tuple[tuple[float, ...], tuple[float, ...]]] = []
        a = 0
        for i in range(1, len(times) + 1):
            if i == len(times) or times[i] - times[i - 1] > max_gap_s:
                runs.append(((times[a] - half_frame_s, *times[a:i], times[i - 1] + half_frame_s),
                             (freqs[a], *freqs[a:i], freqs[i - 1])))
                a = i
        return runs

    def to_dict(self) -> dict[str, Any]:
        """JSON form, with the keys of :data:`squeal_ros.wire.EVENT_KEYS` in that order."""
        def num(v: float | None, nd: int = 4) -> float | None:
            return None if v is None or not math.isfinite(v) else round(float(v), nd)
        return {
            'start_s': num(self.start_s), 'end_s': num(self.end_s), 'kind': self.kind,
            'frequency_hz': num(self.frequency_hz, 3), 'level_db': num(self.level_db, 2),
            'prominence_db': num(self.prominence_db, 2), 'harmonics_hz': [num(h, 3) for h in self.harmonics_hz],
            'partner_tones_hz': [num(h, 3) for h in self.partner_tones_hz],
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
        n_strong: detections that passed the narrowband criterion.
        held: per detection, whether a peak that only continued the confirmed track made it (see
            :meth:`ToneTracker.update`'s ``extend``); n_held: how many.
        ruled_end_s: time of the last detection that passed the tonal rules (not held), s.
        strong_end_s: time of the last detection that passed the narrowband criterion, s.
        missed: consecutive frames without a detection.
        match_cache: (frequency, match, epoch, frames, source) of the last matching of the open
            track, kept by the detector to avoid matching every frame anew.
        struck_cache: (detections, verdict) of the detector's last struck-tone judgement of the
            open track.
        resumes: the track started within ``resume_s`` after a confirmed tone at its frequency
            ended (:attr:`TrackingConfig.resume_s`): one strong detection confirms it.
        released: the track was ended by :attr:`TrackingConfig.release_s` (no detection passing
            the narrowband criterion for that long), not by a dropout.
        follows_release: the track started at the frequency of a track released just before it
            (within ``max_gap_frames`` + 1 hops and ``tone_merge_rel``).

    :meth:`arrays` gives the times, frequencies and levels as float64 arrays, converted from the
    lists once per new detection (the glide fit and the struck-tone test of a long open track read
    all of them many times).
    """

    id: int
    frames: list[int] = field(default_factory=list)
    times_s: list[float] = field(default_factory=list)
    frequencies_hz: list[float] = field(default_factory=list)
    levels_db: list[float] = field(default_factory=list)
    powers_pa2: list[float] = field(default_factory=list)
    prominences_db: list[float] = field(default_factory=list)
    n_strong: int = 0
    held: list[bool] = field(default_factory=list)
    n_held: int = 0
    ruled_end_s: float = -math.inf
    strong_end_s: float = -math.inf
    missed: int = 0
    resumes: bool = False
    released: bool = False
    follows_release: bool = False
    match_cache: tuple | None = field(default=None, repr=False, compare=False)
    struck_cache: tuple[int, bool] | None = field(default=None, repr=False, compare=False)
    _arrays: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None = field(
        default=None, init=False, repr=False, compare=False)

    def arrays(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(times_s, frequencies_hz, levels_db) as read-only float64 arrays (s, Hz, dB).

        The lists only grow (:meth:`add`), so the arrays of an earlier call are extended by the
        entries added since: the same values as ``np.asarray(list, float)``, without converting
        a long track's whole lists again at every fit.
        """
        n = len(self.times_s)
        old = self._arrays
        if old is not None and old[0].size == n:
            return old
        if old is not None and old[0].size > n:
            old = None   # cannot happen while the lists only grow; converted anew all the same
        m = 0 if old is None else old[0].size
        out = []
        for i, values in enumerate((self.times_s, self.frequencies_hz, self.levels_db)):
            new = np.asarray(values[m:], dtype=np.float64)
            a = new if old is None else np.concatenate((old[i], new))
            a.setflags(write=False)   # shared by every reader until the next detection
            out.append(a)
        arrays = (out[0], out[1], out[2])
        self._arrays = arrays
        return arrays

    def add(self, frame: int, time_s: float, f: float, level: float, power: float, prominence: float,
            strong: bool = True, held: bool = False) -> None:
        if strong:
            self.n_strong += 1
            self.strong_end_s = time_s
        self.n_held += bool(held)
        self.held.append(held)
        if not held:
            self.ruled_end_s = time_s
        self.frames.append(frame)
        self.times_s.append(time_s)
        self.frequencies_hz.append(f)
        self.levels_db.append(level)
        self.powers_pa2.append(power)
        self.prominences_db.append(prominence)
        self.missed = 0

    def ruled(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(times_s, frequencies_hz, levels_db) of the detections that passed the tonal rules
        (:func:`ruled_detections`)."""
        arrays = self.arrays()
        return arrays if not self.n_held else ruled_detections(*arrays, self.held)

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
        self._strong_frames = strong_frames(config.min_strong_s, self.hop_s)
        self._next_id = 0
        self.open: list[Track] = []
        #: The peaks ``extend`` gave in the last :meth:`update` (frequency, level, power, prominence).
        self.held: list[tuple[float, float, float, float]] = []
        #: (last detection s, frequency there Hz) of the confirmed tones closed within resume_s.
        self._ended: list[tuple[float, float]] = []
        #: (frame s, frequency Hz) of the tracks released (TrackingConfig.release_s) within max_gap_frames + 1 hops.
        self._released: list[tuple[float, float]] = []

    def reset(self) -> list[Track]:
        """Close every open track and return them."""
        closed, self.open = self.open, []
        self.held = []
        self._ended = []
        self._released = []
        return closed

    def update(self, frame: int, time_s: float, frequencies_hz: Sequence[float], levels_db: Sequence[float],
               powers_pa2: Sequence[float], prominences_db: Sequence[float],
               strong: Sequence[bool] | None = None, extend: Extend | None = None) -> list[Track]:
        """Add the peaks of one frame; return the tracks that closed.

        Args:
            frame: frame index (recorded; missed frames are counted from the times).
            time_s: frame time, s.
            frequencies_hz, levels_db, powers_pa2, prominences_db: the peaks
                (Hz, dB, Pa^2, dB; sequences or arrays).
            strong: per peak, whether it passed the narrowband criterion (default: all).
            extend: asked, with the predicted frequencies and gate half widths (Hz) of the
                confirmed tracks that no peak continued, for a peak (frequency Hz, level dB, power
                Pa^2, prominence dB) or None per track, found with a lower bar (see
                :meth:`~squeal_ros.detection.tonal.TonalAnalyzer.continuations`): such a peak
                continues its track as a weak detection. They are kept in :attr:`held`.
        """
        if self.held:
            self.held = []
        if not self.open and len(frequencies_hz) == 0:
            return []
        cfg = self.config
        max_gap = cfg.max_gap_frames
        hop = self.hop_s
        # Frames each open track missed before this one, counted from the times so that a dropout
        # (frames restarting later) counts as the frames it lost.
        skipped = [round((time_s - tr.times_s[-1]) / hop) - 1 for tr in self.open]
        # Few peaks and tracks per frame: plain floats are faster than numpy calls on tiny arrays.
        freqs = [float(f) for f in frequencies_hz]
        flags = [True] * len(freqs) if strong is None else [bool(v) for v in strong]
        peaks = list(zip(freqs, map(float, levels_db), map(float, powers_pa2), map(float, prominences_db), flags))
        pairs = []
        gate_hz, glide = cfg.gate_hz, cfg.glide_rel_per_s
        predicted: dict[int, tuple[float, float]] = {}
        for ti, tr in enumerate(self.open):
            if skipped[ti] > max_gap:
                continue
            fp = tr.predict(time_s)
            gate = gate_hz + glide * fp * (time_s - tr.times_s[-1])
            predicted[ti] = (fp, gate)
            for ci, f in enumerate(freqs):
                d = abs(f - fp)
                if d <= gate:
                    pairs.append((d, ti, ci))
        used_t = [False] * len(self.open)
        used_c = [False] * len(freqs)
        if pairs:
            pairs.sort()
            for _, ti, ci in pairs:
                if used_t[ti] or used_c[ci]:
                    continue
                used_t[ti] = used_c[ci] = True
                self.open[ti].add(frame, time_s, *peaks[ci])
        if extend is not None:
            idle = [ti for ti in predicted if not used_t[ti] and self.confirmed(self.open[ti])]
            if idle:
                found = extend([predicted[ti][0] for ti in idle], [predicted[ti][1] for ti in idle])
                held = [(ti, hp) for ti, hp in zip(idle, found) if hp is not None]
                for ti, hp in held:
                    used_t[ti] = True
                    self.open[ti].add(frame, time_s, *hp, False, True)
                self.held = [hp for _, hp in held]
        closed = []
        still = []
        release = cfg.release_s
        for ti, tr in enumerate(self.open):
            if not used_t[ti]:
                tr.missed = skipped[ti] + 1
                if tr.missed > max_gap:
                    closed.append(tr)
                    continue
            elif release > 0.0 and time_s - tr.strong_end_s > release + 1e-9 and self.confirmed(tr):
                tr.released = True
                self._released.append((time_s, tr.frequencies_hz[-1]))
                closed.append(tr)
                continue
            still.append(tr)
        resume_s = cfg.resume_s
        if resume_s > 0.0:
            for tr in closed:
                # confirmed by itself, not by resuming; a released tone has not dropped out
                if tr.n_strong >= self._strong_frames and not tr.released:
                    self._ended.append((tr.times_s[-1], tr.frequencies_hz[-1]))
            if self._ended:
                self._ended = [e for e in self._ended if time_s - e[0] <= resume_s + 1e-9]
        if self._released:
            reach = (max_gap + 1.5) * hop
            self._released = [e for e in self._released if time_s - e[0] <= reach]
        ended, released, rel = self._ended, self._released, cfg.tone_merge_rel
        for ci, peak in enumerate(peaks):
            if not used_c[ci]:
                tr = Track(self._next_id)
                self._next_id += 1
                tr.add(frame, time_s, *peak)
                f = peak[0]
                if released and any(t_r < time_s and abs(f - fe) <= rel * fe for t_r, fe in released):
                    tr.follows_release = True
                elif ended:
                    tr.resumes = any(abs(f - fe) <= rel * fe for _, fe in ended)
                still.append(tr)
        self.open = still
        return closed

    def confirmed(self, track: Track) -> bool:
        """Whether an (open or closed) track lasted the minimum duration (span plus one hop) and
        passed the narrowband criterion for ``min_strong_s`` (once, where it resumes a squeal:
        :attr:`TrackingConfig.resume_s`)."""
        n = track.n_strong
        return ((n >= self._strong_frames or (track.resumes and n >= 1)) and len(track.frames) >= 2
                and track.span_s() + self.hop_s >= self.config.min_duration_s - 1e-9)


@dataclass
class _Pending:
    track: Track
    start_s: float
    end_s: float


@dataclass
class _Plan:
    """The pending tracks split into strong and weak ones, the strong ones chained into episodes
    (with each episode's latest edge, s, last detection plus one hop, s, that of its tracks not
    released (the reach to a tone that follows a released one), s, and first detection, s),
    per weak track whether a pending strong one overlaps it, and the smallest last detection plus
    hop (with that episode's first detection), edge and end of a weak track no strong one
    overlaps, s (inf when there is none)."""

    strong: list[_Pending]
    weak: list[_Pending]
    episodes: list[list[_Pending]]
    ends: list[float]
    lasts: list[float]
    lasts_kept: list[float]
    firsts: list[float]
    weak_overlapped: list[bool]
    min_last: float
    first_of_min_last: float
    min_end: float
    min_free_weak_end: float


class EventBuilder:
    """Turns closed tracks into squeal events, one per episode.

    A squeal episode is a run of tones without a dropout longer than
    ``episode_gap_s``: tracks whose detections overlap or follow one another
    within that gap are chained into one event (a tone with amplitude modulation and dropouts, tones
    handing over to one another, several tones at once). Only tracks with
    a detection that passed the narrowband criterion chain an episode, and
    the episode needs ``min_strong_s`` of such detections (one where a track
    resumes a squeal that ended within ``resume_s``); a weaker track
    that overlaps an episode joins it as a partner without extending it.
    A track chains from its first detection once any of its detections
    passes: a tone that comes back below the criterion after a dropout (its
    amplitude follows the contact conditions) or a partner tone that rises
    and passes it later continues the episode, so an episode is not settled
    while such a track, started during it or within the gap after its last
    detection, is still open (settled sooner, one squeal was cut in two where
    the returning tone passed the criterion more than ``episode_gap_s`` after
    the dropout: kreischen.wav mixed 10 dB under SR157.wav's pass-by, squeal
    found 64.2 -> 82.6 %). A weak tone open since before the episode does not
    hold it; one that started in it holds its event back until that tone
    closes (at most ``max_event_delay_s``).
    The event is that of the dominant tone (the most energy over the
    episode); tones at integer multiples of it are its harmonics, the
    others its partner tones.

    Args:
        config: the :class:`TrackingConfig`.
        hop_s: frame hop, s.
        edge_fraction: power fraction for start/end (see :class:`TrackingConfig`).
    """

    def __init__(self, config: TrackingConfig, hop_s: float, edge_fraction: float) -> None:
        self.config = config
        self.hop_s = hop_s
        self.edge_fraction = edge_fraction
        self._strong_frames = strong_frames(config.min_strong_s, hop_s)
        self._pending: list[_Pending] = []
        # What settle() derives from the pending tracks alone (closed tracks do not change), kept
        # until the pending list changes: settle() runs every frame, the list changes seldom.
        self._plan: _Plan | None = None

    def add(self, track: Track) -> None:
        """Queue a closed track; tracks shorter than the minimum duration are dropped."""
        start, end = track.edges_s(self.edge_fraction, self.hop_s)
        if len(track.frames) < 2 or end - start < self.config.min_duration_s - 1e-9:
            return
        self._pending.append(_Pending(track, start, end))
        self._plan = None

    def _planned(self) -> _Plan:
        if self._plan is None:
            strong, weak = self._split(self._pending)
            episodes = _chain(strong, self.config.episode_gap_s, self.hop_s)
            # A dropout is the time between detections, less the hop: frames missing.
            ends = [max(p.end_s for p in ep) for ep in episodes]
            lasts = [max(p.track.ruled_end_s for p in ep) + self.hop_s for ep in episodes]
            # The reach of an episode to a tone that follows a released one: its other tracks' (_chain).
            lasts_kept = [max((p.track.ruled_end_s for p in ep if not p.track.released), default=-math.inf)
                          + self.hop_s for ep in episodes]
            firsts = [min(p.track.times_s[0] for p in ep) for ep in episodes]
            overlapped = [any(p.start_s < w.end_s and p.end_s > w.start_s for p in strong) for w in weak]
            free_ends = [w.end_s for w, o in zip(weak, overlapped) if not o]
            min_last = min(lasts, default=math.inf)
            first_of_min_last = firsts[lasts.index(min_last)] if lasts else math.inf
            self._plan = _Plan(strong, weak, episodes, ends, lasts, lasts_kept, firsts, overlapped, min_last,
                               first_of_min_last,
                               min(ends, default=math.inf), min(free_ends, default=math.inf))
        return self._plan

    def settle(self, now_s: float, open_tracks: list[Track], flush: bool = False) -> list[Event]:
        """Events of the episodes that can no longer grow (or all with ``flush``)."""
        if not self._pending:
            return []
        cfg = self.config
        plan = self._planned()
        # Strong open tracks started before an episode's end plus the gap will chain with it; one that
        # follows a released tone, before the end of the episode's other tracks plus the gap (_chain).
        first_open = first_follow = math.inf
        for tr in open_tracks:
            if tr.n_strong > 0:
                if tr.follows_release:
                    first_follow = min(first_follow, tr.times_s[0])
                else:
                    first_open = min(first_open, tr.times_s[0])
        # So will a weak open track that started during the episode or within the gap after its
        # last detection, once it passes the narrowband criterion: the episode's tone faded below
        # the criterion through a dropout and came back, or a partner tone rises (_chain counts a
        # track from its first detection). Until that track closes or passes, the episode can still
        # grow. A weak tone open since before the episode (a faint steady tone) does not hold it.
        # A weak tone at the frequency of a tone just released is that tone's source going on (it
        # holds nothing until it passes the criterion itself).
        weak_starts = [tr.times_s[0] for tr in open_tracks if tr.n_strong == 0 and not tr.follows_release]
        gap = cfg.episode_gap_s

        def resumed(first: float, last: float) -> bool:
            # first: the episode's first detection, s; last: its last one plus one hop, s
            return any(first <= t0 <= last + gap + 1e-9 for t0 in weak_starts)

        if not flush and first_follow == math.inf:
            # (with a strong follower open the episodes are judged one by one below: rare)
            # Nothing settles while the earliest episode still grows and waited no longer than the
            # delay, and the earliest weak track of no episode is reached or recent: the tests below
            # are monotonic in an episode's last detection and end, and in a weak track's end.
            last, end, weak_end = plan.min_last, plan.min_end, plan.min_free_weak_end
            if ((first_open - last <= gap or now_s - last <= gap or last == math.inf
                 or resumed(plan.first_of_min_last, last))
                    and (now_s - end <= cfg.max_event_delay_s or end == math.inf)
                    and (first_open < weak_end or now_s - weak_end <= gap or weak_end == math.inf)):
                return []
        out: list[Event] = []
        done: set[int] = set()
        for ep, end, last, kept, first in zip(plan.episodes, plan.ends, plan.lasts, plan.lasts_kept, plan.firsts):
            growing = (first_open - last <= gap or first_follow - kept <= gap or now_s - last <= gap
                       or resumed(first, last))
            if not flush and growing and now_s - end <= cfg.max_event_delay_s:
                continue
            start = min(p.start_s for p in ep)
            members = ep + [w for w in plan.weak if w.start_s < end and w.end_s > start]
            done.update(id(p) for p in members)
            # (every track of an episode has a strong detection: a resumed one confirms it)
            if sum(p.track.n_strong for p in ep) >= self._strong_frames or any(p.track.resumes for p in ep):
                out.append(self._event(ep, members))
        # A weak track that no strong tone overlaps, pending or open, is no squeal.
        for w, overlapped in zip(plan.weak, plan.weak_overlapped):
            if id(w) in done:
                continue
            reached = min(first_open, first_follow) < w.end_s or overlapped
            if flush or (not reached and now_s - w.end_s > cfg.episode_gap_s):
                done.add(id(w))
        if done:
            self._pending = [p for p in self._pending if id(p) not in done]
            self._plan = None
        return sorted(out, key=lambda e: (e.start_s, e.frequency_hz))

    def _split(self, items: list[_Pending]) -> tuple[list[_Pending], list[_Pending]]:
        strong = [p for p in items if p.track.n_strong > 0]
        weak = [p for p in items if p.track.n_strong == 0]
        return strong, weak

    def _tones(self, members: list[_Pending]) -> list[list[int]]:
        """Indices of ``members`` grouped into tones, lowest first: tracks are one tone when their
        median frequencies lie within ``tone_merge_rel`` (chained), or when one starts, after the
        other's last detection, within ``tone_merge_rel`` of the frequency it ended at (a tone that
        glides on through a dropout)."""
        rel = self.config.tone_merge_rel
        n = len(members)
        parent = list(range(n))

        def root(i: int) -> int:
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        med = [float(np.median(p.track.frequencies_hz)) for p in members]
        order = sorted(range(n), key=lambda i: med[i])
        for a, b in zip(order, order[1:]):
            if med[b] <= med[a] * (1 + rel):
                parent[root(b)] = root(a)
        for i, p in enumerate(members):
            t_end, f_end = p.track.times_s[-1], p.track.frequencies_hz[-1]
            for j, q in enumerate(members):
                if j != i and q.track.times_s[0] > t_end - 1e-9 and abs(q.track.frequencies_hz[0] - f_end) <= rel * f_end:
                    parent[root(j)] = root(i)
        groups: dict[int, list[int]] = {}
        for i in order:
            groups.setdefault(root(i), []).append(i)
        return sorted(groups.values(), key=lambda g: med[g[0]])

    def _harmonic(self, fund: _Pending, other: _Pending) -> bool:
        """Whether ``other`` is at k f (2 <= k <= max_harmonic) of ``fund`` over their common time."""
        cfg = self.config
        ratio = _overlap_ratio(fund, other, cfg.min_overlap)
        if ratio is None:
            return False
        k = round(ratio)
        return 2 <= k <= cfg.max_harmonic and abs(ratio - k) <= cfg.harmonic_tolerance_rel * k

    def _event(self, episode: list[_Pending], members: list[_Pending]) -> Event:
        tones = self._tones(members)
        energy = [sum(float(np.sum(members[i].track.powers_pa2)) for i in tone) for tone in tones]
        dom = tones[int(np.argmax(energy))]           # argmax: the lowest tone on ties
        harmonics, partners = [], []
        for tone in tones:
            if tone is dom:
                continue
            f = float(np.median(np.concatenate([members[i].track.frequencies_hz for i in tone])))
            # A harmonic follows the dominant tone in time: k f over their common time, track by track
            # (medians over the whole episode would mix a glide's fragments).
            if any(self._harmonic(members[d], members[i]) for i in tone for d in dom):
                harmonics.append(f)
            else:
                partners.append(f)
        peak = max((members[i] for i in dom), key=lambda p: max(p.track.powers_pa2))
        tr = peak.track
        i = int(np.argmax(tr.powers_pa2))
        dom_f = np.concatenate([members[j].track.frequencies_hz for j in dom])
        frames = {fr for p in members for fr in p.track.frames}
        return Event(start_s=min(p.start_s for p in episode), end_s=max(p.end_s for p in episode), kind='squeal',
                     frequency_hz=tr.frequencies_hz[i], level_db=tr.levels_db[i],
                     prominence_db=float(max(max(p.track.prominences_db) for p in members)),
                     harmonics_hz=tuple(sorted(harmonics)), partner_tones_hz=tuple(sorted(partners)),
                     frequency_min_hz=float(np.min(dom_f)), frequency_max_hz=float(np.max(dom_f)),
                     n_frames=len(frames), track_id=tr.id, history=_history([members[j].track for j in dom]))


def _history(tracks: list[Track]) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...], tuple[bool, ...]]:
    """(times_s, frequencies_hz, levels_db, held) of a tone's fragments, in time order."""
    t = np.concatenate([tr.times_s for tr in tracks])
    f = np.concatenate([tr.frequencies_hz for tr in tracks])
    lv = np.concatenate([tr.levels_db for tr in tracks])
    held = np.concatenate([np.asarray(tr.held, dtype=bool) for tr in tracks])
    order = np.argsort(t, kind='stable')
    return (tuple(t[order].tolist()), tuple(f[order].tolist()), tuple(lv[order].tolist()),
            tuple(held[order].tolist()))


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


def _chain(items: list[_Pending], gap_s: float, hop_s: float) -> list[list[_Pending]]:
    """Groups of tracks whose detections overlap or leave at most ``gap_s`` without a detection
    between them (frames missing: the time between two detections less one hop), in time order.

    The dropout is judged on the detections, not on the tracks' power-crossing edges: a tone that
    fades before a dropout has its edge where the fade began, but it was there until its last
    detection. Its last detection that passed the tonal rules: the continuing peaks that follow a
    tone down its audible decay (:attr:`Track.held`) extend its event, not the reach of the
    episode to the next tone (a bell's decaying partials would otherwise chain with a squeal that
    starts 0.15 s after them).
    """
    out: list[list[_Pending]] = []
    last = last_kept = -math.inf   # last_kept: of the tracks not released (TrackingConfig.release_s)
    for p in sorted(items, key=lambda q: q.track.times_s[0]):
        # A tone that follows a released one is another source: the released track does not reach it.
        reach = last_kept if p.track.follows_release else last
        if not (out and p.track.times_s[0] - hop_s - reach <= gap_s + 1e-9):
            out.append([])
            last = last_kept = -math.inf
        out[-1].append(p)
        last = max(last, p.track.ruled_end_s)
        if not p.track.released:
            last_kept = max(last_kept, p.track.ruled_end_s)
    return out
