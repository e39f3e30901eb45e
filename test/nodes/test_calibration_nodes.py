"""Site calibration over real DDS: the predictor applies a calibration file, the detector learns one.

The synthetic wheel rings its (4,0) mode 2.5 % below the metro_wheel preset (2009.8 Hz at 30 km/h
in a 150 m curve): outside the matching's 2 % window, inside the learner's 5 %; no other
fundamental of the preset lies within 5 % of it, so the learner has one mode to find.
"""
import math
from pathlib import Path

import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float32MultiArray, Float64, Float64MultiArray
from std_srvs.srv import Trigger

from squeal_ros.detection import synthetic as sy
from squeal_ros.model.prediction import SquealPredictor
from squeal_ros.model.scenario import load_scenario
from squeal_ros.nodes.messages import decode_table, encode_table
from squeal_ros.nodes.qos import LATCHED
from squeal_ros.runtime.calibration import (
    ModeCalibration,
    SiteCalibration,
    apply_calibration,
    load_calibration,
    save_calibration,
)
from squeal_ros.wire import PREDICTED_COLUMNS, mode_id

START_S = 90.0
V, R = 8.333, 150.0
SHIFT = 0.975
BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
C = {c: i for i, c in enumerate(PREDICTED_COLUMNS)}


def site_file(path: Path, ratio: float = SHIFT, spread: float = 0.001, matches: int = 8) -> Path:
    f_model = 2009.767
    mode = ModeCalibration('(4,0)', f_model, f_model * ratio, ratio, spread, matches, matches, True)
    return save_calibration(SiteCalibration('metro_wheel', matches, '2026-12-16T18:00:00Z', (mode,)), path)


def row_of(rows, label):
    fund = [r for r in rows if r[C['mode_id']] == mode_id(label) and math.isnan(r[C['harmonic_of_hz']])]
    assert len(fund) == 1, label
    return fund[0]


def test_predictor_applies_and_reloads_the_calibration(nodes, ros, probe, spin, tmp_path):
    ctx, node = ros
    path = site_file(tmp_path / 'site.yaml')
    nodes.start('predictor_node', '-p', f'calibration_file:={path}', '-p', 'radius_source:=parameter',
                '-p', f'curve_radius_m:={R}')
    got = probe.record(Float64MultiArray, '/squeal/predicted_tones', LATCHED)
    speed = probe.publisher(Float64, '/train/speed', 10)
    sc = load_scenario('metro_wheel')
    plain = SquealPredictor(sc, receiver='wayside').compute(V, R).rows(PREDICTED_COLUMNS)
    cal = load_calibration(path)
    expected = SquealPredictor(apply_calibration(sc, cal), receiver='wayside').compute(V, R).rows(
        PREDICTED_COLUMNS, {'(4,0)': SHIFT})

    def latest_rows():
        if not got:
            return None
        speed.publish(Float64(data=V))
        return decode_table(got[-1][1])[1]

    def fed(condition):
        # Speed keeps coming while the test waits: older than input_timeout_s (2 s), the status is STALE.
        return lambda: latest_rows() is not None and condition()

    def shows(table):
        rows = latest_rows()
        return rows is not None and rows.shape == table.shape and np.allclose(rows, table, equal_nan=True)

    assert spin(node, lambda: shows(expected), START_S), nodes.log(nodes.procs[0][0])
    rows = latest_rows()
    moved, before = row_of(rows, '(4,0)'), row_of(plain, '(4,0)')
    # The line moved with its mode (the crossing follows the mode within 0.15 %) and its window narrowed
    # to the 90 % prediction interval of 8 matches with a spread of 0.001 over the matching's acceptance
    # for the least likely rank: t_0.95(7) = 1.8946, 1.8946 x 0.001 sqrt(1 + 1/8) / (sqrt(2 ln 2.5) / 2).
    assert moved[C['frequency_hz']] == pytest.approx(SHIFT * before[C['frequency_hz']], rel=0.0015)
    assert moved[C['relative_uncertainty']] == pytest.approx(
        1.8946 * 0.001 * math.sqrt(1 + 1 / 8) / (math.sqrt(2 * math.log(2.5)) / 2), rel=1e-3)
    assert before[C['relative_uncertainty']] == pytest.approx(0.02)
    assert moved[C['calibration_ratio']] == SHIFT and before[C['calibration_ratio']] == 1.0
    assert spin(node, fed(lambda: '(4,0) x0.9750' in probe.values('/predictor').get('calibrated modes', '')), 5.0)
    assert probe.values('/predictor')['calibration file'] == str(path)
    assert spin(node, fed(lambda: probe.level('/predictor') == 0), 5.0), probe.status['/predictor'].message

    # The file goes bad (e.g. edited by hand): reported in one line, the model runs uncalibrated.
    path.write_text('site_calibration: 1\nmodes:\n  - {mode: "(4,0)", ratio: 0.5}\n')
    assert spin(node, lambda: shows(plain), 15.0)
    assert spin(node, fed(lambda: probe.level('/predictor') == 1), 5.0)
    msg = probe.status['/predictor'].message
    assert 'calibration: calibration.modes[0]' in msg and 'uncalibrated model' in msg, msg
    assert probe.values('/predictor')['calibrated modes'] == 'none'

    # A good file again (the detector rewrote it): picked up by its modification time.
    site_file(path, ratio=0.98)
    again = SquealPredictor(apply_calibration(sc, load_calibration(path)), receiver='wayside').compute(V, R)
    assert spin(node, lambda: shows(again.rows(PREDICTED_COLUMNS, {'(4,0)': 0.98})), 15.0)
    assert spin(node, fed(lambda: probe.level('/predictor') == 0), 5.0)

    # The parameter: '' is the uncalibrated model at once, a path is loaded at once.
    client = AsyncParameterClient(node, 'predictor')
    assert client.wait_for_services(20.0)
    for value, table in (('', plain), (str(path), again.rows(PREDICTED_COLUMNS, {'(4,0)': 0.98}))):
        fut = client.set_parameters([Parameter('calibration_file', Parameter.Type.STRING, value)])
        assert spin(node, fut.done, 20.0) and fut.result().results[0].successful
        assert spin(node, lambda: shows(table), 5.0)
        assert spin(node, fed(lambda: probe.values('/predictor').get('calibration file') == (value or 'none')), 5.0)


def bursts(n, fs, f, seed):
    """n trains: a 1.5 s squeal at f (a 0.05 % wheel-to-wheel scatter) then 1.5 s of rolling noise."""
    parts = []
    for k in range(n):
        fk = f * (1 + 0.0005 * (k - (n - 1) / 2))
        parts += [sy.tone(1.5, fs, fk, 85.0) + sy.rolling_noise(1.5, fs, 70.0, seed + k),
                  sy.rolling_noise(1.5, fs, 70.0, seed + 100 + k)]
    return np.concatenate(parts)


def test_detector_learns_writes_and_resets_the_calibration(nodes, ros, probe, spin, streamer, tmp_path):
    ctx, node = ros
    fs = 48000.0
    path = tmp_path / 'site.yaml'
    nodes.start('detector_node', '-p', 'mounting:=onboard', '-p', f'calibration_file:={path}',
                '-p', 'calibration_min_matches:=3', '-p', 'calibration_write_interval_s:=0.5',
                '-p', 'train_gap_s:=1.0')
    tones = probe.publisher(Float64MultiArray, '/squeal/predicted_tones', LATCHED)
    mic = probe.publisher(Float32MultiArray, '/mic/audio', BEST_EFFORT)
    sc = load_scenario('metro_wheel')
    pred = SquealPredictor(sc, receiver='onboard').compute(V, R)
    f40 = next(t.frequency_hz for t in pred.fundamentals if t.mode == '(4,0)')
    table = encode_table(pred.rows(PREDICTED_COLUMNS), PREDICTED_COLUMNS)
    assert spin(node, lambda: '/detector' in probe.status, START_S), nodes.log(nodes.procs[0][0])
    tones.publish(table)
    assert spin(node, lambda: probe.values('/detector').get('predicted tones in use', '0') != '0', 10.0)
    assert probe.values('/detector')['calibration learning'] == 'true'
    seen = []

    def on_block(k, t):
        if k % 5 == 0:
            tones.publish(table)
        if path.exists():   # every version a reader meets is whole (written atomically)
            seen.append(load_calibration(path).trains)

    streamer(node, mic, bursts(4, fs, SHIFT * f40, 1), 4800, fs, on_block=on_block)
    learnt = lambda: '(4,0)' in probe.values('/detector').get('calibrated modes', '')
    assert spin(node, learnt, 10.0), probe.values('/detector')
    assert spin(node, lambda: path.exists() and load_calibration(path).trains == 4, 5.0)
    cal = load_calibration(path)
    m = cal.mode('(4,0)')
    assert m is not None and m.applied and m.matches == 4 and m.trains == 4
    assert m.ratio == pytest.approx(SHIFT, abs=0.001)
    assert m.measured_frequency_hz == pytest.approx(SHIFT * f40, rel=0.001)
    assert seen and seen == sorted(seen)
    assert not list(tmp_path.glob('.site.yaml.*'))   # no temporary file left behind
    v = probe.values('/detector')
    assert 1 <= int(v['calibration writes']) <= int(v['calibration events']) == 4
    assert v['calibration trains'] == '4' and v['calibration error'] == 'none'

    # Reset: the learner forgets and the file is rewritten empty.
    client = node.create_client(Trigger, '/detector/reset_calibration')
    assert client.wait_for_service(timeout_sec=10.0)
    future = client.call_async(Trigger.Request())
    assert spin(node, future.done, 10.0) and future.result().success, future.result()
    empty = load_calibration(path)
    assert empty.modes == () and empty.trains == 0 and empty.observations == ()
    assert spin(node, lambda: probe.values('/detector').get('calibrated modes') == 'none', 5.0)

    # The predictor now applies a calibration of 0.975: the learner divides it out and learns against the
    # model again (0.975), not against the calibrated line (1.0). A long write interval holds the new
    # estimate back (the file is not rewritten on every event) until calibration_file changes: then
    # what was learnt goes to the old file, and the node learns anew for the new one.
    params = AsyncParameterClient(node, 'detector')
    assert params.wait_for_services(20.0)
    fut = params.set_parameters([Parameter('calibration_write_interval_s', Parameter.Type.DOUBLE, 3600.0)])
    assert spin(node, fut.done, 20.0) and fut.result().results[0].successful
    writes = int(probe.values('/detector')['calibration writes'])
    calibrated = SquealPredictor(apply_calibration(sc, load_calibration(site_file(tmp_path / 'applied.yaml'))),
                                 receiver='onboard').compute(V, R)
    table = encode_table(calibrated.rows(PREDICTED_COLUMNS, {'(4,0)': SHIFT}), PREDICTED_COLUMNS)
    tones.publish(table)
    streamer(node, mic, bursts(3, fs, SHIFT * f40, 11), 4800, fs, on_block=on_block)
    assert spin(node, lambda: probe.values('/detector').get('calibration events') == '7', 10.0)
    assert spin(node, lambda: '(4,0)' in probe.values('/detector').get('calibrated modes', ''), 5.0)
    assert int(probe.values('/detector')['calibration writes']) == writes
    assert load_calibration(path).trains == 0            # held back by the interval
    other = tmp_path / 'other.yaml'
    fut = params.set_parameters([Parameter('calibration_file', Parameter.Type.STRING, str(other))])
    assert spin(node, fut.done, 20.0) and fut.result().results[0].successful
    again = load_calibration(path)
    m = again.mode('(4,0)')
    assert again.trains == 3 and m is not None and m.applied and m.ratio == pytest.approx(SHIFT, abs=0.001)
    assert not other.exists()
    assert spin(node, lambda: probe.values('/detector').get('calibration file') == str(other), 5.0)
    assert probe.values('/detector')['calibrated modes'] == 'none'
