"""Predictor node over real DDS: predictions, coalescing, bad inputs, staleness, params file, remap."""
import math
import time

import numpy as np
import pytest
from std_msgs.msg import Bool, Float64, Float64MultiArray

from squeal_ros.model.prediction import SquealPredictor
from squeal_ros.model.scenario import load_scenario
from squeal_ros.nodes.messages import decode_table
from squeal_ros.nodes.qos import LATCHED
from squeal_ros.wire import PREDICTED_COLUMNS

START_S = 90.0  # imports take long on a loaded 2-core machine


def pump(spin, node, until, publish, timeout_s, period_s=0.05):
    """Spin until ``until()``, calling ``publish()`` every ``period_s``."""
    last = [0.0]

    def step():
        now = time.monotonic()
        if now - last[0] >= period_s:
            publish()
            last[0] = now
        return until()
    return spin(node, step, timeout_s, step_s=0.005)


def rows_of(entry):
    return decode_table(entry[1])[1]


@pytest.fixture(scope='module')
def metro():
    return load_scenario('metro_wheel')


def test_predictor_chain_faults_and_staleness(nodes, ros, probe, spin, metro):
    ctx, node = ros
    nodes.start('predictor_node', '-p', 'input_timeout_s:=1.5')
    tones = probe.record(Float64MultiArray, '/squeal/predicted_tones', LATCHED)
    speed = probe.publisher(Float64, '/train/speed')
    radius = probe.publisher(Float64, '/track/curve_radius')
    assert spin(node, lambda: '/predictor' in probe.status, START_S), nodes.log(nodes.procs[0][0])
    # Before any input: STALE and an empty (latched) table.
    assert probe.level('/predictor') == 3
    assert spin(node, lambda: tones, 10.0) and rows_of(tones[-1]).shape == (0, len(PREDICTED_COLUMNS))

    good = lambda: (speed.publish(Float64(data=8.333)), radius.publish(Float64(data=150.0)))
    assert pump(spin, node, lambda: tones and rows_of(tones[-1]).shape[0] > 0, good, 30.0)
    rows = rows_of(tones[-1])
    expected = SquealPredictor(metro, receiver='wayside').compute(8.333, 150.0).rows(PREDICTED_COLUMNS)
    np.testing.assert_allclose(rows, expected, equal_nan=True)
    # Physics of the columns: L_p = L_W - 10 lg(2 pi r^2) at the 7.5 m wayside position (doc/model.md).
    cols = {c: i for i, c in enumerate(PREDICTED_COLUMNS)}
    np.testing.assert_allclose(rows[:, cols['spl_db']], rows[:, cols['lw_db']] - 10 * np.log10(2 * np.pi * 7.5**2),
                               atol=1e-6)
    fundamentals = rows[np.isnan(rows[:, cols['harmonic_of_hz']]), cols['frequency_hz']]
    # The metro wheel's axial modes near 1167 Hz (control-measures paper) squeal in this curve.
    assert np.any(np.abs(fundamentals - 1167.0) < 0.02 * 1167.0)

    # 100 Hz input with noise inside the tolerances: one model run, publications at the set rate only.
    rng = np.random.default_rng(5)
    assert spin(node, lambda: int(probe.values('/predictor')['model runs']) >= 1, 5.0)
    n0 = len(tones)
    runs0 = int(probe.values('/predictor')['model runs'])
    noisy = lambda: (speed.publish(Float64(data=8.333 + rng.uniform(-0.1, 0.1))),
                     radius.publish(Float64(data=150.0 * (1 + rng.uniform(-0.005, 0.005)))))
    received0 = int(probe.values('/predictor')['speed received'])
    sent = []
    t0 = time.monotonic()
    pump(spin, node, lambda: time.monotonic() - t0 > 3.0, lambda: sent.append(noisy()), 5.0, period_s=0.01)
    n1, elapsed = len(tones), time.monotonic() - t0
    assert len(sent) / elapsed > 50.0
    # The node took most of them (best effort may drop some on a loaded machine) ...
    assert spin(node, lambda: int(probe.values('/predictor')['speed received']) - received0 > 0.5 * len(sent), 3.0)
    # ... and ran the model no further time.
    assert int(probe.values('/predictor')['model runs']) == runs0
    assert n1 - n0 <= elapsed * 1.0 + 2  # 1 Hz republication, not one message per input

    # Bad speeds and radii: rejected, diagnosed, the last good value is kept meanwhile.
    for bad_speed, bad_radius in [(math.nan, 150.0), (-1.0, 150.0), (200.0, 150.0), (8.333, 0.0),
                                  (8.333, -5.0), (8.333, math.nan)]:
        t0 = time.monotonic()
        pump(spin, node, lambda: time.monotonic() - t0 > 0.3,
             lambda: (speed.publish(Float64(data=bad_speed)), radius.publish(Float64(data=bad_radius))), 1.0)
    assert spin(node, lambda: int(probe.values('/predictor').get('radius rejected', 0)) >= 3, 5.0)
    v = probe.values('/predictor')
    assert int(v['speed rejected']) >= 3
    assert 'speed_m_s' in v['speed last error'] and 'radius_m' in v['radius last error']
    assert probe.level('/predictor') in (1, 3)
    assert rows_of(tones[-1]).shape[0] > 0
    # Only bad input for longer than the timeout: STALE and empty predictions.
    assert pump(spin, node, lambda: probe.level('/predictor') == 3 and rows_of(tones[-1]).shape[0] == 0,
                lambda: (speed.publish(Float64(data=math.nan)), radius.publish(Float64(data=-1.0))), 10.0)
    assert 'stale' in probe.status['/predictor'].message
    # Good input again: the node answers.
    assert pump(spin, node, lambda: rows_of(tones[-1]).shape[0] > 0, good, 10.0)

    # Friction modifier on the rail: the model switches to the friction-modifier law.
    # A controller's latched state: the predictor's volatile subscription gets what is published once it
    # has matched (a transient-local subscription would not match a volatile controller at all).
    fm = probe.publisher(Bool, '/friction_modifier/state', LATCHED)
    assert spin(node, lambda: fm.get_subscription_count() > 0, 10.0)
    fm.publish(Bool(data=True))
    fm_expected = SquealPredictor(metro, receiver='wayside').compute(8.333, 150.0, True).rows(PREDICTED_COLUMNS)
    assert fm_expected.shape != expected.shape or not np.allclose(fm_expected, expected, equal_nan=True)
    # The state is published again while waiting (as a controller does on a timer): a sample written
    # while the predictor's side of the match was still being set up can be lost (CI, loaded host).
    assert pump(spin, node, lambda: probe.values('/predictor').get('friction modifier on') == 'true'
                and rows_of(tones[-1]).shape == fm_expected.shape,
                lambda: (good(), fm.publish(Bool(data=True))), 10.0, period_s=0.2)
    np.testing.assert_allclose(rows_of(tones[-1]), fm_expected, equal_nan=True)


def test_predictor_params_file_remap_and_parameter_service(nodes, ros, probe, spin, metro, tmp_path):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    ctx, node = ros
    params = tmp_path / 'predictor.yaml'
    params.write_text('predictor:\n  ros__parameters:\n    mounting: onboard\n    radius_source: parameter\n'
                      '    curve_radius_m: 200\n')  # an integer for a double is accepted
    nodes.start('predictor_node', '--params-file', str(params), '-r', '/train/speed:=/test/speed')
    tones = probe.record(Float64MultiArray, '/squeal/predicted_tones', LATCHED)
    speed = probe.publisher(Float64, '/test/speed')
    assert spin(node, lambda: '/predictor' in probe.status, START_S), nodes.log(nodes.procs[0][0])
    pub = lambda: speed.publish(Float64(data=10.0))
    assert pump(spin, node, lambda: tones and rows_of(tones[-1]).shape[0] > 0, pub, 30.0)
    onboard = SquealPredictor(metro, receiver='onboard').compute(10.0, 200.0).rows(PREDICTED_COLUMNS)
    np.testing.assert_allclose(rows_of(tones[-1]), onboard, equal_nan=True)
    v = probe.values('/predictor')
    assert v['receiver distance [m]'] == '0.3' and v['radius source'] == 'parameter'

    client = AsyncParameterClient(node, 'predictor')
    assert client.wait_for_services(20.0)
    # Out of the descriptor's range: refused by rclpy; at the open bound 0: by the node's callback.
    for bad, reason in ((-5.0, 'out of range'), (0.0, 'curve_radius_m = 0.0 is invalid: allowed (0, inf] m')):
        fut = client.set_parameters([Parameter('curve_radius_m', Parameter.Type.DOUBLE, bad)])
        assert spin(node, fut.done, 20.0)
        res = fut.result().results[0]
        assert not res.successful and 'curve_radius_m' in res.reason and reason in res.reason
    fut = client.set_parameters([Parameter('mounting', Parameter.Type.STRING, 'wayside')])
    assert spin(node, fut.done, 20.0) and fut.result().results[0].successful
    wayside = SquealPredictor(metro, receiver='wayside').compute(10.0, 200.0).rows(PREDICTED_COLUMNS)
    assert pump(spin, node, lambda: np.allclose(rows_of(tones[-1]), wayside, equal_nan=True), pub, 20.0)
    # Same tones, 20 lg(7.5 / 0.3) = 28.0 dB lower at the wayside microphone (hemispherical spreading).
    i = PREDICTED_COLUMNS.index('spl_db')
    np.testing.assert_allclose(onboard[:, i] - wayside[:, i], 20 * np.log10(7.5 / 0.3), atol=1e-9)
