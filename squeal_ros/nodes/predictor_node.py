"""``predictor``: speed, curve radius and friction-modifier state in; predicted squeal tones out.

Topics (relative names: resolved in the node's namespace; remappable; QoS overridable with
``qos_overrides.<topic>.<publisher|subscription>.<policy>``):

- subscribes ``train/speed`` std_msgs/Float64 (m/s),
  ``track/curve_radius`` std_msgs/Float64 (m, +inf for tangent track) and
  ``friction_modifier/state`` std_msgs/Bool (True switches the model to the
  friction-modifier law); all best effort, volatile: they match default-QoS
  and sensor-QoS publishers alike.
- publishes ``squeal/predicted_tones`` std_msgs/Float64MultiArray,
  reliable, transient-local, depth 1, columns
  :data:`~squeal_ros.wire.PREDICTED_COLUMNS` (``frequency_hz,spl_db,spl_dba,lw_db,slip_velocity_m_s,
  loop_gain,harmonic_of_hz``: Hz, dB re 20 uPa, dB(A) re 20 uPa, dB re 1 pW, m/s, -, Hz or NaN for a
  fundamental; then rank, likelihood, dominant, relative_uncertainty, mode_id and calibration_ratio);
  zero rows when nothing squeals or the inputs are stale.
- ``/diagnostics`` at 1 Hz.

Work is coalesced: the subscriptions only store the newest value; a timer
at ``update_rate_hz`` evaluates the model for the newest operating point,
and only when it moved beyond ``speed_tolerance_m_s`` /
``radius_tolerance`` (:class:`~squeal_ros.runtime.PredictorCore`), so
100 Hz input never queues model runs. The result is published at once on a
change and every ``1 / publish_rate_hz`` otherwise.

Bad inputs (NaN, negative, speed > 150 m/s, radius <= 0) are rejected and
diagnosed; the last good value is used until it is ``input_timeout_s`` old,
then the status is STALE and the published table is empty.

Site calibration: with ``calibration_file`` set, the calibrated modes of that
file (:mod:`squeal_ros.runtime.calibration`) move to their measured
frequencies, with the calibration's narrower uncertainty, before the model is
built; the table's ``calibration_ratio`` column says by how much. The file is
looked at every :data:`CALIBRATION_CHECK_S` and reloaded when its modification
time changes (the detector node rewrites it as it learns). A file that is
missing or bad is reported (WARN, one line naming the field) and the model runs
uncalibrated until a good file appears.
"""
from __future__ import annotations

import math
import os
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from std_msgs.msg import Bool, Float64, Float64MultiArray

from squeal_ros.model.prediction import Prediction, SquealPredictor
from squeal_ros.model.scenario import load_scenario
from squeal_ros.nodes.base import SquealNode, callback_or_log
from squeal_ros.nodes.diagnostics import ERROR, OK, STALE, WARN, Health
from squeal_ros.nodes.messages import encode_table
from squeal_ros.nodes.params import Param
from squeal_ros.nodes.qos import LATCHED, SENSOR, Endpoint
from squeal_ros.nodes.runner import spin_node
from squeal_ros.runtime.calibration import SiteCalibration, apply_calibration, load_calibration
from squeal_ros.runtime.monitor import InputMonitor
from squeal_ros.runtime.predictor_core import PredictorCore, PredictorCoreConfig
from squeal_ros.validation import ParameterError, check_radius, check_speed
from squeal_ros.wire import FM_STATE_TOPIC, PREDICTED_COLUMNS, RADIUS_TOPIC, SPEED_TOPIC, TONES_TOPIC

__all__ = ['PARAMS', 'PredictorNode', 'main']

PARAMS = (
    Param('scenario', 'metro_wheel', 'scenario: preset name in config/scenarios or a YAML path'),
    Param('mounting', 'wayside', 'microphone mounting: wayside (receiver preset at 7.5 m) or onboard (0.3 m)',
          choices=('wayside', 'onboard')),
    Param('radius_source', 'topic', 'curve radius from the track/curve_radius topic or the curve_radius_m parameter',
          choices=('topic', 'parameter')),
    Param('curve_radius_m', 150.0, 'curve radius of a fixed wayside site (radius_source = parameter), inf: tangent',
          'm', 0.0, None, lo_open=True, allow_inf=True),
    Param.from_field(PredictorCoreConfig, 'speed_tolerance_m_s'),
    Param.from_field(PredictorCoreConfig, 'radius_tolerance'),
    Param('update_rate_hz', 20.0, 'rate at which the newest inputs are looked at', 'Hz', 0.1, 1000.0),
    Param('publish_rate_hz', 1.0, 'republication rate of an unchanged prediction', 'Hz', 0.01, 100.0),
    Param('input_timeout_s', 2.0, 'a speed or radius older than this is stale (empty prediction)', 's',
          0.0, 3600.0, lo_open=True),
    Param.from_field(PredictorCoreConfig, 'cache_size'),
    Param('calibration_file', '', "site calibration YAML whose calibrated modes move the prediction ('': none); "
                                  'reloaded when it changes'),
)

ENDPOINTS = (
    Endpoint('subscription', SPEED_TOPIC, 'std_msgs/msg/Float64', SENSOR, 'train speed, m/s'),
    Endpoint('subscription', RADIUS_TOPIC, 'std_msgs/msg/Float64', SENSOR,
             'curve radius, m (+inf: tangent track; radius_source = topic)'),
    Endpoint('subscription', FM_STATE_TOPIC, 'std_msgs/msg/Bool', SENSOR,
             'friction modifier on the rail (true: friction-modifier law)'),
    Endpoint('publisher', TONES_TOPIC, 'std_msgs/msg/Float64MultiArray', LATCHED,
             'predicted tones: ' + ','.join(PREDICTED_COLUMNS) + '; republished at publish_rate_hz'),
)

_RECENT_S = 5.0
#: Period of the look at the calibration file's modification time, s.
CALIBRATION_CHECK_S = 2.0


class PredictorNode(SquealNode):
    """The squeal predictor node."""

    COMMAND = 'squeal-predictor'
    SUMMARY = 'speed, curve radius and friction-modifier state in; predicted squeal tones out'
    NODE_NAME = 'predictor'
    PARAMS = PARAMS
    ENDPOINTS = ENDPOINTS

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('predictor', **kwargs)
        self.last_error = ''
        self._prediction_error = ''
        self.speed_in = InputMonitor('speed', self.params['input_timeout_s'])
        self.radius_in = InputMonitor('radius', self.params['input_timeout_s'])
        self.fm_in = InputMonitor('friction_modifier_state', 3600.0)
        self.fm_in.value = False
        self.calibration: SiteCalibration | None = None
        self.calibration_error = ''
        self.calibration_loads = 0
        self._cal_stamp: tuple[str, int | None] = ('', None)  # (file, mtime) of the calibration in use
        self._cal_checked_s = -math.inf
        self._load_calibration(self.params['calibration_file'])
        self._build(self.params)
        self._pub = self.make_publisher(Float64MultiArray, TONES_TOPIC)
        self.make_subscription(Float64, SPEED_TOPIC, callback_or_log(self, self._on_speed))
        self.make_subscription(Float64, RADIUS_TOPIC, callback_or_log(self, self._on_radius))
        self.make_subscription(Bool, FM_STATE_TOPIC, callback_or_log(self, self._on_fm))
        self._last_pub_s = -math.inf
        self._published: str | None = None  # 'rows' or 'empty'
        self.published = 0
        self.compute_s: list[float] = []
        # Start-up recovery as the node sees it (DDS discovery of its inputs excluded): the first
        # moment both inputs were fresh, and the first published prediction, s.
        self._inputs_s: float | None = None
        self._first_rows_s: float | None = None
        self._timer = self.create_timer(1.0 / self.params['update_rate_hz'], self._tick)
        self.start_diagnostics()
        self._publish(np.zeros((0, len(PREDICTED_COLUMNS))), 'empty', self.now_s())

    # --- parameters -------------------------------------------------------------------
    def _build(self, p: Mapping[str, Any]) -> None:
        checked = getattr(self, '_checked', None)
        self.base_scenario = checked[1] if checked is not None and checked[0] == p['scenario'] else load_scenario(
            p['scenario'])
        cal = self.calibration
        self.scenario = self.base_scenario if cal is None else apply_calibration(self.base_scenario, cal)
        labels = {m.label for m in self.base_scenario.wheel.modes}
        self.calibrated = {} if cal is None else {m.mode: m.ratio for m in cal.modes if m.applied and m.mode in labels}
        self.predictor = SquealPredictor(self.scenario, receiver=p['mounting'])
        self.core = PredictorCore(self._predict, p['speed_tolerance_m_s'], p['radius_tolerance'], p['cache_size'])
        self.prediction: Prediction | None = None

    def _predict(self, speed: float, radius: float, fm: bool) -> np.ndarray:
        t0 = time.thread_time()
        pred = self.predictor.compute(speed, radius, fm)  # PredictorCore caches
        self.compute_s.append(time.thread_time() - t0)
        del self.compute_s[:-200]
        self.prediction = pred
        return pred.rows(PREDICTED_COLUMNS, self.calibrated)

    def _load_calibration(self, path: str) -> None:
        """Load the calibration file (none for ''); a bad file leaves the model uncalibrated and is reported."""
        self._cal_checked_s = self.now_s()
        mtime = _mtime(path)
        self._cal_stamp = (path, mtime)
        self.calibration, self.calibration_error = None, ''
        if not path:
            return
        try:
            if mtime is None:
                raise ParameterError('calibration_file', path, 'an existing site calibration file',
                                     'no such file')
            self.calibration = load_calibration(path)
        except ParameterError as exc:
            self.calibration_error = str(exc)
            self.get_logger().warning(f'{exc}: uncalibrated model')
            return
        self.calibration_loads += 1
        modes = [m.mode for m in self.calibration.modes if m.applied]
        self.get_logger().info(f'calibration {path}: {len(modes)} modes calibrated '
                               f'({", ".join(modes) or "none"}), {self.calibration.trains} trains')

    def _check_calibration(self, now: float) -> None:
        """Reload the calibration when its file's modification time changed (at most every few seconds)."""
        if now - self._cal_checked_s < CALIBRATION_CHECK_S:
            return
        self._cal_checked_s = now
        path = self.params['calibration_file']
        if (path, _mtime(path)) != self._cal_stamp:
            self._load_calibration(path)
            self._build(self.params)
            self._last_pub_s = -math.inf

    def check_params(self, values: Mapping[str, Any]) -> None:
        # A scenario that does not load is refused here with the loader's reason.
        if getattr(self, 'params', None) is None or values['scenario'] != self.params['scenario']:
            self._checked = (values['scenario'], load_scenario(values['scenario']))

    def apply_params(self, values: Mapping[str, Any], old: Mapping[str, Any]) -> None:
        for monitor in (self.speed_in, self.radius_in):
            monitor.timeout_s = values['input_timeout_s']
        model = ('scenario', 'mounting', 'speed_tolerance_m_s', 'radius_tolerance', 'cache_size', 'calibration_file')
        if values['calibration_file'] != old['calibration_file']:
            self._load_calibration(values['calibration_file'])
        if any(values[k] != old[k] for k in model):
            self._build(values)
        if values['update_rate_hz'] != old['update_rate_hz']:
            self._timer = self.replace_timer(self._timer, values['update_rate_hz'], self._tick)
        self._last_pub_s = -math.inf  # publish the effect at the next tick

    # --- inputs ---------------------------------------------------------------------------
    def _on_speed(self, msg: Float64) -> None:
        self.take(self.speed_in, check_speed, msg.data)

    def _on_radius(self, msg: Float64) -> None:
        self.take(self.radius_in, check_radius, msg.data)

    def _on_fm(self, msg: Bool) -> None:
        self.fm_in.accept(self.now_s(), bool(msg.data))

    def _radius(self, now: float) -> float | None:
        if self.params['radius_source'] == 'parameter':
            return float(self.params['curve_radius_m'])
        return self.radius_in.value if self.radius_in.fresh(now) else None

    # --- work ---------------------------------------------------------------------------------
    def _tick(self) -> None:
        now = self.now_s()
        self._check_calibration(now)
        due = now - self._last_pub_s >= 1.0 / self.params['publish_rate_hz']
        radius = self._radius(now)
        if not self.speed_in.fresh(now) or radius is None:
            if due or self._published != 'empty':
                self._publish(np.zeros((0, len(PREDICTED_COLUMNS))), 'empty', now)
            return
        if self._inputs_s is None:
            # the later of the two inputs' first good samples: from then on a prediction is possible
            times = [self.speed_in.first_good_s] + (
                [self.radius_in.first_good_s] if self.params['radius_source'] == 'topic' else [])
            self._inputs_s = max(t for t in times if t is not None)
        try:
            rows, changed = self.core.update(self.speed_in.value, radius, bool(self.fm_in.value))
        except Exception as exc:
            # The model refused this point (e.g. a curve too sharp) or failed: diagnose, predict nothing.
            self._prediction_error = str(exc)
            self.last_error = f'prediction at V = {self.speed_in.value:g} m/s, R = {radius:g} m: {exc}'
            self.core.clear()
            if due or self._published != 'empty':
                self._publish(np.zeros((0, len(PREDICTED_COLUMNS))), 'empty', now)
            return
        self._prediction_error = ''
        if changed or due or self._published != 'rows':
            self._publish(rows, 'rows', now)

    def _publish(self, rows: np.ndarray, kind: str, now: float) -> None:
        self._pub.publish(encode_table(rows, PREDICTED_COLUMNS))
        if kind == 'rows' and self._first_rows_s is None and rows.shape[0] > 0:
            self._first_rows_s = self.now_s()   # after the model run, not at the tick's start
        self._published = kind
        self._last_pub_s = now
        self.published += 1

    # --- diagnostics ------------------------------------------------------------------------------
    def health(self) -> Health:
        now = self.now_s()
        p = self.params
        h = Health(OK, 'predicting')
        monitors = [self.speed_in] + ([self.radius_in] if p['radius_source'] == 'topic' else [])
        h.values.update(self.fm_in.summary(now))
        for m in monitors:
            h.values.update(m.summary(now))
            if not m.fresh(now):
                h.raise_to(STALE, f'{m.name} stale (age {m.age_s(now):.1f} s > {m.timeout_s:g} s): '
                                  'empty prediction')
            err = m.recent_error(now, _RECENT_S)
            if err:
                h.raise_to(WARN, f'{m.name} rejected: {err}')
        if self._prediction_error:
            h.raise_to(ERROR, f'model: {self._prediction_error}')
        cal = self.calibration
        if self.calibration_error:
            h.raise_to(WARN, f'calibration: {self.calibration_error}; uncalibrated model')
        h.values.update({
            'calibration file': p['calibration_file'] or 'none',
            'calibrated modes': ', '.join(f'{k} x{v:.4f}' for k, v in sorted(self.calibrated.items())) or 'none',
            'calibration trains': 'n/a' if cal is None else str(cal.trains),
            'calibration last update': 'n/a' if cal is None else cal.last_update or 'n/a',
            'calibration loads': str(self.calibration_loads),
            'calibration error': self.calibration_error or 'none',
        })
        pred = self.prediction
        compute = np.asarray(self.compute_s) if self.compute_s else np.zeros(1)
        h.values.update({
            'scenario': self.scenario.name,
            'mounting': p['mounting'],
            'receiver distance [m]': f'{self.predictor.receiver.distance_m:g}',
            'radius source': p['radius_source'],
            'friction modifier on': str(bool(self.fm_in.value)).lower(),
            'published': 'none' if self._published is None else self._published,
            'tones': '0' if pred is None or self._published != 'rows' else str(len(pred.tones)),
            'fundamentals [Hz]': 'none' if pred is None else
            ','.join(f'{t.frequency_hz:.1f}' for t in pred.fundamentals) or 'none',
            'note': (pred.note if pred is not None else '') or 'none',
            'model runs': str(self.core.computed),
            'cache hits': str(self.core.cache_hits),
            'reused': str(self.core.reused),
            'model CPU mean [ms]': f'{compute.mean() * 1e3:.1f}',
            'model CPU max [ms]': f'{compute.max() * 1e3:.1f}',
            'first inputs to first prediction [s]': (
                'n/a' if self._inputs_s is None or self._first_rows_s is None
                else f'{self._first_rows_s - self._inputs_s:.3f}'),
            'last error': self.last_error or 'none',
        })
        return h


def _mtime(path: str) -> int | None:
    """Modification time of ``path``, ns (None: '' or no such file)."""
    if not path:
        return None
    try:
        return os.stat(path).st_mtime_ns
    except OSError:
        return None


def main(args: Sequence[str] | None = None) -> int:
    """``squeal-predictor [--ros-args ...]``."""
    return spin_node(PredictorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
