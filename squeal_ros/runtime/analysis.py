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

from squeal_ros.detection.detector import DetectorConfig
from squeal_ros.detection.matching import tones_from_rows
from squeal_ros.detection.wavio import read_wav
from squeal_ros.model.prediction import SquealPredictor
from squeal_ros.model.scenario import load_scenario
from squeal_ros.runtime.detector_core import CoreStep, DetectorCore
from squeal_ros.runtime.predictor_core import PredictorCore
from squeal_ros.validation import MAX_SPEED_M_S, ParameterError, check_choice, check_real, check_speed
from squeal_ros.wire import AUDIO_TOPIC, FM_STATE_TOPIC, IMU_TOPIC, PREDICTED_COLUMNS, RADIUS_TOPIC, SPEED_TOPIC, absolute

#: Spectrogram of the report: frames pooled (max) over this time, s, on log-spaced frequency bins.
SPECTROGRAM_POOL_S = 0.25
SPECTROGRAM_BINS = 240


@dataclass(frozen=True)
class AnalysisConfig:
    """What the offline analysis needs besides the recording.

    Attributes:
        scenario: scenario preset or YAML path of the predictor.
        mounting: 'wayside' or 'onboard' (receiver distance, Doppler tolerance).
        sample_rate_hz: audio sample rate, Hz; None: from the bag (custom data or timing).
        speed_m_s, radius_m: fixed operating point (WAV input, or to override the bag's).
        sensitivity_pa_per_unit: Pa per sample unit (1 for samples in Pa).
        detector: detector parameters (its sample rate is set from the input).
    """

    scenario: str = 'metro_wheel'
    mounting: str = 'wayside'
    sample_rate_hz: float | None = None
    speed_m_s: float | None = None
    radius_m: float | None = None
    sensitivity_pa_per_unit: float = 1.0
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

    def events_json(self) -> dict[str, Any]:
        """The JSON of ``squeal-detect`` plus the predicted tones used."""
        return {
            'source': self.source,
            'level_reference': self.level_reference,
            'sample_rate_hz': self.sample_rate_hz,
            'duration_s': self.duration_s,
            'events': [event_json(e) for e in self.events],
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


def event_json(e: Any) -> dict[str, Any]:
    """An event in the JSON form of squeal-detect (the keys of :data:`~squeal_ros.wire.EVENT_KEYS`)."""
    return dict(e.to_dict())


class ReportSpectrogram:
    """A light spectrogram for report pictures, independent of the detector's analysis.

    Every ``SPECTROGRAM_POOL_S`` one Hann-windowed FFT of the latest 4096
    samples (about 12 Hz bins at 48 kHz), reduced by maximum to
    ``SPECTROGRAM_BINS`` log-spaced bands from 100 Hz to 10 kHz: one hour
    costs 14,400 FFTs and 3.5 MB.
    """

    def __init__(self, sample_rate_hz: float, nfft: int = 4096) -> None:
        self.fs = sample_rate_hz
        self.nfft = nfft
        self.hop = int(round(SPECTROGRAM_POOL_S * sample_rate_hz))
        self.window = np.hanning(nfft)
        f = np.fft.rfftfreq(nfft, 1.0 / sample_rate_hz)
        edges = np.geomspace(100.0, min(10000.0, sample_rate_hz / 2), SPECTROGRAM_BINS + 1)
        self.centres = np.sqrt(edges[:-1] * edges[1:])
        self._bin = np.searchsorted(edges, f) - 1
        self._valid = (self._bin >= 0) & (self._bin < SPECTROGRAM_BINS)
        # power per bin of a sine of amplitude P: P^2/2 summed over the main lobe (Hann: sum w^2)
        self._scale = 2.0 / (np.sum(self.window) ** 2)
        self._buf = np.zeros(0)
        self._n = 0
        self._times: list = []
        self._rows: list = []

    def push(self, pressure_pa: NDArray) -> None:
        self._buf = np.concatenate([self._buf, np.asarray(pressure_pa, float)])[-max(self.nfft, self.hop) * 2:]
        before = self._n
        self._n += len(pressure_pa)
        for k in range(before // self.hop + 1, self._n // self.hop + 1):
            end = k * self.hop - (self._n - self._buf.size)
            if end < self.nfft or end > self._buf.size:
                continue
            seg = self._buf[end - self.nfft:end] * self.window
            p = np.abs(np.fft.rfft(seg)) ** 2 * self._scale
            row = np.zeros(SPECTROGRAM_BINS)
            np.maximum.at(row, self._bin[self._valid], p[self._valid])
            with np.errstate(divide='ignore'):
                self._rows.append(10.0 * np.log10(row / (20e-6) ** 2))
            self._times.append(k * self.hop / self.fs)

    def result(self) -> tuple[NDArray | None, NDArray, NDArray | None]:
        if not self._rows:
            return None, self.centres, None
        return np.asarray(self._times), self.centres, np.stack(self._rows)


class _Pipeline:
    """Predictor core + detector fed in bag-time order."""

    def __init__(self, cfg: AnalysisConfig, sample_rate_hz: float, source: str, level_reference: str) -> None:
        scenario = load_scenario(cfg.scenario)
        receiver = 'wayside' if cfg.mounting == 'wayside' else 'onboard'
        predictor = SquealPredictor(scenario, receiver=receiver)
        self.core = PredictorCore(lambda v, r, fm: predictor.compute(v, r, fm).rows())
        base = cfg.detector or DetectorConfig()
        self.detector = DetectorCore(replace(base, sample_rate_hz=sample_rate_hz,
                                             sensitivity_pa_per_unit=cfg.sensitivity_pa_per_unit,
                                             matching=replace(base.matching, mounting=cfg.mounting)))
        self.cfg = cfg
        self.speed = cfg.speed_m_s if cfg.speed_m_s is not None else 0.0
        self.radius = cfg.radius_m if cfg.radius_m is not None else math.inf
        self.fm = False
        self.result = AnalysisResult(source, sample_rate_hz, 0.0, level_reference)
        self.report_spectrogram = ReportSpectrogram(sample_rate_hz)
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
        step = self.detector.push(samples, t_s)
        u = step.update
        res = self.result
        if u.report is not None and u.report.issues:
            res.block_issues += [(t_s, i.kind.value, i.message) for i in u.report.issues]
        self._collect(step)
        if step.rows is not None and (step.rows.size or (res.detections and res.detections[-1][1].size)):
            res.detections.append((u.frames[-1].time_s, step.rows))
        self.report_spectrogram.push(samples * self.cfg.sensitivity_pa_per_unit)

    def _collect(self, step: CoreStep) -> None:
        res = self.result
        res.events += step.events
        res.requests += step.requests
        res.suppressed += step.suppressed
        res.request_changes += step.changes

    def finish(self, duration_s: float) -> AnalysisResult:
        self._collect(self.detector.finish(duration_s))
        res = self.result
        res.events.sort(key=lambda e: e.start_s)
        res.duration_s = duration_s
        sg = self.report_spectrogram
        res.spectrogram_times_s, res.spectrogram_freqs_hz, res.spectrogram_db = sg.result()
        return res


def _bag_topics(reader) -> dict[str, str]:
    """The bag's topic names by their absolute form (bags store '/mic/audio'; 'mic/audio' is accepted too)."""
    return {absolute(t): t for t in reader.topics}


def _bag_sample_rate(reader, cfg: AnalysisConfig) -> float:
    if cfg.sample_rate_hz is not None:
        return check_real('sample_rate_hz', cfg.sample_rate_hz, 8000.0, 96000.0, unit='Hz')
    custom = reader.custom_data
    if 'squeal_ros.sample_rate_hz' in custom:
        return float(custom['squeal_ros.sample_rate_hz'])
    # Estimate from the audio message sizes and their timing (samples per second of bag time).
    times, sizes = [], []
    for m in reader.messages([_bag_topics(reader)[absolute(AUDIO_TOPIC)]]):
        times.append(m.timestamp_ns)
        sizes.append(len(m.message.data))
        if len(times) >= 50:
            break
    if len(times) < 3:
        raise ParameterError('sample_rate_hz', None, 'a value (the bag has too few audio messages to estimate it)')
    rate = sum(sizes[1:]) / ((times[-1] - times[0]) * 1e-9)
    standard = np.array([8000, 11025, 16000, 22050, 24000, 32000, 44100, 48000, 88200, 96000], float)
    return float(standard[np.argmin(np.abs(standard - rate))])


def analyze_bag(path: str | Path, cfg: AnalysisConfig | None = None) -> AnalysisResult:
    """Run the predictor and detector over a bag; see the module docstring."""
    from squeal_ros.bags.reader import BagReader

    cfg = cfg or AnalysisConfig()
    with BagReader(path) as reader:
        names = _bag_topics(reader)
        audio = absolute(AUDIO_TOPIC)
        if audio not in names:
            raise ParameterError('bag', str(path), f'a bag with an audio topic {audio} '
                                 f'(found: {", ".join(reader.topics) or "none"})')
        audio_type = reader.topics[names[audio]].msgtype
        if audio_type != 'std_msgs/msg/Float32MultiArray':
            raise ParameterError(f'topic {audio}', audio_type, 'std_msgs/msg/Float32MultiArray')
        custom = reader.custom_data
        mounting = custom.get('squeal_ros.mounting')
        if mounting in ('wayside', 'onboard') and cfg.mounting != mounting:
            cfg = replace(cfg, mounting=mounting)
        fs = _bag_sample_rate(reader, cfg)
        pipe = _Pipeline(cfg, fs, str(path), 'dB re 20 uPa')
        pipe.result.start_ns = reader.start_ns
        truth = custom.get('squeal_ros.ground_truth')
        if truth is None and (Path(path) / 'ground_truth.json').is_file():
            truth = (Path(path) / 'ground_truth.json').read_text()
        if truth:
            try:
                pipe.result.truth = json.loads(truth)
            except ValueError:
                pipe.result.problems.append('ground truth is not valid JSON')
        from squeal_ros.runtime.curvature import CurvatureEstimator
        curv = CurvatureEstimator()
        speed, radius_topic, fm_state, imu = map(absolute, (SPEED_TOPIC, RADIUS_TOPIC, FM_STATE_TOPIC, IMU_TOPIC))
        wanted = [names[t] for t in (audio, speed, radius_topic, imu, fm_state) if t in names]
        t0 = reader.start_ns
        last_t = 0.0
        for m in reader.messages(wanted):
            t_s = (m.timestamp_ns - t0) * 1e-9
            last_t = t_s
            topic = absolute(m.topic)
            if topic == audio:
                pipe.audio(t_s, np.asarray(m.message.data, dtype=np.float64))
            elif topic == speed:
                pipe.operating_point(t_s, speed=float(m.message.data))
            elif topic == radius_topic:
                pipe.operating_point(t_s, radius=float(m.message.data))
            elif topic == fm_state:
                pipe.operating_point(t_s, fm=bool(m.message.data))
            elif topic == imu:
                radius = curv.update(t_s, float(m.message.angular_velocity.z), pipe.speed)
                if radius is not None:
                    pipe.operating_point(t_s, radius=radius)
        pipe.result.problems += list(getattr(reader, 'problems', []))
        return pipe.finish(last_t)


def analyze_wav(path: str | Path, cfg: AnalysisConfig | None = None, channel: int = 0,
                block_s: float = 1.0) -> AnalysisResult:
    """Run the predictor (fixed speed and radius) and the detector over a WAV file."""
    cfg = cfg or AnalysisConfig()
    wav = read_wav(path, channel=channel)
    if wav.samples.size == 0:
        raise ParameterError('wav', str(path), 'a WAV file with audio samples (this one has none)')
    calibrated = cfg.sensitivity_pa_per_unit != 1.0 or wav.format == 'float'
    cfg = replace(cfg, speed_m_s=cfg.speed_m_s if cfg.speed_m_s is not None else 0.0,
                  radius_m=cfg.radius_m if cfg.radius_m is not None else math.inf)
    pipe = _Pipeline(cfg, wav.sample_rate_hz, str(path), 'dB re 20 uPa' if calibrated else 'dBFS')
    pipe.operating_point(0.0)
    n = max(1, int(round(block_s * wav.sample_rate_hz)))
    for k in range(0, wav.samples.size, n):
        pipe.audio(k / wav.sample_rate_hz, wav.samples[k:k + n])
    return pipe.finish(wav.samples.size / wav.sample_rate_hz)
