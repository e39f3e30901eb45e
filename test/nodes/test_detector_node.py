"""Detector node over real DDS: detections, latched request, late joiner, stale inputs, bad audio."""
import math
import time

import numpy as np
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool, Float32MultiArray, Float64MultiArray, MultiArrayDimension

from squeal_ros.detection import synthetic as sy
from squeal_ros.nodes.messages import decode_table, encode_table
from squeal_ros.nodes.qos import EVENTS, LATCHED
from squeal_ros.wire import DETECTION_COLUMNS, PREDICTED_COLUMNS

START_S = 90.0
F0 = 1170.4          # predicted fundamental of the metro wheel at 30 km/h in a 150 m curve, Hz
LEVEL = 85.0         # tone level, dB re 20 uPa
BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)


def predicted(f0=F0, spl=LEVEL):
    # The first seven columns: a table without the ranking columns is read by name as well.
    row = [f0, spl, spl, spl + 26.5, 0.01, 1.2, math.nan]
    return encode_table(np.array([row]), PREDICTED_COLUMNS[:len(row)])


def squeal(duration_s, fs=48000.0, f=F0, level=LEVEL, seed=1):
    return sy.tone(duration_s, fs, f, level) + sy.rolling_noise(duration_s, fs, 70.0, seed)


def test_detector_matched_squeal_request_and_staleness(nodes, ros, probe, spin, streamer):
    import rclpy
    ctx, node = ros
    nodes.start('detector_node', '-p', 'min_duration_s:=0.5', '-p', 'release_s:=1.0',
                '-p', 'predicted_timeout_s:=1.5')
    det = probe.record(Float64MultiArray, '/squeal/detections', EVENTS)
    req = probe.record(Bool, '/friction_modifier/request', LATCHED)
    tones = probe.publisher(Float64MultiArray, '/squeal/predicted_tones', LATCHED)
    # A best-effort microphone driver: the detector's best-effort subscription matches it.
    mic = probe.publisher(Float32MultiArray, '/mic/audio', BEST_EFFORT)
    assert spin(node, lambda: '/detector' in probe.status and req, START_S), nodes.log(nodes.procs[0][0])
    assert req[-1][1].data is False   # start-up state, latched

    # Predicted tones that went stale (older than predicted_timeout_s): squeal is not matched, no request.
    tones.publish(predicted())
    assert spin(node, lambda: probe.values('/detector').get('predicted tones in use') == '1', 10.0)
    time.sleep(2.0)
    x = squeal(1.5)
    streamer(node, mic, x, 4800, 48000.0)
    assert spin(node, lambda: det and decode_table(det[-1][1])[1].shape[0] > 0, 5.0)
    rows = decode_table(det[-1][1])[1]
    assert math.isnan(rows[0, DETECTION_COLUMNS.index('matched_frequency_hz')])
    assert all(m.data is False for _, m in req)
    assert 'predicted tones stale' in probe.status['/detector'].message

    # Fresh prediction: matched squeal lasting min_duration_s requests the friction modifier.
    tones.publish(predicted())
    assert spin(node, lambda: probe.values('/detector').get('predicted tones in use') == '1', 10.0)
    sent = {}
    first_true = lambda: next((t for t, m in req if m.data), None)

    def on_block(k, t):
        sent.setdefault(k, t)
        if k % 5 == 4:
            tones.publish(predicted())   # the predictor republishes at 1 Hz
    streamer(node, mic, squeal(3.0, seed=2), 4800, 48000.0, on_block=on_block,
             until=lambda: first_true() is not None and len(sent) > 15)
    assert spin(node, lambda: first_true() is not None, 5.0)
    # Requested after 0.5 s of continuous matched tone, plus the analysis delay (< 1 frame + 1 block).
    delay = first_true() - sent[0]
    assert 0.5 < delay < 1.5, delay
    rows = decode_table(det[-1][1])[1]
    assert rows.shape[0] >= 1
    c = {name: i for i, name in enumerate(DETECTION_COLUMNS)}
    assert rows[0, c['frequency_hz']] == pytest.approx(F0, abs=1.0)
    assert rows[0, c['level_db']] == pytest.approx(LEVEL, abs=1.0)
    assert rows[0, c['matched_frequency_hz']] == pytest.approx(F0)
    assert rows[0, c['prominence_db']] > 15.0
    assert spin(node, lambda: 'matched squeal at 1170' in probe.values('/detector')['last request'], 3.0)

    # A late-joining subscriber gets the current request at once (transient local).
    late_node = rclpy.create_node('late_joiner', context=ctx)
    late = []
    late_node.create_subscription(Bool, '/friction_modifier/request', lambda m: late.append(m.data), LATCHED)
    assert spin(late_node, lambda: late, 10.0) and late[-1] is True
    late_node.destroy_node()

    # No audio: STALE, and the request is withdrawn.
    assert spin(node, lambda: req[-1][1].data is False and probe.level('/detector') == 3, 10.0)
    assert 'audio stale' in probe.status['/detector'].message


def test_detector_bad_audio_params_file_and_remap(nodes, ros, probe, spin, streamer, tmp_path):
    ctx, node = ros
    fs = 16000.0
    params = tmp_path / 'detector.yaml'
    params.write_text('detector:\n  ros__parameters:\n    sample_rate_hz: 16000.0\n    full_scale: 1.0\n'
                      '    policy: any_tonal\n    min_duration_s: 0.5\n    queue_blocks: 8\n')
    nodes.start('detector_node', '--params-file', str(params), '-r', '/mic/audio:=/test/mic')
    det = probe.record(Float64MultiArray, '/squeal/detections', EVENTS)
    req = probe.record(Bool, '/friction_modifier/request', LATCHED)
    mic = probe.publisher(Float32MultiArray, '/test/mic', 10)  # a reliable publisher this time
    assert spin(node, lambda: '/detector' in probe.status, START_S), nodes.log(nodes.procs[0][0])
    issues = lambda: probe.values('/detector').get('issues', '')

    def msg(samples, dims=()):
        m = Float32MultiArray()
        m.data = np.asarray(samples, dtype=np.float32).tolist()
        m.layout.dim = [MultiArrayDimension(label=f'd{k}', size=n, stride=n) for k, n in enumerate(dims)]
        return m

    def wait_issue(kind):
        return spin(node, lambda: f'{kind}=' in issues(), 10.0)

    mic.publish(msg([]))                                   # empty block
    assert wait_issue('empty')
    mic.publish(msg(np.zeros(3200), dims=(2, 1600)))        # two channels: wrong layout
    assert wait_issue('wrong_layout')
    bad = np.zeros(1600)
    bad[100] = math.nan
    mic.publish(msg(bad))                                  # NaN sample
    assert wait_issue('non_finite')
    assert 'non_finite' in probe.values('/detector')['last issue'] or spin(
        node, lambda: 'non_finite' in probe.values('/detector')['last issue'], 3.0)
    mic.publish(msg(np.full(1600, 1e30)))                   # no sound: a broken driver's bytes
    assert wait_issue('out_of_range')
    assert probe.values('/detector')['flanging'] == 'judged'   # 16 kHz holds 3-7.2 kHz of its band

    # Clipped squeal (full_scale 1.0): tonal squeal is seen, but no request while clipped.
    a = sy.amplitude_from_level(100.0)   # 2.83 Pa amplitude against a 1.0 full scale
    clipped = np.clip(sy.tone(1.5, fs, 1000.0, 100.0), -1.0, 1.0)
    assert a > 1.0
    streamer(node, mic, clipped, 1600, fs)
    assert wait_issue('clipping')
    assert spin(node, lambda: 'clipped' in probe.values('/detector').get('last suppression', ''), 5.0)
    assert all(m.data is False for _, m in req)

    # A gap of 1 s in the stream, then a burst of 10 s of audio at 10x real time into an 8-block queue.
    time.sleep(1.0)
    noise = sy.rolling_noise(10.0, fs, 60.0, 4)
    t0 = time.monotonic()
    streamer(node, mic, noise, 1600, fs * 10.0)
    assert time.monotonic() - t0 < 3.0
    assert spin(node, lambda: int(probe.values('/detector').get('gaps', 0)) >= 1, 5.0)
    v = probe.values('/detector')
    burst_seen = float(v['audio real-time factor']) > 1.5 or int(v['dropped blocks']) > 0
    assert burst_seen or spin(node, lambda: float(probe.values('/detector')['audio real-time factor']) > 1.5, 2.0)
    assert int(probe.values('/detector')['queue high water']) <= 8
    assert probe.level('/detector') == 1    # WARN: the diagnostics say what happened

    # Good audio again: the node answers, at the rate of the params file (a 1 kHz tone reads 1 kHz).
    n0 = len(det)
    x = sy.tone(3.0, fs, 1000.0, 80.0) + sy.rolling_noise(3.0, fs, 60.0, 5)
    streamer(node, mic, x, 1600, fs, until=lambda: any(m.data for _, m in req))
    assert spin(node, lambda: any(m.data for _, m in req), 5.0), probe.values('/detector')
    found = [decode_table(m)[1] for _, m in det[n0:]]
    freqs = np.concatenate([r[:, 0] for r in found if r.size])
    assert freqs.size and np.all(np.abs(freqs - 1000.0) < 1.0)
    assert spin(node, lambda: probe.values('/detector')['last request'].startswith('tonal squeal at 1000'), 3.0)
