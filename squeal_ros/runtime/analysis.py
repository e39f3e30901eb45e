"""Offline analysis of recordings: the predictor and detector logic of the nodes, as fast as the CPU allows.

:func:`analyze_bag` reads a rosbag2 bag (the topics of the nodes' interface:
``/mic/audio``, ``/train/speed``, ``/track/curve_radius`` or ``/imu``,
``/friction_modifier/state``), :func:`analyze_wav` a WAV file with a fixed
speed and radius. Both run, in bag-time order, the same library objects the
nodes wrap: :class:`~squeal_ros.runtime.PredictorCore` around
:class:`~squeal_ros.model.prediction.SquealPredictor` (coalesced, cached
predictions), :class:`~squeal_ros.runtime.curvature.CurvatureEstimator` for onboard
recordings, and :class:`~squeal_ros.detection.detector.Detector`. The result
keeps what a report needs: events, requests, the predicted and detected
tables over time, a time-pooled spectrogram and the speed and radius traces.
No ROS imports: the bag is read with ``rosbags``.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from squeal_ros.detection.audio import MAX_PRESSURE_PA
from squeal_ros.detection.detector import DetectorConfig
from squeal_ros.detection.gather import BlockGatherer
from squeal_ros.detection.matching import tones_from_rows
from squeal_ros.detection.passby import PassByMeter, event_levels, summarise
from squeal_ros.detection.wavio import CALIBRATED, AudioStream, LevelCalibration, WavWriter, level_calibration
from squeal_ros.runtime.detector_core import CoreStep, DetectorCore
from squeal_ros.runtime.predictor_core import PredictorCore
from squeal_ros.runtime.recording import detector_config, event_json
from squeal_ros.validation import MAX_SPEED_M_S, ParameterError, check_choice, check_real, check_sample_rate, check_speed
from squeal_ros.wire import AUDIO_TOPIC, FM_STATE_TOPIC, IMU_TOPIC, PREDICTED_COLUMNS, RADIUS_TOPIC, SPEED_TOPIC, absolute

#: Spectrogram of the report: frames pooled (max) over this time, s, on log-spaced frequency bins.
SPECTROGRAM_POOL_S = 0.25
SPECTROGRAM_BINS = 240
#: Stream time the report spectrogram gathers before it transforms, s (longer blocks cost page faults:
#: their temporaries come fresh from the kernel).
SPECTROGRAM_GATHER_S = 1.0
#: Longest block the offline analysis joins from consecutive audio messages of a bag, s.
BATCH_S = 0.5


@dataclass(frozen=True)
class AnalysisConfig:
    """What the offline analysis needs besides the recording.

    Attributes:
        scenario: scenario preset or YAML path of the predictor.
        mounting: 'wayside' or 'onboard' (receiver distance, Doppler tolerance).
        sample_rate_hz: audio sample rate, Hz; None: from the bag (custom data or timing).
        speed_m_s, radius_m: fixed operating point (WAV input, or to override the bag's).
        sensitivity_pa_per_unit: Pa per sample unit; None: a bag's samples are
            Pa (dB re 20 uPa), a WAV file is uncalibrated (dBFS), as in squeal-detect.
        full_scale: clipping threshold and dBFS reference, file units; None: the
            integer format's, no clipping check for float files and bags.
        min_level_db: detector level floor in the level reference, dB; None:
            30 dB re 20 uPa or -100 dBFS (as squeal-detect).
        detector: detector parameters (its sample rate is set from the input).
    """

    scenario: str = 'metro_wheel'
    mounting: str = 'wayside'
    sample_rate_hz: float | None = None
    speed_m_s: float | None = None
    radius_m: float | None = None
    sensitivity_pa_per_unit: float | None = None
    full_scale: float | None = None
    min_level_db: float | None = None
    detector: DetectorConfig | None = None

    def __post_init__(self) -> None:
        check_choice('mounting', self.mounting, ('wayside', 'onboard'))
        if self.speed_m_s is not None:
            check_speed(self.speed_m_s)
        if self.radius_m is not None:
            check_real('radius_m', self.radius_m, 0.0, lo_open=True, allow_inf=True, unit='m')


@dataclass
class AnalysisResult:
    """Everything the offline run found (times in s from the recording start)."""

    source: str
    sample_rate_hz: float
    duration_s: float
    level_reference: str
    events: list = field(default_factory=list)
    requests: list = field(default_factory=list)
    request_changes: list = field(default_factory=list)  # RequestChange on stream time: the latch
    suppressed: list = field(default_factory=list)
    predictions: list = field(default_factory=list)   # (t_s, rows in PREDICTED_COLUMNS)
    detections: list = field(default_factory=list)    # (t_s, rows in DETECTION_COLUMNS)
    speed: list = field(default_factory=list)         # (t_s, m/s)
    radius: list = field(default_factory=list)        # (t_s, m)
    fm_state: list = field(default_factory=list)      # (t_s, bool)
    block_issues: list = field(default_factory=list)  # (t_s, kind, message)
    spectrogram_times_s: NDArray | None = None
    spectrogram_freqs_hz: NDArray | None = None
    spectrogram_db: NDArray | None = None             # (time, freq), dB re 20 uPa per bin
    truth: dict | None = None
    start_ns: int = 0
    problems: list = field(default_factory=list)
    summaries: list = field(default_factory=list)     # PassBySummary: the whole recording, then each train
    event_levels: list = field(default_factory=list)  # per event: LAFmax, band, band Leq (or None)
    hop_s: float = 0.05          # the detector's frame hop and episode gap, s: the tones' courses
    episode_gap_s: float = 0.3   # in the picture are drawn with them (Event.tone_path)

    @property
    def flanging_judged(self) -> bool:
        """Whether the recording's summary judged flanging (False at 8 kHz: too little band)."""
        return not self.summaries or self.summaries[0].flanging_duration_s is not None

    def events_json(self) -> dict[str, Any]:
        """The JSON of ``squeal-detect`` plus the predicted tones used."""
        return {
            'source': self.source,
            'level_reference': self.level_reference,
            'sample_rate_hz': self.sample_rate_hz,
            'duration_s': self.duration_s,
            'summary': self.summaries[0].to_dict() if self.summaries else None,
            'train_summaries': [t.to_dict() for t in self.summaries[1:]],
            'events': [event_json(e, lv, self.level_reference)
                       for e, lv in zip(self.events, self.event_levels or [None] * len(self.events))],
            'requests': [r.to_dict() for r in self.requests],
            'request_changes': [{'time_s': c.time_s, 'requested': c.requested, 'reason': c.reason}
                                for c in self.request_changes],
            'suppressed': [_jsonable(s.to_dict()) for s in self.suppressed],
            'input_issues': [{'start_s': t, 'kind': k, 'message': m} for t, k, m in self.block_issues][:1000],
            'bag_problems': list(self.problems),
        }


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, (np.floating, np.integer)):
        return _jsonable(x.item())
    return x




class ReportSpectrogram:
    """A light spectrogram for report pictures, independent of the detector's analysis.

    Every ``SPECTROGRAM_POOL_S`` one Hann-windowed FFT of the latest 4096
    samples (about 12 Hz bins at 48 kHz), reduced by maximum to
    ``SPECTROGRAM_BINS`` log-spaced bands from 100 Hz to 10 kHz: one hour
    costs 14,400 FFTs and 3.5 MB.
    """

    def __init__(self, sample_rate_hz: float, nfft: int = 4096, pool_s: float = SPECTROGRAM_POOL_S) -> None:
        self.fs = sample_rate_hz
        self.nfft = nfft
        self.hop = max(1, int(round(pool_s * sample_rate_hz)))
        self.window = np.hanning(nfft)
        f = np.fft.rfftfreq(nfft, 1.0 / sample_rate_hz)
        edges = np.geomspace(100.0, min(10000.0, sample_rate_hz / 2), SPECTROGRAM_BINS + 1)
        self.centres = np.sqrt(edges[:-1] * edges[1:])
        band_of_bin = np.searchsorted(edges, f) - 1
        valid = np.nonzero((band_of_bin >= 0) & (band_of_bin < SPECTROGRAM_BINS))[0]
        self._k0, self._k1 = int(valid[0]), int(valid[-1]) + 1
        # First bin of every band (relative to _k0); a band narrower than a bin (low frequencies)
        # starts where the next one does and shows that bin: no empty rows in the picture.
        self._starts = np.minimum(np.searchsorted(band_of_bin[self._k0:self._k1], np.arange(SPECTROGRAM_BINS)),
                                  self._k1 - self._k0 - 1)
        # power per bin of a sine of amplitude P: P^2/2 summed over the main lobe (Hann: sum w^2)
        self._scale = 2.0 / (np.sum(self.window) ** 2)
        self._buf = np.zeros(0)
        self._n = 0
        self._times: list = []
        self._rows: list = []
        self._pending = BlockGatherer(max(1, int(round(SPECTROGRAM_GATHER_S * sample_rate_hz))))

    def push(self, pressure_pa: NDArray) -> None:
        """Append samples (Pa); one FFT every hop of stream time, over the latest nfft samples.

        Blocks are gathered to :data:`SPECTROGRAM_GATHER_S` before they are transformed (the
        per-call cost of a 0.5 s block is about as much as its two FFTs); :meth:`result` takes
        the rest.
        """
        self._pending.add(pressure_pa)
        if self._pending.full:
            self._transform_pending()

    def _transform_pending(self) -> None:
        x = self._pending.take()
        if x is None:
            return
        offset = self._n - self._buf.size          # stream sample of _buf[0]
        buf = np.concatenate([self._buf, x])
        before = self._n
        self._n += x.size
        k = np.arange(before // self.hop + 1, self._n // self.hop + 1)
        ends = k * self.hop - offset
        keep = ends >= self.nfft
        k, ends = k[keep], ends[keep]
        # No whole FFT yet (a recording shorter than nfft so far): nothing to transform.
        windows = np.lib.stride_tricks.sliding_window_view(buf, self.nfft) if k.size else buf[:0, None]
        for i in range(0, k.size, 64):   # bounded temporary memory
            seg = windows[ends[i:i + 64] - self.nfft] * self.window
            p = np.abs(np.fft.rfft(seg, axis=1)[:, self._k0:self._k1]) ** 2 * self._scale
            row = np.maximum.reduceat(p, self._starts, axis=1)
            with np.errstate(divide='ignore'):
                self._rows += list(10.0 * np.log10(row / (20e-6) ** 2))
            self._times += list(k[i:i + 64] * self.hop / self.fs)
        self._buf = buf[-self.nfft:]

    def result(self) -> tuple[NDArray | None, NDArray, NDArray | None]:
        self._transform_pending()
        if not self._rows:
            return None, self.centres, None
        return np.asarray(self._times), self.centres, np.stack(self._rows)


class _Pipeline:
    """Predictor core + detector fed in bag-time order."""

    def __init__(self, cfg: AnalysisConfig, sample_rate_hz: float, source: str, cal: LevelCalibration,
                 duration_s: float | None = None) -> None:
        # The model is imported where used (about 0.1 s; the scipy.special it uses at first use comes
        # with scipy.fft, which the detector needs anyway: 0.2-0.27 s for both, measured with scipy 1.17).
        from squeal_ros.model.prediction import SquealPredictor
        from squeal_ros.model.scenario import load_scenario

        scenario = load_scenario(cfg.scenario)
        receiver = 'wayside' if cfg.mounting == 'wayside' else 'onboard'
        predictor = SquealPredictor(scenario, receiver=receiver)
        self.core = PredictorCore(lambda v, r, fm: predictor.compute(v, r, fm).rows())
        base = cfg.detector or DetectorConfig()
        dcfg = detector_config(sample_rate_hz, cal, cfg.min_level_db,
                               replace(base, matching=replace(base.matching, mounting=cfg.mounting)))
        self.detector = DetectorCore(dcfg)
        self.cal = cal
        self.meter = PassByMeter(sample_rate_hz)
        self.cfg = cfg
        self.speed = cfg.speed_m_s if cfg.speed_m_s is not None else 0.0
        self.radius = cfg.radius_m if cfg.radius_m is not None else math.inf
        self.fm = False
        self.result = AnalysisResult(source, sample_rate_hz, 0.0, cal.level_reference, hop_s=dcfg.hop_s,
                                     episode_gap_s=dcfg.tracking.episode_gap_s)
        # A file of known length gets about 1200 picture columns (a short one would show a few otherwise).
        pool = SPECTROGRAM_POOL_S if duration_s is None else min(SPECTROGRAM_POOL_S, max(0.02, duration_s / 1200.0))
        self.report_spectrogram = ReportSpectrogram(sample_rate_hz, pool_s=pool)
        self._predict(0.0)

    def _predict(self, t_s: float) -> None:
        try:
            rows, new = self.core.update(self.speed, self.radius, self.fm)
        except ParameterError as exc:
            self.result.problems.append(f'{t_s:.2f} s: prediction refused: {exc}')
            return
        if new or not self.result.predictions:
            self.result.predictions.append((t_s, rows))
            self.detector.set_predicted(tones_from_rows(PREDICTED_COLUMNS, rows))
        self.detector.set_speed(self.speed)

    def operating_point(self, t_s: float, speed: float | None = None, radius: float | None = None,
                        fm: bool | None = None) -> None:
        if speed is not None and self.cfg.speed_m_s is None:
            if math.isfinite(speed) and 0.0 <= speed <= MAX_SPEED_M_S:
                self.speed = speed
                self.result.speed.append((t_s, speed))
            else:
                self.result.problems.append(f'{t_s:.2f} s: speed {speed!r} m/s rejected (allowed [0, {MAX_SPEED_M_S:g}])')
        if radius is not None and self.cfg.radius_m is None:
            if radius > 0 and not math.isnan(radius):
                self.radius = radius
                self.result.radius.append((t_s, radius))
            else:
                self.result.problems.append(f'{t_s:.2f} s: radius {radius!r} m rejected (allowed > 0)')
        if fm is not None:
            self.fm = bool(fm)
            self.result.fm_state.append((t_s, self.fm))
        self._predict(t_s)

    def audio(self, t_s: float, samples: NDArray) -> None:
        """Analyse a block (float64, input units)."""
        step = self.detector.push(samples, t_s)
        u = step.update
        res = self.result
        if u.report is not None and u.report.issues:
            res.block_issues += [(t_s, i.kind.value, i.message) for i in u.report.issues]
        self._collect(step)
        if step.rows is not None and (step.rows.size or (res.detections and res.detections[-1][1].size)):
            res.detections.append((u.frames[-1].time_s, step.rows))
        # A refused block (no pressure: non-finite, or beyond any sound, as a sensitivity can make
        # finite samples) is reported by the detector; the levels skip its time. Bags are Pa: no copy.
        p = self.meter.push_or_skip(samples, self.cal.sensitivity_pa_per_unit, u.report is None or u.report.refused)
        if p is not None:
            self.report_spectrogram.push(p)

    def _summarise(self) -> None:
        """The pass-by summary of the recording and of every train the ground truth knows."""
        meter, res = self.meter, self.result
        meter.finish()
        if meter.duration_s <= 0.0:
            return
        judged = self.detector.detector.flanging_judged
        if not judged:
            res.problems.append(str(self.detector.detector.flanging_analyzer.not_judged_reason))
        res.summaries.append(summarise(meter, res.events, res.level_reference, label=Path(res.source).name,
                                       flanging_judged=judged))
        for n, t in enumerate((res.truth or {}).get('events', []), start=1):
            if t.get('kind') not in ('squeal_train', 'quiet_train'):
                continue
            try:   # numbered as the rows of the ground-truth table (every truth event counts)
                res.summaries.append(summarise(meter, res.events, res.level_reference, flanging_judged=judged,
                                               label=f'train {n} ({t["kind"]})',
                                               start_s=max(0.0, float(t['start_s'])), end_s=float(t['end_s'])))
            except (ParameterError, KeyError, TypeError, ValueError) as exc:
                res.problems.append(f'ground-truth train {t!r:.60} not summarised: {exc}')
        res.event_levels = [event_levels(meter, e) for e in res.events]

    def _collect(self, step: CoreStep) -> None:
        res = self.result
        res.events += step.events
        res.requests += step.requests
        res.suppressed += step.suppressed
        res.request_changes += step.changes

    def finish(self, duration_s: float) -> AnalysisResult:
        self._collect(self.detector.finish(duration_s))
        res = self.result
        res.events.sort(key=lambda e: (e.start_s, e.frequency_hz))
        res.duration_s = duration_s
        self._summarise()
        sg = self.report_spectrogram
        res.spectrogram_times_s, res.spectrogram_freqs_hz, res.spectrogram_db = sg.result()
        return res


class _AudioBatch:
    """Consecutive audio messages of a bag joined into blocks of up to :data:`BATCH_S` for the analysis.

    The detector's results do not depend on how the stream is cut into blocks (a tested property of
    the detection library), but its cost per block does: 100 ms messages cost about three times as
    much as 0.5 s blocks. A block is analysed before any other message is taken into account, and a
    message the conditioner refuses (non-finite samples, or samples beyond
    :data:`~squeal_ros.detection.audio.MAX_PRESSURE_PA`) is analysed alone (refused alone, as the
    live node refuses it);
    with a clipping threshold every message is analysed alone, since the clipped frames are those
    overlapping a clipped block. The block carries the time of its last message (the latch changes
    of :class:`~squeal_ros.runtime.detector_core.DetectorCore` are stamped with it: at most
    BATCH_S - one message late).
    """

    def __init__(self, pipe: Any, sample_rate_hz: float, join: bool) -> None:
        self.pipe = pipe
        self.limit = int(round(BATCH_S * sample_rate_hz)) if join else 0
        self.parts: list[NDArray] = []
        self.n = 0
        self.t_s = 0.0
        # The conditioner's bound in input units (a NaN fails the comparison as a sample beyond it does).
        self.max_units = MAX_PRESSURE_PA / pipe.cal.sensitivity_pa_per_unit

    def add(self, t_s: float, samples: NDArray) -> None:
        """One message's samples (any float type, e.g. the float32 view of the message bytes)."""
        if self.limit == 0 or samples.size == 0 or not (max(float(samples.max()), -float(samples.min()))
                                                        <= self.max_units):
            self.flush()
            self.pipe.audio(t_s, np.asarray(samples, dtype=np.float64))
            return
        self.parts.append(samples)
        self.n += samples.size
        self.t_s = t_s
        if self.n >= self.limit:
            self.flush()

    def flush(self) -> None:
        if self.parts:
            # Joined and widened to float64 in one pass; every part was checked finite and in range.
            block = np.concatenate(self.parts, dtype=np.float64)
            self.parts, self.n = [], 0
            self.pipe.audio(self.t_s, block)


def checked_truth(data: Any, problems: list[str]) -> dict[str, Any] | None:
    """A bag's ground truth (``squeal-synth``'s ``{"events": [...]}``) with only the events the
    comparison can read: each a mapping with a ``kind`` (text) and finite ``start_s`` < ``end_s``, its
    ``frequencies_hz`` and ``harmonics_hz`` lists of numbers (missing: none). An event that is not
    so, or a truth that is no such mapping, is left out with a line in ``problems`` naming it (a
    hand-edited truth raised KeyError or TypeError in the report)."""
    if not isinstance(data, dict) or not isinstance(data.get('events', []), list):
        problems.append(f'ground truth ignored: {type(data).__name__} is not an object with a list "events"')
        return None
    events = []
    for i, ev in enumerate(data.get('events', [])):
        why = None
        if not isinstance(ev, dict) or not isinstance(ev.get('kind'), str):
            why = 'not an object with a text "kind"'
        else:
            a, b = ev.get('start_s'), ev.get('end_s')
            times = [float(v) for v in (a, b) if isinstance(v, (int, float)) and not isinstance(v, bool)
                     and math.isfinite(v)]
            if len(times) != 2:
                why = f'start_s {a!r} and end_s {b!r} are not finite numbers'
            elif not times[0] < times[1]:
                why = f'start_s {a!r} is not before end_s {b!r}'
            else:
                for key in ('frequencies_hz', 'harmonics_hz'):
                    v = ev.get(key, [])
                    if not (isinstance(v, list) and all(isinstance(f, (int, float)) and not isinstance(f, bool)
                                                        for f in v)):
                        why = f'{key} {v!r:.40} is not a list of numbers'
        if why is None:
            events.append(ev)
        else:
            problems.append(f'ground-truth event {i} ignored: {why}')
    return {**data, 'events': events}


def _bag_topics(reader) -> dict[str, str]:
    """The bag's topic names by their absolute form (bags store '/mic/audio'; 'mic/audio' is accepted too)."""
    return {absolute(t): t for t in reader.topics}


def _bag_sample_rate(reader, cfg: AnalysisConfig) -> float:
    if cfg.sample_rate_hz is not None:
        return check_sample_rate(cfg.sample_rate_hz)
    custom = reader.custom_data
    if 'squeal_ros.sample_rate_hz' in custom:
        # Metadata is text: a value that is no number, or out of range, is named as the bag's.
        value = custom['squeal_ros.sample_rate_hz']
        field = 'bag metadata squeal_ros.sample_rate_hz'
        try:
            rate = float(value)
        except (TypeError, ValueError):
            raise ParameterError(field, value, 'a sample rate in Hz (or give --sample-rate)') from None
        return check_sample_rate(rate, field)
    # Estimate from the audio message sizes and their timing (samples per second of bag time).
    times, sizes = [], []
    for m in reader.messages([_bag_topics(reader)[absolute(AUDIO_TOPIC)]]):
        if m.message is None:
            continue
        times.append(m.timestamp_ns)
        sizes.append(len(m.message.data))
        if len(times) >= 50:
            break
    if len(times) < 3:
        raise ParameterError('sample_rate_hz', None, 'a value (the bag has too few audio messages to estimate it)')
    rate = sum(sizes[1:]) / ((times[-1] - times[0]) * 1e-9)
    standard = np.array([8000, 11025, 16000, 22050, 24000, 32000, 44100, 48000, 88200, 96000], float)
    return float(standard[np.argmin(np.abs(standard - rate))])


def _check_audio_topic(path: str | Path, reader: Any) -> dict[str, str]:
    """The bag's topic names by their absolute form, after checking its audio topic; ParameterError otherwise."""
    names = _bag_topics(reader)
    audio = absolute(AUDIO_TOPIC)
    if audio not in names:
        raise ParameterError('bag', str(path), f'a bag with an audio topic {audio} '
                             f'(found: {", ".join(reader.topics) or "none"})')
    audio_type = reader.topics[names[audio]].msgtype
    if audio_type != 'std_msgs/msg/Float32MultiArray':
        raise ParameterError(f'topic {audio}', audio_type, 'std_msgs/msg/Float32MultiArray')
    return names


def export_bag_wav(path: str | Path, wav_path: str | Path, cfg: AnalysisConfig | None = None) -> tuple[int, float]:
    """Write a bag's audio to a 32-bit float WAV file, samples as they are in the bag (Pa).

    The messages are concatenated in bag order, as the detector sees them (a
    dropped message leaves no gap). Returns (frames written, sample rate Hz).
    """
    from squeal_ros.bags.reader import BagReader
    from squeal_ros.bags.types import squeal_typestore

    cfg = cfg or AnalysisConfig()
    with BagReader(path, typestore=squeal_typestore()) as reader:
        names = _check_audio_topic(path, reader)
        fs = _bag_sample_rate(reader, cfg)
        with WavWriter(wav_path, fs) as out:
            for m in reader.messages([names[absolute(AUDIO_TOPIC)]]):
                audio: Any = m.message
                if audio is None:
                    continue
                out.write(np.nan_to_num(np.asarray(audio.data, dtype=np.float64)))
            return out.n_frames, fs


def analyze_bag(path: str | Path, cfg: AnalysisConfig | None = None,
                wav_path: str | Path | None = None) -> AnalysisResult:
    """Run the predictor and detector over a bag; see the module docstring.

    ``wav_path``: also write the audio there as :func:`export_bag_wav` does.
    Levels are dB re 20 uPa: bag audio is Pa (times ``sensitivity_pa_per_unit`` when given).
    """
    from squeal_ros.bags.reader import BagReader
    from squeal_ros.bags.types import squeal_typestore

    cfg = cfg or AnalysisConfig()
    # The types of the squeal_ros topics only (squeal_ros.bags.types): not rosbags' whole Jazzy store.
    with BagReader(path, typestore=squeal_typestore()) as reader:
        names = _check_audio_topic(path, reader)
        audio = absolute(AUDIO_TOPIC)
        custom = reader.custom_data
        mounting = custom.get('squeal_ros.mounting')
        if mounting in ('wayside', 'onboard') and cfg.mounting != mounting:
            cfg = replace(cfg, mounting=mounting)
        fs = _bag_sample_rate(reader, cfg)
        sens = 1.0 if cfg.sensitivity_pa_per_unit is None else check_real(
            'sensitivity_pa_per_unit', cfg.sensitivity_pa_per_unit, 0.0, lo_open=True, unit='Pa per unit')
        pipe = _Pipeline(cfg, fs, str(path), LevelCalibration(sens, cfg.full_scale, CALIBRATED))
        wav_out = None if wav_path is None else WavWriter(wav_path, fs)
        pipe.result.start_ns = reader.start_ns
        truth = custom.get('squeal_ros.ground_truth')
        if truth is None and (Path(path) / 'ground_truth.json').is_file():
            truth = (Path(path) / 'ground_truth.json').read_text()
        if truth:
            try:
                pipe.result.truth = checked_truth(json.loads(truth), pipe.result.problems)
            except ValueError:
                pipe.result.problems.append('ground truth is not valid JSON')
        from squeal_ros.runtime.curvature import CurvatureEstimator
        curv = CurvatureEstimator()
        speed, radius_topic, fm_state, imu = map(absolute, (SPEED_TOPIC, RADIUS_TOPIC, FM_STATE_TOPIC, IMU_TOPIC))
        wanted = [names[t] for t in (audio, speed, radius_topic, imu, fm_state) if t in names]
        t0 = reader.start_ns
        last_t = 0.0
        batch = _AudioBatch(pipe, fs, cfg.full_scale is None)
        absolute_of = {name: topic for topic, name in names.items()}
        for m in reader.messages(wanted):
            t_s = (m.timestamp_ns - t0) * 1e-9
            last_t = t_s
            msg: Any = m.message   # the rosbags message class of the topic's type
            if msg is None:
                continue   # bytes that do not decode: the reader's problems say how many, on which topic
            topic = absolute_of[m.topic]
            if topic == audio:
                batch.add(t_s, msg.data)   # float32, a view of the message bytes
                if wav_out is not None:
                    wav_out.write(np.nan_to_num(np.asarray(msg.data, dtype=np.float64)))
                continue
            batch.flush()   # the audio before an input change is analysed before the change, as live
            if topic == speed:
                pipe.operating_point(t_s, speed=float(msg.data))
            elif topic == radius_topic:
                pipe.operating_point(t_s, radius=float(msg.data))
            elif topic == fm_state:
                pipe.operating_point(t_s, fm=bool(msg.data))
            elif topic == imu:
                radius = curv.update(t_s, float(msg.angular_velocity.z), pipe.speed)
                if radius is not None:
                    pipe.operating_point(t_s, radius=radius)
        batch.flush()
        pipe.result.problems += list(getattr(reader, 'problems', []))
        if wav_out is not None:
            wav_out.close()
        return pipe.finish(last_t)


def analyze_wav(path: str | Path, cfg: AnalysisConfig | None = None, channel: int = 0,
                block_s: float = 1.0) -> AnalysisResult:
    """Run the predictor (fixed speed and radius) and the detector over a WAV, RF64, FLAC, Ogg or MP3 file, in blocks.

    Calibration as squeal-detect (:func:`squeal_ros.detection.wavio.level_calibration`).
    """
    cfg = cfg or AnalysisConfig()
    with AudioStream(path, channel=channel) as stream:
        info = stream.info
        cal = level_calibration(info.format, info.bits, cfg.sensitivity_pa_per_unit, cfg.full_scale)
        cfg = replace(cfg, speed_m_s=cfg.speed_m_s if cfg.speed_m_s is not None else 0.0,
                      radius_m=cfg.radius_m if cfg.radius_m is not None else math.inf)
        pipe = _Pipeline(cfg, info.sample_rate_hz, str(path), cal, duration_s=info.duration_s)
        pipe.operating_point(0.0)
        n = max(1, int(round(check_real('block_s', block_s, 0.0, 60.0, lo_open=True, unit='s')
                             * info.sample_rate_hz)))
        k = 0
        for x in stream.blocks(n):
            pipe.audio(k / info.sample_rate_hz, x)
            k += x.size
        info = stream.info   # a FLAC file cut off holds fewer frames than its header said
    if info.damage:
        pipe.result.problems.append(f'{Path(path).name}: {info.damage}')
    return pipe.finish(info.n_frames / info.sample_rate_hz)
