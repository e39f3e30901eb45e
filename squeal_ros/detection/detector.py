"""The squeal detector: audio blocks in, tones, events and friction-modifier requests out.

:class:`Detector` chains the input conditioning
(:class:`~squeal_ros.detection.audio.AudioConditioner`), the streaming
spectrum (:class:`~squeal_ros.detection.spectrum.StreamingSpectrum`), the
tonal rules (:mod:`~squeal_ros.detection.tonal`), tone tracking and events
(:mod:`~squeal_ros.detection.tracking`), flanging
(:mod:`~squeal_ros.detection.flanging`), matching with predicted tones
(:mod:`~squeal_ros.detection.matching`) and the friction-modifier decision
(:mod:`~squeal_ros.detection.decision`).

Everything after the conditioner works frame by frame on stream time, so
the results do not depend on how the stream is cut into blocks (except
which frames count as clipped: a frame is clipped when its window overlaps
a block with clipped samples). A bad block never raises: it is reported in
:attr:`DetectorUpdate.report`, counts as invalid input for the decision, and
the next good block is processed normally. A block whose sample rate
differs from the configured one is refused and the detector reconfigures
itself to the new rate (open tracks are closed; stream time continues).
"""
from __future__ import annotations

import math
from bisect import bisect_left
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from functools import partial

import numpy as np
from numpy.typing import ArrayLike

from squeal_ros.detection.audio import AudioConditioner, AudioConfig, BlockReport, IssueKind
from squeal_ros.detection.decision import DecisionConfig, FrictionModifierDecision, Request, Suppression
from squeal_ros.detection.doppler import glide_duration_s, source_frequency, track_ratios
from squeal_ros.detection.flanging import FlangingAnalyzer, FlangingConfig, FlangingSegmenter
from squeal_ros.detection.matching import (
    Match,
    MatchingConfig,
    PredictedSet,
    PredictedTone,
    match_frequency,
    match_source,
)
from squeal_ros.detection.spectrum import FrameBatch, SpectrumConfig, StreamingSpectrum
from squeal_ros.detection.struck import StrikeMemory
from squeal_ros.detection.tonal import TonalAnalyzer, TonalConfig
from squeal_ros.detection.tracking import (
    Event,
    EventBuilder,
    ToneTracker,
    Track,
    TrackingConfig,
    edge_power_fraction,
    ruled_detections,
)
from squeal_ros.validation import SAMPLE_RATE_RANGE_HZ, ParameterError, check_real, check_speed

__all__ = ['Detector', 'DetectorConfig', 'DetectorUpdate', 'FrameResult', 'TrackState']

#: An open track's source frequency is re-estimated from its glide after at least this many frames.
_SOURCE_EVERY_FRAMES = 20
#: A live track's Doppler-window match is renewed after this many frames (its glide so far narrows the window).
_RATIOS_EVERY_FRAMES = 4
#: Struck cycles that refuse a live track's match (two: a bell struck every 1.5 s is refused
#: 1.8 s after its first strike, before the decision's 2 s); an event's match needs three.
_LIVE_STRIKES = 2
#: Under policy any_tonal a live track's struck-tone verdict is renewed after this many more
#: detections (0.5 s; a judgement costs about 150 us on a 5 s track).
_STRUCK_EVERY_FRAMES = 10


def _squeal_detail(tr: Track, m: Match | None) -> dict[str, object]:
    """The facts on the squeal of a frame that the decision keeps for its reasons: the describing
    track's latest frequency (Hz) and level (dB), its id, and its match."""
    detail: dict[str, object] = {'frequency_hz': round(tr.frequencies_hz[-1], 3),
                                 'level_db': round(tr.levels_db[-1], 2), 'track_id': tr.id}
    if m is not None:
        detail.update(matched_frequency_hz=round(m.predicted_frequency_hz, 3), label=m.tone.label,
                      harmonic=m.harmonic, confidence=round(m.confidence, 3))
    return detail


@dataclass(frozen=True)
class DetectorConfig:
    """Everything the detector needs.

    Attributes:
        sample_rate_hz: sample rate of the input, Hz.
        sensitivity_pa_per_unit: Pa per input unit (1.0 for samples in Pa).
        full_scale: clipping threshold in input units, or None (see
            :class:`~squeal_ros.detection.audio.AudioConfig`).
        resolution_hz: narrowband resolution bound, Hz (<= 6; see :class:`~squeal_ros.detection.spectrum.SpectrumConfig`).
        hop_s: frame hop, s (<= 0.05).
        precision: FFT precision of the spectrum, ``'single'`` or ``'double'``.
        highpass_hz: corner of the conditioner's DC-removing first-order
            high-pass, Hz, [0, 20]; 0 (the default) leaves it out. Every
            output of the detector comes from the Hann-windowed spectra, and
            the periodic Hann window puts a DC offset in bins 0 and 1 only
            (0 and 5.9 Hz at 48 kHz: below the lowest band edge, 22 Hz, and
            weighted by less than -100 dB in LA), while the high-pass costs
            about a tenth of the processing. A test holds the outputs with
            a 2 Pa DC offset, with and without the 2 Hz high-pass, to the
            same events and every band of 25 Hz and above within 0.05 dB
            of those without offset (0.1 dB with the high-pass, whose own
            response is -0.03 dB at the 22 Hz band edge). Set 2 Hz to
            condition the pressure for other uses (drift, infrasound).
        activity_level_db: A-weighted frame level above which the site counts
            as active (a train passing), dB re 20 uPa; None: only squeal and
            flanging count as activity.
        tonal, tracking, flanging, matching, decision: the stages' parameters.
    """

    sample_rate_hz: float = 48000.0
    sensitivity_pa_per_unit: float = 1.0
    full_scale: float | None = None
    resolution_hz: float = 48000.0 / 8192
    hop_s: float = 0.05
    precision: str = 'single'
    highpass_hz: float = 0.0
    activity_level_db: float | None = None
    tonal: TonalConfig = field(default_factory=TonalConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    flanging: FlangingConfig = field(default_factory=FlangingConfig)
    matching: MatchingConfig = field(default_factory=MatchingConfig)
    decision: DecisionConfig = field(default_factory=DecisionConfig)

    def __post_init__(self) -> None:
        # The stage configs check their own fields; these build them to check the rest now.
        self.audio_config(self.sample_rate_hz)
        self.spectrum_config(self.sample_rate_hz)
        if self.activity_level_db is not None:
            check_real('detector.activity_level_db', self.activity_level_db, -300.0, 200.0, unit='dB')
        for name, cls in (('tonal', TonalConfig), ('tracking', TrackingConfig), ('flanging', FlangingConfig),
                          ('matching', MatchingConfig), ('decision', DecisionConfig)):
            if not isinstance(getattr(self, name), cls):
                raise ParameterError(f'detector.{name}', type(getattr(self, name)).__name__, f'a {cls.__name__}')

    def audio_config(self, sample_rate_hz: float) -> AudioConfig:
        """The conditioner's configuration at ``sample_rate_hz``."""
        return AudioConfig(sample_rate_hz=sample_rate_hz, sensitivity_pa_per_unit=self.sensitivity_pa_per_unit,
                           full_scale=self.full_scale, highpass_hz=self.highpass_hz)

    def spectrum_config(self, sample_rate_hz: float) -> SpectrumConfig:
        """The spectrum's configuration at ``sample_rate_hz`` (band up to the tonal f_max)."""
        return SpectrumConfig(sample_rate_hz=sample_rate_hz, resolution_hz=self.resolution_hz, hop_s=self.hop_s,
                              f_max_hz=max(self.tonal.f_max_hz, self.flanging.high_hz), precision=self.precision)


@dataclass(frozen=True)
class FrameResult:
    """What one analysed frame showed.

    Attributes:
        time_s: frame centre, s of stream time.
        la_db: A-weighted frame level, dB re 20 uPa.
        tone_frequencies_hz, tone_levels_db, tone_prominences_db: the tonal
            peaks that passed the rules and those that continued a confirmed tone while it stayed
            audible (:meth:`~squeal_ros.detection.tonal.TonalAnalyzer.continuations`), in frequency
            order (Hz, dB re 20 uPa, dB).
        flanging: the frame is flanging.
        flanging_ratio_db: broadband-floor high/low band-power ratio, dB.
        squeal: a confirmed tone track is present.
        matched: such a track matches a predicted tone.
        clipped: the frame's window overlaps clipped input.
    """

    time_s: float
    la_db: float
    tone_frequencies_hz: tuple[float, ...]
    tone_levels_db: tuple[float, ...]
    tone_prominences_db: tuple[float, ...]
    flanging: bool
    flanging_ratio_db: float
    squeal: bool
    matched: bool
    clipped: bool


@dataclass(frozen=True)
class TrackState:
    """An open tone track.

    Attributes:
        track_id: track number.
        start_s: time of its first detection, s.
        last_s: time of its last detection, s.
        frequency_hz: latest frequency, Hz.
        level_db: latest level, dB re 20 uPa.
        confirmed: it lasted the minimum duration.
        matched_frequency_hz: predicted frequency it matches, Hz, or None.
    """

    track_id: int
    start_s: float
    last_s: float
    frequency_hz: float
    level_db: float
    confirmed: bool
    matched_frequency_hz: float | None


@dataclass(frozen=True)
class DetectorUpdate:
    """Result of one :meth:`Detector.push` (or :meth:`Detector.finish`).

    Attributes:
        report: the block's input report (None for finish()).
        frames: the frames completed by the block.
        events: events closed during the block.
        open_tracks: tracks still open after the block.
        requests: friction-modifier requests made during the block.
        suppressed: requests that were due but blocked.
        state: decision state after the block.
    """

    report: BlockReport | None
    frames: tuple[FrameResult, ...]
    events: tuple[Event, ...]
    open_tracks: tuple[TrackState, ...]
    requests: tuple[Request, ...]
    suppressed: tuple[Suppression, ...]
    state: str


class Detector:
    """Streaming squeal detector.

    Args:
        config: the :class:`DetectorConfig`.
        clock: optional "now" in stream seconds for the staleness check of the decision.
    """

    def __init__(self, config: DetectorConfig | None = None, clock: Callable[[], float] | None = None) -> None:
        self.config = config if config is not None else DetectorConfig()
        if not isinstance(self.config, DetectorConfig):
            raise ParameterError('config', type(config).__name__, 'a DetectorConfig')
        self.decision = FrictionModifierDecision(self.config.decision, clock)
        self._tones: tuple[PredictedTone, ...] = ()
        self._predicted = PredictedSet((), self.config.matching)  # the tones prepared for matching
        self._speed = 0.0
        self._glide_s = glide_duration_s(0.0, self.config.matching.receiver_distance_m)  # track that shows a glide
        self._match_epoch = 0  # bumped when tones or speed change: invalidates the tracks' match caches
        self.requests: list[Request] = []
        self._time_base = 0.0
        self._sample_base = 0
        self._last_time = 0.0
        self._build(float(self.config.sample_rate_hz))

    # --- configuration -----------------------------------------------------------
    def _build(self, sample_rate_hz: float) -> None:
        cfg = self.config
        self.sample_rate_hz = sample_rate_hz
        self.conditioner = AudioConditioner(cfg.audio_config(sample_rate_hz))
        self.spectrum = StreamingSpectrum(cfg.spectrum_config(sample_rate_hz))
        sp = self.spectrum
        self.hop_s = sp.hop / sample_rate_hz
        self.tonal = TonalAnalyzer(cfg.tonal, sp.frequencies_hz, sp.band_centres_hz, sp.config.window)
        self.tracker = ToneTracker(cfg.tracking, self.hop_s)
        fraction = cfg.tracking.edge_fraction or edge_power_fraction(sp.config.window, cfg.tonal.tone_half_width_bins)
        self.builder = EventBuilder(cfg.tracking, self.hop_s, fraction)
        self.flanging = FlangingSegmenter(cfg.flanging, self.hop_s)
        self.flanging_analyzer = FlangingAnalyzer(cfg.flanging, sp.frequencies_hz, self.hop_s, sample_rate_hz)
        self.strikes = StrikeMemory(self.hop_s)
        self._clipped: list[tuple[int, int]] = []
        self._rebased = False

    @property
    def flanging_judged(self) -> bool:
        """Whether flanging is judged at all: the rule is enabled and the sample rate leaves it
        enough of its high band (:attr:`FlangingAnalyzer.judged`; not at 8 kHz). Where it is not,
        a flanging time of 0 s means nothing: reports say "not judged"."""
        return self.config.flanging.enabled and self.flanging_analyzer.judged

    def set_predicted(self, tones: Sequence[PredictedTone]) -> None:
        """Replace the predicted tones used for matching."""
        tones = tuple(tones)
        for i, t in enumerate(tones):
            if not isinstance(t, PredictedTone):
                raise ParameterError(f'tones[{i}]', type(t).__name__, 'a PredictedTone')
        self._tones = tones
        self._predicted = PredictedSet(tones, self.config.matching)
        self._match_epoch += 1

    def set_speed(self, speed_m_s: float) -> None:
        """Train speed, m/s, for the Doppler tolerance of a wayside microphone."""
        speed = check_speed(speed_m_s)
        if speed == self._speed:
            # An unchanged speed (the speed topic repeats it) leaves the tracks' matches valid: the
            # glide fits then follow their own schedule, not the rate of the speed messages.
            return
        self._speed = speed
        self._glide_s = glide_duration_s(self._speed, self.config.matching.receiver_distance_m)
        self._match_epoch += 1

    def train_start(self, time_s: float | None = None) -> None:
        """Explicit train boundary (``decision.segmentation = 'explicit'``): a train starts.

        Args:
            time_s: stream time, s; default the latest frame time.
        """
        self.decision.train_start(self._last_time if time_s is None else float(time_s))

    def train_end(self, time_s: float | None = None) -> DetectorUpdate:
        """Explicit train boundary: the train ended; the update carries a recurrence request, if any."""
        requests, suppressed = self.decision.train_end(self._last_time if time_s is None else float(time_s))
        return self._update(None, (), [], list(requests), list(suppressed))

    @property
    def predicted(self) -> tuple[PredictedTone, ...]:
        """The predicted tones."""
        return self._tones

    # --- streaming ------------------------------------------------------------------
    def push(self, samples: ArrayLike, sample_rate_hz: float | None = None,
             first_sample: int | None = None) -> DetectorUpdate:
        """Process one block of samples (input units; see :class:`DetectorConfig`).

        Args:
            samples: 1-D block.
            sample_rate_hz: the block's sample rate, Hz, if the source states it.
            first_sample: the block's first sample index in the source's numbering.
        """
        first = first_sample
        if first_sample is not None:
            integral = isinstance(first_sample, (int, np.integer)) and not isinstance(first_sample, bool)
            if not self._rebased:
                # The conditioner counts from 0 (also after a reconfiguration): map the source's numbering.
                self._sample_base = int(first_sample) if integral and first_sample >= 0 else 0
                self._rebased = True
            if integral:
                first = int(first_sample) - self._sample_base
        pressure, report = self.conditioner.push(samples, sample_rate_hz, first)
        events: list[Event] = []
        requests: list[Request] = []
        suppressed: list[Suppression] = []
        issues = report.issues   # a clean block (the usual one) has none to look through
        if issues and report.has(IssueKind.SAMPLE_RATE):
            self._reconfigure(sample_rate_hz, events)
        if pressure.size == 0:
            t = self._stream_time(report.start_sample + report.n_samples)
            r, s = self.decision.observe(max(t, self._last_time), squeal=False, valid=False)
            requests += r
            suppressed += s
            return self._update(report, (), events, requests, suppressed)
        if issues and report.clipped:
            self._clipped.append((report.start_sample, report.start_sample + report.n_samples))
        frames = self.spectrum.push_batch(pressure, start_sample=report.start_sample)
        results = self._process(frames, events, requests, suppressed)
        return self._update(report, results, events, requests, suppressed)

    def finish(self) -> DetectorUpdate:
        """End of stream: close open tracks and runs; the update holds the final events."""
        events: list[Event] = []
        self._close_all(events)
        requests, suppressed = self.decision.finish(self._last_time)
        return self._update(None, (), events, list(requests), list(suppressed))

    # --- internals --------------------------------------------------------------------
    def _stream_time(self, sample: int) -> float:
        return self._time_base + sample / self.sample_rate_hz

    def _reconfigure(self, sample_rate_hz: float | None, events: list[Event]) -> None:
        try:
            rate = float(sample_rate_hz)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            return
        lo, hi = SAMPLE_RATE_RANGE_HZ
        if not (math.isfinite(rate) and lo <= rate <= hi):
            return  # an impossible rate is refused and forgotten
        self._close_all(events)
        self._time_base = self._stream_time(self.conditioner.next_sample)
        self._build(rate)

    def _close_all(self, events: list[Event]) -> None:
        for tr in self.tracker.reset():
            self.builder.add(tr)
            self.strikes.add(*tr.ruled())
        events += self.builder.settle(self._last_time, [], flush=True)
        events += self.flanging.finish()
        events[:] = self._matched_all(events)

    def _matched_all(self, events: list[Event]) -> list[Event]:
        """Events with their source frequency and match; simultaneous events can be each other's fundamental.
        A squeal event whose dominant tone is a struck tone (:mod:`squeal_ros.detection.struck`) becomes
        kind ``'struck'``, unmatched."""
        sourced = [self._sourced(e) for e in events]
        out = []
        for e in sourced:
            others = [o.source_frequency_hz for o in sourced if o is not e and o.kind == 'squeal'
                      and o.start_s < e.end_s and e.start_s < o.end_s and o.source_method == e.source_method]
            if e.kind == 'squeal' and e.partner_tones_hz and e.history and e.source_frequency_hz is not None:
                # The episode's other tones, at the event's ratio of source to received frequency
                # (one Doppler factor for all the tones of a wheel).
                scale = e.source_frequency_hz / float(np.median(e.history[1]))
                others += [scale * f for f in e.partner_tones_hz]
            struck = (self.strikes.judge(*ruled_detections(*e.history[:4]))
                      if e.kind == 'squeal' and len(e.history) >= 4 else None)
            if struck is not None:
                # A struck resonator (a bell, a wheel ringing after impacts) is no squeal: not matched,
                # and its time is not squeal time (squeal durations and shares count kind 'squeal').
                out.append(replace(e, kind='struck',
                                   source_note='; '.join(n for n in (e.source_note, struck.note) if n)))
            else:
                out.append(self._matched(e, others))
        return out

    def _sourced(self, event: Event) -> Event:
        if event.kind != 'squeal' or event.source_method is not None or not event.history:
            return event
        cfg = self.config.matching
        src = source_frequency(event.history[0], event.history[1], cfg.mounting, self._speed, cfg.receiver_distance_m,
                               peak_frequency_hz=event.frequency_hz, audible_range_m=cfg.audible_range_m)
        return replace(event, source_frequency_hz=src.frequency_hz, source_method=src.method,
                       source_note=src.note or None, implied_speed_m_s=src.implied_speed_m_s)

    def _matched(self, event: Event, simultaneous_hz: Sequence[float | None] = ()) -> Event:
        if event.kind != 'squeal' or event.matched_frequency_hz is not None:
            return event
        cfg = self.config.matching
        if event.source_method == 'stationary':
            return event  # not a wheel of the passing train (its source_note says so)
        others = [f for f in simultaneous_hz if f is not None]
        src_hz = event.source_frequency_hz
        resolved = event.source_method in ('glide', 'onboard') and src_hz is not None
        if resolved and src_hz is not None:
            m = match_source(src_hz, event.level_db, self._predicted, cfg, others)
        else:
            m = self._window_match(event.frequency_hz, event.level_db, others, event.history,
                                   (0.0, 0.25, 0.5, 0.75, 1.0))
        if m is None and event.partner_tones_hz:
            m = self._partner_match(event, resolved)
        if m is None:
            return event
        return replace(event, matched_frequency_hz=m.predicted_frequency_hz, matched_label=m.tone.label,
                       matched_harmonic=m.harmonic, frequency_error_hz=m.frequency_error_hz,
                       level_difference_db=m.level_difference_db, matched_rank=m.rank,
                       frequency_error_percent=m.frequency_error_percent, match_confidence=m.confidence)

    def _partner_match(self, event: Event, resolved: bool) -> Match | None:
        """The most confident match of one of the event's partner tones with a predicted fundamental.

        A wheel often squeals at two modes at once, and the dominant one (most energy) need not be
        predicted: the event is squeal of the wheel if any of its tones is. A partner tone matches a
        fundamental only (a harmonic needs its own fundamental, which would be the partner); its
        source frequency is its median at the event's ratio of source to received frequency (one
        Doppler factor for the tones of a wheel), else it is matched within the Doppler window.
        """
        cfg = self.config.matching
        scale = 1.0
        if resolved and event.history and event.source_frequency_hz is not None:
            scale = event.source_frequency_hz / float(np.median(event.history[1]))
        best: Match | None = None
        for f in event.partner_tones_hz:
            if resolved:
                m = match_source(scale * f, None, self._predicted, cfg)
            else:
                m = match_frequency(f, None, self._predicted, self._speed, cfg)
            if m is not None and m.harmonic == 1 and m.tone.harmonic_of_hz is None and (
                    best is None or m.confidence > best.confidence):
                best = m
        return best

    def _frame_clipped(self, centre_sample: float) -> bool:
        half = self.spectrum.nfft / 2.0
        lo, hi = centre_sample - half, centre_sample + half
        self._clipped = [c for c in self._clipped if c[1] > lo - self.spectrum.nfft]
        return any(a < hi and b > lo for a, b in self._clipped)

    def _process(self, frames: FrameBatch, events: list[Event], requests: list[Request],
                 suppressed: list[Suppression]) -> tuple[FrameResult, ...]:
        n_frames = len(frames)
        if not n_frames:
            return ()
        cfg = self.config
        power = frames.power_pa2
        cands = self.tonal.analyse(power, frames.band_levels_db)
        fl = self.flanging_analyzer.push(power)
        # Python lists: the per-frame loop below slices them many times (and the rows, sorted,
        # give each frame's candidates by bisection).
        rows = cands.row.tolist()
        f_all: list[float] = []
        l_all: list[float] = []
        w_all: list[float] = []
        p_all: list[float] = []
        s_all: list[bool] = []
        if not rows:
            # No peak in the block (quiet stretches, most 100 ms blocks): no columns to convert.
            bounds = [0] * (n_frames + 1)
        else:
            bounds = [bisect_left(rows, j) for j in range(n_frames)] + [len(rows)]
            f_all, l_all = cands.frequency_hz.tolist(), cands.level_db.tolist()
            w_all, p_all = cands.power_pa2.tolist(), cands.prominence_db.tolist()
            # The narrowband criterion that may start a tone (TrackingConfig.min_strong_s); the
            # band rule alone only continues one, unless it is the only rule (float comparisons:
            # numpy's >= on the same float64 values, NaN false).
            if cfg.tonal.use_tnr:
                s_all = [a >= b for a, b in zip(cands.tnr_db.tolist(), cands.tnr_criterion_db.tolist())]
            else:
                s_all = [a >= b for a, b in zip(cands.band_excess_db.tolist(), cands.band_criterion_db.tolist())]
        starts, holds, ratios = fl.start.tolist(), fl.hold.tolist(), fl.ratio_db.tolist()
        highs, centroids = fl.high_level_db.tolist(), fl.centroid_hz.tolist()
        activity_db = cfg.activity_level_db
        la_all = frames.la_db.tolist()
        index0 = frames.first_index
        time_base = self._time_base
        # Bound methods once per block: the loop runs 20 times per second of audio.
        tracker, builder, strikes, flanging = self.tracker, self.builder, self.strikes, self.flanging
        track_update, flanging_update, observe = tracker.update, flanging.update, self.decision.observe
        counts = self.decision.counts
        delay_s = self.flanging_analyzer.delay_s
        holding = cfg.tonal.continue_audibility_db is not None
        continuations = self.tonal.continuations
        out = []
        for j, time_s in enumerate(frames.times_s.tolist()):
            t = time_base + time_s
            la = la_all[j]
            a, b = bounds[j], bounds[j + 1]
            extend = partial(continuations, power[j]) if holding and tracker.open else None
            if a < b:
                freqs, levels, proms = tuple(f_all[a:b]), tuple(l_all[a:b]), tuple(p_all[a:b])
                closed = track_update(index0 + j, t, freqs, levels, w_all[a:b], proms, s_all[a:b], extend)
            else:
                freqs = levels = proms = ()
                closed = track_update(index0 + j, t, (), (), (), (), (), extend) if tracker.open else []
            if tracker.held:
                # The frame's tones: its candidates and the peaks that continued confirmed tones.
                tones = sorted(zip(freqs + tuple(h[0] for h in tracker.held), levels + tuple(h[1] for h in tracker.held),
                                   proms + tuple(h[3] for h in tracker.held)))
                freqs, levels, proms = (tuple(c) for c in zip(*tones))
            for tr in closed:
                builder.add(tr)
                strikes.add(*tr.ruled())
            open_tracks = tracker.open   # as the update left them, for the rest of the frame
            if starts[j] or holds[j] or flanging.open:
                new, flag = flanging_update(t - delay_s, starts[j], ratios[j], highs[j], centroids[j], holds[j])
            else:
                new, flag = [], False   # what update() returns for it, without the call
            settled = builder.settle(t, open_tracks)
            if new or settled:
                events += self._matched_all(new + settled)
            detail = None
            if open_tracks:
                squeal, matched, loudest, match, confidence = self._squeal_state(open_tracks)
                if loudest is not None and counts(squeal, matched, confidence):
                    # The decision keeps the facts of the squeal it counts only: built for that alone.
                    detail = _squeal_detail(loudest, match)
            else:
                squeal, matched, confidence = False, False, 0.0
            clipped = self._frame_clipped((t - time_base) * self.sample_rate_hz) if self._clipped else False
            active = flag or (activity_db is not None and la >= activity_db)
            r, s = observe(t, squeal=squeal, matched=matched, activity=active, valid=True,
                           clipped=clipped, detail=detail, match_confidence=confidence)
            if r:
                requests += r
            if s:
                suppressed += s
            self._last_time = t
            out.append(FrameResult(t, la, freqs, levels, proms, flag, ratios[j], squeal, matched, clipped))
        return tuple(out)

    def _squeal_state(self, open_tracks: list[Track]) -> tuple[bool, bool, Track | None, Match | None, float]:
        """Whether a confirmed track of the open ones is present now, whether one matches, the track that
        describes the squeal (the loudest matched one, else the loudest; None without squeal) and its
        match, the best match confidence."""
        confirmed = self.tracker.confirmed
        live = [tr for tr in open_tracks if tr.missed == 0 and confirmed(tr)]
        if live and self.decision.config.policy == 'any_tonal':
            # Any tone counts there: a struck one (a bell) is refused here, as its match is under
            # policy matched (where this judgement would change nothing and is not made).
            live = [tr for tr in live if not self._struck_live(tr)]
        if not live:
            return False, False, None, None, 0.0
        if len(live) == 1:
            # The usual case: one tone, heard alone (no simultaneous frequencies to match against).
            tr = live[0]
            m = self._track_match(tr, [])
            return True, m is not None, tr, m, 0.0 if m is None else max(0.0, m.confidence)
        best: tuple[tuple, Track, Match | None] | None = None
        matched_any = False
        confidence = 0.0
        # A track's own frequency among the simultaneous ones is harmless: f/k never equals f for k >= 2.
        heard = [o.frequencies_hz[-1] for o in live]
        for tr in live:
            m = self._track_match(tr, heard)
            matched_any |= m is not None
            confidence = max(confidence, 0.0 if m is None else m.confidence)
            # The loudest matched track describes the squeal; unmatched ones only if none matches.
            key = (m is not None, tr.levels_db[-1])
            if best is None or key > best[0]:
                best = (key, tr, m)
        assert best is not None
        return True, matched_any, best[1], best[2], confidence

    def _track_match(self, tr: Track, simultaneous_hz: Sequence[float] = ()) -> Match | None:
        """Match of an open track's latest frequency.

        Wayside, once the track has lasted long enough to show its glide, by the
        source frequency of the glide so far (a track that does not glide is a
        stationary source and matches nothing; re-estimated after
        :data:`_SOURCE_EVERY_FRAMES` more frames or half as many frames again,
        whichever is more, until it is settled: a glide seen up to 2 d / V past its
        pass time; a flat track is fitted again as it grows, since a wheel heard from
        far away glides only once it comes near); before that, within the Doppler window
        (re-computed when the frequency moved by 0.1 %).
        """
        if not self._predicted.tones:
            return None   # nothing to match: no glide fit for it (the events' source comes from _sourced)
        f = tr.frequencies_hz[-1]
        cfg = self.config.matching
        n = len(tr.frames)
        cache = tr.match_cache if tr.match_cache is not None and tr.match_cache[2] == self._match_epoch else None
        src = None if cache is None else cache[4]
        if cache is not None and src is not None:
            if n - cache[3] < max(_SOURCE_EVERY_FRAMES, cache[3] // 2):
                return cache[1]   # the source frequency of the glide so far still holds
            if (src.method == 'glide' and src.pass_time_s is not None and cache[3]
                    and tr.times_s[cache[3] - 1] - src.pass_time_s >= self._glide_s):
                return cache[1]   # settled: a glide seen well past its pass time
        m: Match | None
        if cfg.mounting == 'wayside' and tr.times_s[-1] - tr.times_s[0] >= self._glide_s:
            times, freqs, _ = tr.arrays()
            src = source_frequency(times, freqs, 'wayside', self._speed, cfg.receiver_distance_m, f,
                                   audible_range_m=cfg.audible_range_m)
            if src.method == 'stationary':
                m = None
            elif src.method == 'glide':
                m = match_source(src.frequency_hz, tr.levels_db[-1], self._predicted, cfg, simultaneous_hz)
            else:
                m = self._window_match(f, tr.levels_db[-1], simultaneous_hz, (tr.times_s, tr.frequencies_hz))
            m = self._unstruck(tr, m)
            tr.match_cache = (f, m, self._match_epoch, n, src)
            return m
        # A match is renewed as the track grows (its glide, its strikes can refuse it); no match stays.
        if cache is not None and abs(f - cache[0]) <= 1e-3 * f and (cache[1] is None
                                                                   or n - cache[3] < _RATIOS_EVERY_FRAMES):
            return cache[1]
        m = self._window_match(f, tr.levels_db[-1], simultaneous_hz, (tr.times_s, tr.frequencies_hz),
                               was_matched=cache is not None and cache[1] is not None)
        m = self._unstruck(tr, m)
        tr.match_cache = (f, m, self._match_epoch, n, None)
        return m

    def _unstruck(self, tr: Track, m: Match | None) -> Match | None:
        """The match, unless the track (with the earlier strikes at its frequency) is a struck tone."""
        if m is None or self.strikes.judge(*tr.ruled(), _LIVE_STRIKES) is None:
            return m
        return None

    def _struck_live(self, tr: Track) -> bool:
        """Whether an open track, with the strikes remembered at its frequency, is a struck tone
        (:data:`_LIVE_STRIKES` struck cycles), judged again once it has :data:`_STRUCK_EVERY_FRAMES`
        more detections (the verdict is kept on the track: a judgement reads its whole level history)."""
        n = len(tr.frames)
        c = tr.struck_cache
        if c is not None and n - c[0] < _STRUCK_EVERY_FRAMES:
            return c[1]
        verdict = self.strikes.judge(*tr.ruled(), _LIVE_STRIKES) is not None
        tr.struck_cache = (n, verdict)
        return verdict

    def _window_match(self, f: float, level_db: float | None, simultaneous_hz: Sequence[float], history: tuple,
                      moments: Sequence[float] = (1.0,), was_matched: bool = False) -> Match | None:
        """Doppler-window match of a track's frequency, within the ratios its glide allows (doppler.track_ratios).

        The ratios only narrow the window: unless the track matched before, the whole window is
        tried first and the ratios computed only if it matches.
        """
        cfg = self.config.matching
        m = None
        if not was_matched:
            m = match_frequency(f, level_db, self._predicted, self._speed, cfg, simultaneous_hz)
            if m is None:
                return None
        ratios = None
        if cfg.mounting == 'wayside' and len(history) >= 2:
            ratios = track_ratios(history[0], history[1], self._speed, cfg.receiver_distance_m,
                                  self.spectrum.bin_spacing_hz, cfg.speed_tolerance_rel, cfg.glide_distance_factor,
                                  moments)
        if ratios is None and m is not None:
            return m
        return match_frequency(f, level_db, self._predicted, self._speed, cfg, simultaneous_hz, ratios)

    def _open_states(self) -> tuple[TrackState, ...]:
        out = []
        for tr in self.tracker.open:
            # The report reads the match without keeping it: a cache entry made here, at a push
            # boundary and without the simultaneous tones, would move the frames' re-match schedule
            # to wherever the stream is cut into blocks (one frame's matched flag differed between
            # 1 s and 100 ms blocks on bench_detection's scene).
            kept = tr.match_cache
            m = self._track_match(tr)
            tr.match_cache = kept
            out.append(TrackState(tr.id, tr.times_s[0], tr.times_s[-1], tr.frequencies_hz[-1], tr.levels_db[-1],
                                  self.tracker.confirmed(tr),
                                  None if m is None else m.predicted_frequency_hz))
        return tuple(out)

    def _update(self, report, frames, events, requests, suppressed) -> DetectorUpdate:
        if requests:
            self.requests += [r for r in requests if r not in self.requests]
        return DetectorUpdate(report, tuple(frames), tuple(events), self._open_states() if self.tracker.open else (),
                              tuple(requests), tuple(suppressed), self.decision.state)
