"""The whole chain over real DDS: predictor, detector and lubricator as processes; restarts; squeal-run."""
import math
import signal
import time

import numpy as np
from std_msgs.msg import Bool, Float32MultiArray, Float64, Float64MultiArray

from squeal_ros.detection import synthetic as sy
from squeal_ros.nodes.messages import decode_table
from squeal_ros.nodes.qos import EVENTS, LATCHED
from squeal_ros.wire import DETECTION_COLUMNS, PREDICTED_COLUMNS

START_S = 90.0
FS = 48000.0
BLOCK = 4800


class Feeder:
    """Publishes speed, radius and real-time audio blocks while spinning the test node."""

    def __init__(self, probe, node, spin, speed=8.333, radius=150.0):
        self.probe, self.node, self.spin = probe, node, spin
        self.speed = probe.publisher(Float64, '/train/speed')
        self.radius = probe.publisher(Float64, '/track/curve_radius')
        self.mic = probe.publisher(Float32MultiArray, '/mic/audio')
        self.v, self.r = speed, radius
        self.signal = None
        self.k = 0
        self.next_t = time.monotonic()
        self.sent: list[float] = []

    def _step(self):
        now = time.monotonic()
        if now >= self.next_t:
            self.speed.publish(Float64(data=self.v))
            self.radius.publish(Float64(data=self.r))
            if self.signal is not None:
                i = (self.k * BLOCK) % (len(self.signal) - BLOCK)
                m = Float32MultiArray()
                m.data = self.signal[i:i + BLOCK].tolist()
                self.mic.publish(m)
                self.sent.append(now)
                self.k += 1
            self.next_t += BLOCK / FS
            if self.next_t < now - 1.0:
                self.next_t = now
        return False

    def run(self, until, timeout_s):
        return self.spin(self.node, lambda: self._step() or until(), timeout_s, step_s=0.005)


def rows(entries, after=-math.inf):
    out = [decode_table(m)[1] for t, m in entries if t > after]
    return out[-1] if out else None


def test_chain_request_lubrication_and_restarts(nodes, ros, probe, spin):
    ctx, node = ros
    pred = nodes.start('predictor_node')
    # Onboard: the synthetic squeal below is a steady tone, which is what a microphone on the bogie hears.
    # At a wayside microphone a tone that keeps the predicted line without its Doppler glide is no passing
    # wheel, and is refused (test/detection/test_ghost_tones.py).
    det = nodes.start('detector_node', '-p', 'min_duration_s:=0.5', '-p', 'release_s:=1.0', '-p', 'mounting:=onboard')
    nodes.start('lubricator_sim_node', '-p', 'apply_duration_s:=2.0', '-p', 'lockout_s:=0.0')
    tones = probe.record(Float64MultiArray, '/squeal/predicted_tones', LATCHED)
    detections = probe.record(Float64MultiArray, '/squeal/detections', EVENTS)
    req = probe.record(Bool, '/friction_modifier/request', LATCHED)
    state = probe.record(Bool, '/friction_modifier/state', LATCHED)
    feed = Feeder(probe, node, spin)
    up = lambda: all(n in probe.status for n in ('/predictor', '/detector', '/lubricator_sim'))
    assert feed.run(up, START_S), [nodes.log(p) for p, _ in nodes.procs]

    # The prediction of the default scenario (metro wheel, wayside 7.5 m) for 30 km/h in a 150 m curve.
    assert feed.run(lambda: tones and rows(tones).shape[0] > 0, 30.0)
    table = rows(tones)
    c = {n: i for i, n in enumerate(PREDICTED_COLUMNS)}
    fund = table[np.isnan(table[:, c['harmonic_of_hz']])]
    # The dominant tone (rank 1): only a likely tone reaches the decision's confidence.
    tone = fund[fund[:, c['rank']] == 1.0][0]
    f0, spl = tone[c['frequency_hz']], tone[c['spl_db']]
    assert tone[c['dominant']] == 1.0 and 400.0 < f0 < 10000.0 and 40.0 < spl < 140.0
    # Synthetic squeal: the predicted tone at the predicted level in rolling noise 15 dB below.
    feed.signal = (sy.tone(20.0, FS, f0, spl) + sy.rolling_noise(20.0, FS, spl - 15.0, 7)).astype(np.float32)
    t_audio = time.monotonic()
    assert feed.run(lambda: any(m.data for _, m in req), 20.0), probe.values('/detector')
    t_req = next(t for t, m in req if m.data)
    assert t_req - t_audio < 2.5
    d = rows(detections)
    dc = {n: i for i, n in enumerate(DETECTION_COLUMNS)}
    assert abs(d[0, dc['frequency_hz']] - f0) < 1.0 and d[0, dc['matched_frequency_hz']] == f0
    assert abs(d[0, dc['level_db']] - spl) < 1.5
    # The lubricator applies for 2 s; the predictor switches to the friction-modifier law meanwhile.
    assert feed.run(lambda: any(m.data for _, m in state), 10.0)
    assert feed.run(lambda: probe.values('/predictor').get('friction modifier on') == 'true', 5.0)
    t_on = next(t for t, m in state if m.data)
    assert feed.run(lambda: state[-1][1].data is False, 10.0), ([(t - t_on, m.data) for t, m in state],
                                                                [nodes.log(p) for p, _ in nodes.procs])
    t_off = state[-1][0]
    assert 1.5 < t_off - t_on < 3.0
    # Topic edge and Trigger service both reached the controller: one application, the other refused as busy.
    assert feed.run(lambda: probe.values('/lubricator_sim').get('applications') == '1'
                    and probe.values('/lubricator_sim').get('refusals') == '1', 5.0), probe.values('/lubricator_sim')

    def crash(proc, name):
        """Kill a node as a crash would; return the time. What it had sent is in, its diagnostics forgotten."""
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        t = time.monotonic()
        feed.run(lambda: False, 0.3)
        probe.status.pop(name, None)
        return t

    def own_recovery_s(name, key):
        """The restarted node's own start-up recovery from its diagnostics, s."""
        assert feed.run(lambda: probe.values(name).get(key, 'n/a') != 'n/a', 5.0), probe.values(name)
        return float(probe.values(name)[key])

    # Restart the predictor mid-stream (killed, as by a crash): it answers within 2 s of coming up.
    t_kill = crash(pred, '/predictor')
    nodes.start('predictor_node')
    # Up = the first table the restarted node delivers: its empty start-up table, or, when the probe
    # matches the new publisher late (transient local keeps only the last table), already a
    # prediction. Back = the first prediction from then on.
    up_t = lambda: next((t for t, m in tones if t > t_kill), None)
    back_t = lambda: next((t for t, m in tones if up_t() is not None and t >= up_t()
                           and decode_table(m)[1].shape[0] > 0), None)
    assert feed.run(lambda: back_t() is not None, START_S)
    # Within 2 s as the node sees it: from its inputs' arrival to its first prediction. End to end,
    # from its first table to its first prediction, DDS also has to match the test's publishers
    # with the new node's subscriptions: under 2 s here when the machine is quiet, up to 2.7 s
    # measured on a loaded CI run, so that figure gets a wider bound.
    assert own_recovery_s('/predictor', 'first inputs to first prediction [s]') < 2.0
    assert back_t() - up_t() < 5.0, (back_t() - up_t(), back_t() - t_kill)

    # Restart the detector mid-stream: detections again within 2 s of coming up.
    t_kill = crash(det, '/detector')
    nodes.start('detector_node', '-p', 'min_duration_s:=0.5', '-p', 'mounting:=onboard')
    # Up = its start-up publication of the request (False, latched), then the first detection.
    up = lambda: next((t for t, m in req if t > t_kill), None)
    back = lambda: next((t for t, m in detections if up() is not None and t > up()
                         and decode_table(m)[1].shape[0] > 0), None)
    assert feed.run(lambda: back() is not None, START_S)
    assert own_recovery_s('/detector', 'first audio to first detection [s]') < 2.0
    assert back() - up() < 5.0, (back() - up(), back() - t_kill)

def test_squeal_run_with_site_params_file(nodes, ros, probe, spin):
    ctx, node = ros
    nodes.start('run_all', '--params-file', 'config/nodes/wayside_site.yaml')  # the shipped site file
    tones = probe.record(Float64MultiArray, '/squeal/predicted_tones', LATCHED)
    speed = probe.publisher(Float64, '/train/speed')
    up = lambda: all(n in probe.status for n in ('/predictor', '/detector', '/lubricator_sim'))
    assert spin(node, up, START_S), nodes.log(nodes.procs[-1][0])
    # Radius from the site file (150 m): speed alone gives a prediction.
    last = [0.0]

    def fed():
        if time.monotonic() - last[0] > 0.05:
            speed.publish(Float64(data=8.333))
            last[0] = time.monotonic()
        return tones and rows(tones).shape[0] > 0
    assert spin(node, fed, 30.0)
    assert probe.values('/predictor')['radius source'] == 'parameter'
    assert probe.status['/detector'].hardware_id == probe.status['/predictor'].hardware_id != ''
