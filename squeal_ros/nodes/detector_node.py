"""``detector``: microphone audio and predicted tones in; detections and the friction-modifier request out.

Topics and services (relative names: resolved in the node's namespace; remappable; QoS of each in
:data:`DetectorNode.ENDPOINTS`, overridable with ``qos_overrides.<topic>.<publisher|subscription>.<policy>``):

- subscribes ``mic/audio`` std_msgs/Float32MultiArray, one mono block per
  message, samples in input units (Pa after ``sensitivity_pa_per_unit``),
  rate ``sample_rate_hz``; ``squeal/predicted_tones`` (the predictor's table)
  and ``train/speed`` std_msgs/Float64 (m/s; Doppler tolerance of a wayside
  microphone). All best effort, volatile: they match default-QoS and
  sensor-QoS publishers alike (see :mod:`squeal_ros.nodes.qos`).
- publishes ``squeal/detections`` std_msgs/Float64MultiArray after every
  block that completed analysis frames: one row per confirmed tone seen in
  the latest frame, columns
  ``frequency_hz,level_db,prominence_db,matched_frequency_hz,start_time_s``
  (Hz, dB re 20 uPa, dB, Hz or NaN, s on the node clock).
- publishes ``friction_modifier/request`` std_msgs/Bool (reliable,
  transient-local, depth 1): True from a request of the decision logic until
  the squeal has been absent for ``release_s``; False at start-up, when the
  audio goes stale and on deactivation. The reason of every request is logged.
  The state is republished every ``REQUEST_REPUBLISH_S`` (1 s): a best-effort
  subscriber (as a controller's default sensor QoS is) that lost the change,
  or joined late with a volatile subscription, learns it within a second;
  a controller acts on the rising edge, so the repetition applies nothing twice.
- calls ``friction_modifier/apply`` std_srvs/Trigger on every request when
  ``use_apply_service`` is true and a controller offers the service.
- ``/diagnostics`` at 1 Hz.

Managed node (lifecycle): unconfigured (audio ignored), inactive (audio
analysed and detections published, never a request: a lubrication
controller holds it there during maintenance), active (requests; the
decision restarts on activation, so a squeal that goes on is requested once
it has lasted ``min_duration_s`` from then). It starts active unless
``autostart`` is false; deactivation withdraws a standing request.

Threading: the audio callback only decodes the block and puts it in a
bounded :class:`~squeal_ros.runtime.AudioIntake` (oldest dropped and
counted when full); a worker thread runs the detection library on the queue
and publishes. So a burst of 10x real-time traffic costs one copy per block
in the executor, and the queue never grows beyond ``queue_blocks``.
Blocks that waited longer than ``stale_after_s`` in the queue cannot cause a
request (the decision's staleness check runs on the queue delay). A late
block is held until the intake knows a stall of this subscriber (a burst
catches up: no loss) from lost time (a gap), at most ``gap_tolerance_s``.

Site calibration: with ``calibration_file`` set, every squeal event with a
resolved source frequency (a wayside glide, or onboard the tone itself) is
given to a :class:`~squeal_ros.runtime.calibration.CalibrationLearner`
(resumed from the file when it exists) with the predicted tones in use, their
frequencies divided by the table's ``calibration_ratio`` so that it learns
against the model even while the predictor applies the same file; the
learner associates it with the fundamentals of its mode labels (``mode_id``)
within 5 %, wider than the matching window, so that a wheel ringing outside
the preset's 2 % is learnt at all. Events more than ``train_gap_s`` apart are
different trains. The file is rewritten atomically when the estimate changed,
at most every ``calibration_write_interval_s``; the service
``<node>/reset_calibration`` (std_srvs/Trigger) forgets everything and
rewrites it empty. A calibration file that does not load is reported and not
overwritten: the node does not learn until it is fixed or removed.
"""
from __future__ import annotations

import os
import threading
import time
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from std_msgs.msg import Bool, Float32MultiArray, Float64, Float64MultiArray
from std_srvs.srv import Trigger

from squeal_ros.detection.decision import DecisionConfig
from squeal_ros.detection.detector import DetectorConfig
from squeal_ros.detection.matching import MatchingConfig, PredictedTone, tones_from_rows
from squeal_ros.nodes.base import ManagedSquealNode, callback_or_log
from squeal_ros.nodes.diagnostics import ERROR, OK, STALE, WARN, Health
from squeal_ros.nodes.messages import decode_audio, decode_table, encode_table
from squeal_ros.nodes.params import Param
from squeal_ros.nodes.qos import EVENTS, LATCHED, SENSOR, Endpoint, sensor
from squeal_ros.nodes.runner import spin_node
from squeal_ros.runtime.calibration import (
    MIN_MATCHES,
    CalibrationLearner,
    SiteCalibration,
    load_calibration,
    save_calibration,
)
from squeal_ros.runtime.detector_core import DetectorCore, RequestChange
from squeal_ros.runtime.intake import AudioBlock, AudioIntake, IntakeConfig
from squeal_ros.runtime.monitor import InputMonitor
from squeal_ros.validation import SAMPLE_RATE_RANGE_HZ, ParameterError, check_speed
from squeal_ros.wire import (
    AUDIO_TOPIC,
    DETECTION_COLUMNS,
    DETECTIONS_TOPIC,
    FM_APPLY_SERVICE,
    REQUEST_TOPIC,
    SPEED_TOPIC,
    TONES_TOPIC,
)

__all__ = ['DetectorNode', 'PARAMS', 'main', 'tones_from_rows']

_D, _M = DecisionConfig, MatchingConfig
#: Private service (``<node>/reset_calibration``) that resets the site calibration.
RESET_CALIBRATION_SERVICE = '~/reset_calibration'
PARAMS = (
    Param('sample_rate_hz', 48000.0, 'sample rate of mic/audio', 'Hz', *SAMPLE_RATE_RANGE_HZ),
    Param('sensitivity_pa_per_unit', 1.0, 'Pa per input unit (1 for samples in Pa)', 'Pa/unit', 0.0, 1.0e6,
          lo_open=True),
    Param('full_scale', 0.0, 'clipping threshold in input units (0: no clipping check)', 'unit', 0.0, 1.0e9),
    Param.from_field(_M, 'mounting'),
    Param.from_field(_M, 'relative_uncertainty'),
    Param.from_field(_M, 'receiver_distance_m'),
    Param.from_field(_M, 'audible_range_m'),
    Param.from_field(_M, 'speed_tolerance_rel'),
    Param.from_field(_M, 'glide_distance_factor'),
    Param.from_field(_D, 'policy'),
    Param.from_field(_D, 'min_duration_s'),
    Param.from_field(_D, 'release_s'),
    Param.from_field(_D, 'use_recurrence'),
    Param.from_field(_D, 'recurrence_n'),
    Param.from_field(_D, 'recurrence_m'),
    Param.from_field(_D, 'min_interval_s'),
    Param.from_field(_D, 'max_per_hour'),
    Param.from_field(_D, 'stale_after_s'),
    Param.from_field(_D, 'min_match_confidence'),
    Param.from_field(_D, 'train_gap_s'),
    Param('audio_timeout_s', 1.0, 'no audio for this long: STALE, request withdrawn', 's', 0.0, 3600.0,
          lo_open=True),
    Param('predicted_timeout_s', 5.0, 'predicted tones older than this are dropped (no matched squeal)', 's',
          0.0, 3600.0, lo_open=True),
    Param('speed_timeout_s', 5.0, 'older speed counts as unknown (Doppler tolerance off)', 's', 0.0, 3600.0,
          lo_open=True),
    Param.from_field(IntakeConfig, 'max_blocks', 'queue_blocks'),
    Param.from_field(IntakeConfig, 'gap_tolerance_s'),
    Param('max_block_s', 10.0, 'longer audio blocks are refused', 's', 0.0, 60.0, lo_open=True),
    Param('use_apply_service', True, 'call friction_modifier/apply (std_srvs/Trigger) on a request when offered'),
    Param('calibration_file', '', "site calibration YAML learnt from the squeal events, resumed when it exists "
                                  "('': do not learn)"),
    Param('calibration_min_matches', MIN_MATCHES, 'consistent events a mode needs before it is calibrated', '',
          1, 10000),
    Param('calibration_write_interval_s', 10.0, 'the calibration file is rewritten at most this often', 's',
          0.0, 86400.0, lo_open=True),
)

ENDPOINTS = (
    Endpoint('subscription', AUDIO_TOPIC, 'std_msgs/msg/Float32MultiArray', sensor(32),
             'microphone audio, one mono block per message, input units', depth_param='queue_blocks'),
    Endpoint('subscription', TONES_TOPIC, 'std_msgs/msg/Float64MultiArray', SENSOR,
             'predicted tones table of the predictor'),
    Endpoint('subscription', SPEED_TOPIC, 'std_msgs/msg/Float64', SENSOR, 'train speed, m/s (Doppler tolerance)'),
    Endpoint('publisher', DETECTIONS_TOPIC, 'std_msgs/msg/Float64MultiArray', EVENTS,
             'confirmed tones of the latest frame: ' + ','.join(DETECTION_COLUMNS)),
    Endpoint('publisher', REQUEST_TOPIC, 'std_msgs/msg/Bool', LATCHED,
             'friction-modifier request: true while requested, false on release, stale audio, deactivation'),
    Endpoint('client', FM_APPLY_SERVICE, 'std_srvs/srv/Trigger', None,
             'called on every request when use_apply_service and a controller offers it'),
    Endpoint('service', RESET_CALIBRATION_SERVICE, 'std_srvs/srv/Trigger', None,
             'forget the learnt site calibration and rewrite calibration_file empty'),
)

_RECENT_S = 5.0
#: Period of the republication of the request state, s.
REQUEST_REPUBLISH_S = 1.0


class DetectorNode(ManagedSquealNode):
    """The squeal detector node."""

    COMMAND = 'squeal-detector'
    SUMMARY = 'microphone audio and predicted tones in; detections and the friction-modifier request out'
    NODE_NAME = 'detector'
    PARAMS = PARAMS
    ENDPOINTS = ENDPOINTS

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('detector', **kwargs)
        p = self.params
        self.last_error = ''
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self.audio_in = InputMonitor('audio', p['audio_timeout_s'])
        self.tones_in = InputMonitor('predicted_tones', p['predicted_timeout_s'])
        self.speed_in = InputMonitor('speed', p['speed_timeout_s'])
        self.intake = AudioIntake(p['sample_rate_hz'], p['queue_blocks'], p['gap_tolerance_s'])
        self.core = DetectorCore(self._config(p), clock=self._stream_clock)
        self._rebuild = False
        self._tones_dirty = False
        self._tones: tuple[PredictedTone, ...] = ()
        self._active_tones: tuple[PredictedTone, ...] = ()
        self._speed_used = 0.0
        self._now_stream = 0.0
        self._stream_base: int | None = None
        self._now_arrival = 0.0
        self.samples_in = 0
        self._samples_window: deque[tuple[float, int]] = deque(maxlen=100000)
        self.blocks_processed = 0
        self.proc_s: deque[float] = deque(maxlen=200)
        self.proc_total_s = 0.0
        self._req_lock = threading.Lock()  # publications of the latch keep the order of its changes
        # Start-up recovery as the node sees it (DDS discovery of the microphone excluded): the
        # arrival of the first audio block and the first published detection, s.
        self._first_audio_s: float | None = None
        self._first_detection_s: float | None = None
        self._pub_det = self.make_publisher(Float64MultiArray, DETECTIONS_TOPIC)
        self._pub_req = self.make_publisher(Bool, REQUEST_TOPIC)
        self._apply_client = self.create_client(Trigger, FM_APPLY_SERVICE)
        self._audio_sub = self.make_subscription(Float32MultiArray, AUDIO_TOPIC, callback_or_log(self, self._on_audio),
                                                 sensor(p['queue_blocks']))
        self.make_subscription(Float64MultiArray, TONES_TOPIC, callback_or_log(self, self._on_tones))
        self.make_subscription(Float64, SPEED_TOPIC, callback_or_log(self, self._on_speed))
        self._cal_lock = threading.Lock()
        self.learner: CalibrationLearner | None = None
        self.calibration: SiteCalibration | None = None
        self.calibration_error = ''
        self.calibration_writes = 0
        self.calibration_events = 0
        self._cal_pending = False
        self._cal_written: tuple | None = None
        self._cal_write_s = -float('inf')
        self._cal_last_end: float | None = None   # stream time of the end of the latest learnt event, s
        self._cal_train = ''
        self._cal_trains = 0
        self._open_calibration(p)
        self.create_service(Trigger, RESET_CALIBRATION_SERVICE, self._on_reset_calibration)
        self.create_timer(0.1, self._watch)
        self._pub_req.publish(Bool(data=False))
        self._last_request_pub_s = self.now_s()
        self._worker = threading.Thread(target=self._work, name='detector-worker', daemon=True)
        self._worker.start()
        self.start_diagnostics()
        self.start_lifecycle()

    # --- lifecycle --------------------------------------------------------------------
    def on_lifecycle(self, state: str) -> None:
        now = self.now_s()
        if state == 'unconfigured':
            with self._lock:   # forget queued audio: analysis restarts on configuration
                p = self.params
                self.intake = AudioIntake(p['sample_rate_hz'], p['queue_blocks'], p['gap_tolerance_s'])
                self._rebuild = True
        elif state == 'active':
            # The decision starts afresh: a squeal it saw while inactive (its request swallowed, its rule in
            # hysteresis) is requested once it has lasted min_duration_s after activation.
            with self._lock:
                self._rebuild = True
        self._publish_changes(self.core.set_active(now, state == 'active', f'lifecycle: {state}'))

    # --- parameters -------------------------------------------------------------------
    @staticmethod
    def _config(p: Mapping[str, Any]) -> DetectorConfig:
        decision = DecisionConfig(policy=p['policy'], min_duration_s=p['min_duration_s'], release_s=p['release_s'],
                                  use_recurrence=p['use_recurrence'], recurrence_n=p['recurrence_n'],
                                  recurrence_m=p['recurrence_m'], min_interval_s=p['min_interval_s'],
                                  max_per_hour=p['max_per_hour'], stale_after_s=p['stale_after_s'],
                                  min_match_confidence=p['min_match_confidence'], train_gap_s=p['train_gap_s'])
        matching = MatchingConfig(relative_uncertainty=p['relative_uncertainty'], mounting=p['mounting'],
                                  receiver_distance_m=p['receiver_distance_m'], audible_range_m=p['audible_range_m'],
                                  speed_tolerance_rel=p['speed_tolerance_rel'],
                                  glide_distance_factor=p['glide_distance_factor'])
        return DetectorConfig(sample_rate_hz=p['sample_rate_hz'], sensitivity_pa_per_unit=p['sensitivity_pa_per_unit'],
                              full_scale=p['full_scale'] or None, matching=matching, decision=decision)

    def check_params(self, values: Mapping[str, Any]) -> None:
        self._config(values)

    def apply_params(self, values: Mapping[str, Any], old: Mapping[str, Any]) -> None:
        self.audio_in.timeout_s = values['audio_timeout_s']
        self.tones_in.timeout_s = values['predicted_timeout_s']
        self.speed_in.timeout_s = values['speed_timeout_s']
        if any(values[k] != old[k] for k in ('calibration_file', 'calibration_min_matches')):
            self._flush_calibration(old['calibration_file'])   # what was learnt goes to the old file first
            self._open_calibration(values)
        with self._lock:
            if any(values[k] != old[k] for k in ('sample_rate_hz', 'queue_blocks', 'gap_tolerance_s')):
                self.intake = AudioIntake(values['sample_rate_hz'], values['queue_blocks'], values['gap_tolerance_s'])
            self._rebuild = True
        self._wake.set()

    # --- callbacks (executor threads) ---------------------------------------------------
    def _on_audio(self, msg: Float32MultiArray) -> None:
        if self.lifecycle_state() not in ('inactive', 'active'):
            return   # unconfigured: no analysis
        now = self.now_s()
        try:
            samples = decode_audio(msg)
        except ParameterError as exc:
            self.core.note_issue(now, 'wrong_layout', str(exc))
            self.audio_in.reject(now, str(exc))
            return
        n = samples.shape[0]
        limit = self.params['max_block_s'] * self.params['sample_rate_hz']
        if n == 0 or n > limit:
            why = 'empty block (0 samples)' if n == 0 else f'block of {n} samples > max_block_s = {limit:.0f} samples'
            self.core.note_issue(now, 'empty' if n == 0 else 'too_long', why)
            self.audio_in.reject(now, why)
            return
        with self._lock:
            dropped = self.intake.dropped_blocks
            self.intake.offer(now, samples)
            if self.intake.dropped_blocks > dropped:
                self.core.note_issue(now, 'dropped', f'queue full ({self.intake.max_blocks} blocks): oldest block dropped')
        self.samples_in += n
        if self._first_audio_s is None:
            self._first_audio_s = now
        self._samples_window.append((now, n))
        self.audio_in.accept(now, n)
        self._wake.set()

    def _on_tones(self, msg: Float64MultiArray) -> None:
        now = self.now_s()
        try:
            columns, rows = decode_table(msg)
            tones = tones_from_rows(columns, rows)
        except ParameterError as exc:
            self.tones_in.reject(now, str(exc))
            return
        self.tones_in.accept(now, len(tones))
        with self._lock:
            self._tones = tones
            self._tones_dirty = True

    def _on_speed(self, msg: Float64) -> None:
        self.take(self.speed_in, check_speed, msg.data)

    def _watch(self) -> None:
        """Timer: stale inputs withdraw the request and the predictions; the latch is republished."""
        now = self.now_s()
        with self._lock:
            if not self.tones_in.fresh(now) and self._tones:
                self._tones = ()
                self._tones_dirty = True
        self._publish_changes(self.core.watch(now, self.audio_in.fresh(now)))
        with self._req_lock:
            # read and published under the lock of the changes, so a repetition never overtakes a change
            if now - self._last_request_pub_s >= REQUEST_REPUBLISH_S:
                self._pub_req.publish(Bool(data=self.core.requested))
                self._last_request_pub_s = now
        self._write_calibration(now)

    # --- site calibration -----------------------------------------------------------------
    def _open_calibration(self, p: Mapping[str, Any]) -> None:
        """A learner for ``calibration_file``, resumed from it when it exists; none for ''."""
        path = p['calibration_file']
        with self._cal_lock:
            self.learner, self.calibration, self.calibration_error = None, None, ''
            self._cal_pending, self._cal_written, self._cal_last_end = False, None, None
            if not path:
                return
            kwargs = {'min_matches': p['calibration_min_matches']}
            try:
                if os.path.exists(path):
                    self.learner = CalibrationLearner.from_calibration(load_calibration(path), **kwargs)
                    self.calibration = self.learner.calibration()
                    self._cal_written = _estimate(self.calibration)
                else:
                    self.learner = CalibrationLearner('', **kwargs)
            except ParameterError as exc:
                # Not overwritten: a file that the operator can still repair holds months of trains.
                self.calibration_error = f'{exc}; not learning'
                self.get_logger().error(f'calibration: {self.calibration_error}')
                return
        if self.calibration is not None:
            self.get_logger().info(f'calibration {path}: resumed, {self.calibration.trains} trains')

    def _learn(self, events: Sequence[Any]) -> None:
        """Give the step's squeal events to the learner (worker thread)."""
        if self.learner is None:
            return
        gap = self.params['train_gap_s']
        # The learner compares with the model: a calibration the predictor applied is divided out.
        tones = [replace(t, frequency_hz=t.frequency_hz / (t.calibration_ratio or 1.0), calibration_ratio=None)
                 for t in self._active_tones if t.label]
        with self._cal_lock:
            if self.learner is None:
                return
            for e in events:
                if e.kind != 'squeal':
                    continue
                if self._cal_last_end is None or e.start_s - self._cal_last_end > gap or e.end_s < self._cal_last_end - gap:
                    self._cal_trains += 1
                    self._cal_train = f'{self.get_fully_qualified_name()} {_utc_now()} #{self._cal_trains}'
                self._cal_last_end = e.end_s if self._cal_last_end is None else max(self._cal_last_end, e.end_s)
                if self.learner.observe_events([e], tones, self._cal_train):
                    self.calibration_events += 1
                    self._cal_pending = True

    def _write_calibration(self, now: float, force: bool = False, path: str | None = None) -> None:
        """Rewrite the file when the estimate changed, at most every calibration_write_interval_s.

        Args:
            now: node clock, s.
            force: write a pending change now, whatever the interval.
            path: the file (default: calibration_file; the old one when that parameter changes).
        """
        with self._cal_lock:
            if self.learner is None or not self._cal_pending:
                return
            if not force and now - self._cal_write_s < self.params['calibration_write_interval_s']:
                return
            cal = self.learner.calibration()
            self.calibration, self._cal_pending = cal, False
            if _estimate(cal) == self._cal_written:
                return
            path = self.params['calibration_file'] if path is None else path
            try:
                save_calibration(cal, path)
            except OSError as exc:
                self.calibration_error = f'cannot write {path}: {exc.strerror or exc}'
                self._cal_pending = True   # tried again at the next interval
                self._cal_write_s = now
                return
            self.calibration_error = ''
            self._cal_written, self._cal_write_s = _estimate(cal), now
            self.calibration_writes += 1

    def _flush_calibration(self, path: str | None = None) -> None:
        self._write_calibration(self.now_s(), force=True, path=path)

    def _on_reset_calibration(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        path = self.params['calibration_file']
        with self._cal_lock:
            learner = self.learner
            if learner is None:
                response.success = False
                response.message = ('calibration_file is empty: nothing is learnt' if not path
                                    else f'calibration not in use: {self.calibration_error}')
                return response
            learner.reset()
            self._cal_last_end = None
            cal = learner.calibration()
            try:
                save_calibration(cal, path)
            except OSError as exc:
                self.calibration_error = f'cannot write {path}: {exc.strerror or exc}'
                response.success, response.message = False, self.calibration_error
                return response
            self.calibration, self._cal_pending = cal, False
            self._cal_written, self._cal_write_s = _estimate(cal), self.now_s()
            self.calibration_writes += 1
            self.calibration_error = ''
        self.get_logger().info(f'calibration {path}: reset')
        response.success, response.message = True, f'calibration {path} reset'
        return response

    def _calibration_values(self) -> dict[str, str]:
        with self._cal_lock:
            learning = self.learner is not None
            cal = self.learner.calibration() if self.learner is not None and (
                self._cal_pending or self.calibration is None) else self.calibration
        applied = [m for m in cal.modes if m.applied] if cal is not None else []
        others = [m for m in cal.modes if not m.applied] if cal is not None else []
        return {
            'calibration file': self.params['calibration_file'] or 'none',
            'calibration learning': str(learning).lower(),
            'calibration trains': 'n/a' if cal is None else str(cal.trains),
            'calibrated modes': ', '.join(f'{m.mode} {m.ratio - 1.0:+.2%} (spread {m.spread:.2%}, {m.matches} '
                                          f'events, {m.trains} trains)' for m in applied) or 'none',
            'calibration modes learning': ', '.join(f'{m.mode}: {m.note}' for m in others) or 'none',
            'calibration last update': 'n/a' if cal is None else cal.last_update or 'n/a',
            'calibration events': str(self.calibration_events),
            'calibration writes': str(self.calibration_writes),
            'calibration error': self.calibration_error or 'none',
        }

    # --- worker thread ----------------------------------------------------------------------
    def _stream_clock(self) -> float:
        """'Now' in stream seconds: stream time of the block being processed plus its queue delay."""
        return self._now_stream + (self.now_s() - self._now_arrival)

    def _work(self) -> None:
        while not self._stop.is_set():
            self._wake.wait(0.2)
            self._wake.clear()
            while not self._stop.is_set():
                with self._lock:
                    block = self.intake.take(self.now_s())
                    if self._rebuild:
                        self.core.rebuild(self._config(self.params), clock=self._stream_clock)
                        self._stream_base = None
                        self._rebuild = False
                        self._tones_dirty = True
                    if self._tones_dirty:
                        self._active_tones = self._tones
                        self._tones_dirty = False
                        self.core.set_predicted(self._active_tones)
                if block is None:
                    break
                try:
                    self._process(block)
                except Exception as exc:  # a library bug must not end the worker: report, continue
                    self.last_error = f'{type(exc).__name__}: {exc}'
                    self.get_logger().error(f'detector: {self.last_error}')

    def _process(self, block: AudioBlock) -> None:
        now = self.now_s()
        fresh_speed = self.speed_in.fresh(now)
        speed = self.speed_in.value if fresh_speed and self.speed_in.value is not None else 0.0
        if speed != self._speed_used:
            self.core.set_speed(speed)
            self._speed_used = speed
        fs = self.core.sample_rate_hz
        if self._stream_base is None:
            # A (re)built detector counts stream time from its first block: so does its staleness clock.
            self._stream_base = block.first_sample
        self._now_stream = (block.first_sample - self._stream_base + block.samples.shape[0]) / fs
        self._now_arrival = block.arrival_s
        t0 = time.thread_time()
        step = self.core.push(block.samples, now, first_sample=block.first_sample,
                              stream_now_s=self._stream_clock())
        dt = time.thread_time() - t0
        self.proc_s.append(dt)
        self.proc_total_s += dt
        self.blocks_processed += 1
        if step.events:
            self._learn(step.events)
        if step.rows is not None:
            self._pub_det.publish(encode_table(step.rows, DETECTION_COLUMNS))
            if self._first_detection_s is None and step.rows.shape[0] > 0:
                self._first_detection_s = self.now_s()
        self._publish_changes(step.changes)

    def _publish_changes(self, changes: Sequence[RequestChange]) -> None:
        for change in changes:
            with self._req_lock:
                self._pub_req.publish(Bool(data=change.requested))
                self._last_request_pub_s = self.now_s()
            if change.requested:
                self.get_logger().info(f'friction modifier requested: {change.reason}')
                self._call_apply(change.reason)
            else:
                self.get_logger().info(f'friction modifier request withdrawn: {change.reason}')

    def _call_apply(self, reason: str) -> None:
        if not self.params['use_apply_service'] or not self._apply_client.service_is_ready():
            return
        future = self._apply_client.call_async(Trigger.Request())

        def done(f) -> None:
            try:
                res = f.result()
            except Exception as exc:  # a failed call is diagnosed, never fatal
                self.last_error = f'apply service: {exc}'
                return
            self.get_logger().info(f'{FM_APPLY_SERVICE}: success={res.success} ({res.message})')

        future.add_done_callback(done)

    # --- diagnostics --------------------------------------------------------------------------
    def _input_rate(self, now: float) -> float:
        while self._samples_window and now - self._samples_window[0][0] > 2.0:
            self._samples_window.popleft()
        return sum(n for _, n in self._samples_window) / 2.0

    def health(self) -> Health:
        now = self.now_s()
        p = self.params
        h = Health(OK, 'listening')
        state = self.lifecycle_state()
        if state != 'active':
            h.raise_to(WARN, f'lifecycle {state}: ' + ('analysing, no requests' if state == 'inactive'
                                                        else 'audio ignored'))
        for monitor in (self.audio_in, self.tones_in, self.speed_in):
            h.values.update(monitor.summary(now))
        if not self.audio_in.fresh(now):
            h.raise_to(STALE, f'audio stale (age {self.audio_in.age_s(now):.1f} s > {p["audio_timeout_s"]:g} s): '
                              'no request possible')
        if p['policy'] == 'matched' and not self.tones_in.fresh(now):
            h.raise_to(WARN, 'predicted tones stale or missing: matched squeal cannot be detected')
        rate = self._input_rate(now)
        factor = rate / p['sample_rate_hz']
        if factor > 1.5:
            h.raise_to(WARN, f'audio arriving at {factor:.1f}x real time (burst)')
        core = self.core
        if now - core.last_issue_s <= _RECENT_S:
            h.raise_to(WARN, f'audio input: {core.last_issue}')
        if self.last_error:
            h.raise_to(ERROR, f'last error: {self.last_error}')
        if self.calibration_error:
            h.raise_to(WARN, f'calibration: {self.calibration_error}')
        h.values.update(self._calibration_values())
        proc = np.asarray(self.proc_s) if self.proc_s else np.zeros(1)
        h.values.update({
            'audio samples/s': f'{rate:.0f}',
            'audio real-time factor': f'{factor:.2f}',
            'samples received': str(self.samples_in),
            'queue length': str(len(self.intake)),
            'queue high water': str(self.intake.high_water),
            'dropped blocks': str(self.intake.dropped_blocks),
            'dropped samples': str(self.intake.dropped_samples),
            'gaps': str(self.intake.gaps),
            'gap samples': str(self.intake.gap_samples),
            'late bursts (no loss)': str(self.intake.stalls),
            'first audio to first detection [s]': (
                'n/a' if self._first_audio_s is None or self._first_detection_s is None
                else f'{self._first_detection_s - self._first_audio_s:.3f}'),
            'issues': ', '.join(f'{k}={v}' for k, v in sorted(core.issues.items())) or 'none',
            'last issue': core.last_issue or 'none',
            'blocks processed': str(self.blocks_processed),
            'processing per block mean [ms]': f'{proc.mean() * 1e3:.2f}',
            'processing per block max [ms]': f'{proc.max() * 1e3:.2f}',
            'processing CPU total [s]': f'{self.proc_total_s:.3f}',
            'predicted tones in use': str(len(self._active_tones)),
            'decision state': core.state,
            'lifecycle state': state,
            'request': str(core.requested).lower(),
            'requests': str(core.requests),
            'last request': core.last_request,
            'last suppression': core.last_suppression,
            'events closed': str(core.events_closed),
            # 8 kHz audio holds too little of flanging's band: its absence means nothing there.
            'flanging': ('judged' if core.detector.flanging_judged
                         else core.detector.flanging_analyzer.not_judged_reason or 'not judged (rule off)'),
            'last error': self.last_error or 'none',
        })
        return h

    def destroy_node(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._worker.is_alive():
            self._worker.join(5.0)
        self._flush_calibration()
        super().destroy_node()


def _estimate(cal: SiteCalibration) -> tuple:
    """What of a calibration is worth a write: per mode its state, ratio and evidence."""
    return tuple((m.mode, m.applied, round(m.ratio, 6), round(m.spread, 6), m.matches, m.trains) for m in cal.modes)


def _utc_now() -> str:
    return time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())


def main(args: Sequence[str] | None = None) -> int:
    """``squeal-detector [--ros-args ...]``."""
    return spin_node(DetectorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
