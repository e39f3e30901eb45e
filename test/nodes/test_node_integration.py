"""ROS integration as integrators see it, over real DDS: QoS matching and overrides, latched outputs for
late joiners, lifecycle transitions through their services, parameter changes, namespaces, the two-microphone
site of squeal-run."""
import math
import time

import numpy as np
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu
from std_msgs.msg import Bool, Float32MultiArray, Float64, Float64MultiArray
from std_srvs.srv import Trigger

from squeal_ros.detection import synthetic as sy
from squeal_ros.nodes.messages import decode_table, encode_table
from squeal_ros.nodes.qos import EVENTS, LATCHED
from squeal_ros.wire import PREDICTED_COLUMNS

START_S = 90.0
FS = 48000.0
BLOCK = 4800
F0 = 1170.4          # predicted fundamental of the metro wheel at 30 km/h in a 150 m curve, Hz
LEVEL = 85.0         # tone level, dB re 20 uPa
#: What a lubrication controller or a speed source creates with rclpy defaults: reliable, volatile, depth 10.
DEFAULT_QOS = QoSProfile(depth=10)
#: What a sensor driver creates (rclpy.qos.qos_profile_sensor_data): best effort, volatile.
SENSOR_QOS = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)


def predicted(f0=F0, spl=LEVEL):
    row = [f0, spl, spl, spl + 26.5, 0.01, 1.2, math.nan]   # without the ranking columns: read by name
    return encode_table(np.array([row]), PREDICTED_COLUMNS[:len(row)])


def block_msg(x):
    m = Float32MultiArray()
    m.data = np.asarray(x, dtype=np.float32).tolist()
    return m


def call(node, spin, client, request, timeout_s=20.0):
    assert spin(node, client.service_is_ready, timeout_s), client.srv_name
    future = client.call_async(request)
    assert spin(node, future.done, timeout_s), client.srv_name
    return future.result()


SITE_ISOLATED = """
nodes:
  predictor:
    kind: predictor
    remap: {squeal/predicted_tones: out/predicted_tones}
  detector:
    kind: detector
    remap: {friction_modifier/request: out/request, squeal/detections: out/detections}
  lubricator_sim:
    kind: lubricator_sim
    remap: {friction_modifier/state: out/state}
  curvature_estimator:
    kind: curvature_estimator
    remap: {track/curve_radius: out/curve_radius}
"""

#: (node, monitor) that counts each input topic, fed here by the test only (outputs remapped to out/).
INPUTS = {
    '/mic/audio': [('/detector', 'audio')],
    '/squeal/predicted_tones': [('/detector', 'predicted_tones')],
    '/train/speed': [('/predictor', 'speed'), ('/detector', 'speed'), ('/curvature_estimator', 'speed')],
    '/track/curve_radius': [('/predictor', 'radius')],
    '/friction_modifier/state': [('/predictor', 'friction_modifier_state')],
    '/friction_modifier/request': [('/lubricator_sim', 'request')],
    '/imu': [('/curvature_estimator', 'imu')],
}
TYPES = {'/mic/audio': Float32MultiArray, '/squeal/predicted_tones': Float64MultiArray, '/train/speed': Float64,
         '/track/curve_radius': Float64, '/friction_modifier/state': Bool, '/friction_modifier/request': Bool,
         '/imu': Imu}


def sample(topic):
    return {'/mic/audio': lambda: block_msg(np.zeros(BLOCK)), '/squeal/predicted_tones': predicted,
            '/train/speed': lambda: Float64(data=8.0), '/track/curve_radius': lambda: Float64(data=150.0),
            '/friction_modifier/state': lambda: Bool(data=False),
            '/friction_modifier/request': lambda: Bool(data=False), '/imu': Imu}[topic]()


def test_every_input_takes_default_and_sensor_qos_and_late_joiners_get_latched_outputs(nodes, ros, probe, spin,
                                                                                      tmp_path):
    import rclpy
    ctx, node = ros
    site = tmp_path / 'site.yaml'
    site.write_text(SITE_ISOLATED)
    # -p reaches every node of the process: a key one node declares is no news; a misspelled one is, once.
    proc = nodes.start('run_all', '-p', 'release_s:=3', '-p', 'relese_s:=3', args=('--site', str(site)))
    names = ('/predictor', '/detector', '/lubricator_sim', '/curvature_estimator')
    assert spin(node, lambda: all(n in probe.status for n in names) or proc.poll() is not None, START_S)
    assert proc.poll() is None, nodes.log(proc)
    log = nodes.log(proc)
    assert log.count('unknown parameter') == 1, log
    assert ("unknown parameter 'relese_s' ignored by /predictor, /detector, /lubricator_sim, /curvature_estimator: "
            "did you mean 'release_s'?") in log

    # Every input subscription is best effort and volatile: it matches both kinds of publisher.
    for topic in INPUTS:
        subs = [i for i in node.get_subscriptions_info_by_topic(topic) if i.node_name != 'squeal_test']
        assert len(subs) == len(INPUTS[topic]), topic
        for info in subs:
            assert info.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT, (topic, info.node_name)
            assert info.qos_profile.durability == DurabilityPolicy.VOLATILE, (topic, info.node_name)

    def received(name, monitor):
        return int(probe.values(name).get(f'{monitor} received', '0'))

    # Messages of a default-QoS publisher, then of a best-effort publisher, reach every input callback.
    for kind, qos in (('default', DEFAULT_QOS), ('sensor', SENSOR_QOS)):
        pubs = {t: node.create_publisher(TYPES[t], t, qos) for t in INPUTS}
        assert spin(node, lambda: all(p.get_subscription_count() >= len(INPUTS[t]) for t, p in pubs.items()), 20.0)
        before = {(n, m): received(n, m) for t in INPUTS for n, m in INPUTS[t]}
        last = [0.0]

        def fed():
            if time.monotonic() - last[0] > 0.1:
                for t, p in pubs.items():
                    p.publish(sample(t))
                last[0] = time.monotonic()
            return all(received(n, m) > before[(n, m)] for t in INPUTS for n, m in INPUTS[t])
        assert spin(node, fed, 20.0), (kind, {k: (v, received(*k)) for k, v in before.items()})
        for p in pubs.values():
            node.destroy_publisher(p)

    # Latched outputs reach a late joiner at once (it asks for transient local; the outputs offer it).
    late_node = rclpy.create_node('late_joiner', context=ctx)
    got = {}
    for topic, msg_type in (('/out/predicted_tones', Float64MultiArray), ('/out/request', Bool),
                            ('/out/state', Bool)):
        late_node.create_subscription(msg_type, topic, lambda m, t=topic: got.setdefault(t, m), LATCHED)
    assert spin(late_node, lambda: len(got) == 3, 10.0), sorted(got)
    assert got['/out/request'].data is False and got['/out/state'].data is False
    # A late joiner that subscribes volatile (as our own inputs do) gets the tones and the state from their
    # republication (1 Hz each).
    vol = {}
    for topic, msg_type in (('/out/predicted_tones', Float64MultiArray), ('/out/state', Bool)):
        late_node.create_subscription(msg_type, topic, lambda m, t=topic: vol.setdefault(t, time.monotonic()),
                                      SENSOR_QOS)
    t0 = time.monotonic()
    assert spin(late_node, lambda: len(vol) == 2, 10.0), sorted(vol)
    assert max(vol.values()) - t0 < 2.5
    late_node.destroy_node()


def squeal(duration_s, seed):
    return (sy.tone(duration_s, FS, F0, LEVEL) + sy.rolling_noise(duration_s, FS, 70.0, seed)).astype(np.float32)


def test_lifecycle_qos_override_and_parameter_changes(nodes, ros, probe, spin, tmp_path):
    from rclpy.parameter_client import AsyncParameterClient
    ctx, node = ros
    params_file = tmp_path / 'p.yaml'
    params_file.write_text('/**/detector:\n  ros__parameters:\n    relase_s: 1.0\n'
                           'mic2_detector:\n  ros__parameters:\n    release_s: 1.0\n')
    det = nodes.start('detector_node', '-p', 'autostart:=false', '-p', 'policy:=any_tonal',
                      '-p', 'min_duration_s:=0.5', '-p', 'use_recurrence:=false', '-p', 'min_interval_s:=0', '-p', 'release_s:=3',
                      '-p', 'qos_overrides./mic/audio.subscription.reliability:=reliable',
                      '-p', 'qos_overrides./squeal/detections.publisher.durability:=transient_local', '-p', 'min_duratoin_s:=1.0',
                      '-p', 'use_apply_service:=false', '--params-file', str(params_file))
    lub = nodes.start('lubricator_sim_node', '-r', 'friction_modifier/request:=unused/request')   # on its own
    req = probe.record(Bool, '/friction_modifier/request', LATCHED)
    detections = probe.record(Float64MultiArray, '/squeal/detections', EVENTS)
    assert spin(node, lambda: '/detector' in probe.status and '/lubricator_sim' in probe.status, START_S), \
        (nodes.log(det), nodes.log(lub))

    # The overrides changed the QoS of exactly those endpoints.
    audio = [i for i in node.get_subscriptions_info_by_topic('/mic/audio') if i.node_name == 'detector']
    assert audio[0].qos_profile.reliability == ReliabilityPolicy.RELIABLE
    speed = [i for i in node.get_subscriptions_info_by_topic('/train/speed') if i.node_name == 'detector']
    assert speed[0].qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
    pub = [i for i in node.get_publishers_info_by_topic('/squeal/detections') if i.node_name == 'detector']
    assert pub[0].qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL   # depth is not in the graph
    # The misspelled key is reported with the declared name it resembles; the node says when it is ready.
    log = nodes.log(det)
    assert "unknown parameter 'min_duratoin_s' ignored: did you mean 'min_duration_s'?" in log   # -p
    assert "unknown parameter 'relase_s' ignored: did you mean 'release_s'?" in log   # params-file key
    assert "section 'mic2_detector' applies to no node here (/detector)" in log
    assert '/detector ready (unconfigured)' in log

    get_state = {n: node.create_client(GetState, f'/{n}/get_state') for n in ('detector', 'lubricator_sim')}
    change = {n: node.create_client(ChangeState, f'/{n}/change_state') for n in ('detector', 'lubricator_sim')}

    def state(n):
        return call(node, spin, get_state[n], GetState.Request()).current_state.id

    def transition(n, tid):
        assert call(node, spin, change[n], ChangeState.Request(transition=Transition(id=tid))).success, (n, tid)

    assert state('detector') == State.PRIMARY_STATE_UNCONFIGURED
    assert state('lubricator_sim') == State.PRIMARY_STATE_ACTIVE   # autostart: plain use unchanged
    transition('detector', Transition.TRANSITION_CONFIGURE)
    assert state('detector') == State.PRIMARY_STATE_INACTIVE
    assert spin(node, lambda: probe.values('/detector').get('lifecycle state') == 'inactive', 5.0)

    # Inactive: the squeal is analysed (detections) but never requested.
    mic = node.create_publisher(Float32MultiArray, '/mic/audio', DEFAULT_QOS)
    x = squeal(30.0, 3)
    k = [0]
    next_t = [time.monotonic()]

    def stream(until):
        def step():
            if time.monotonic() >= next_t[0]:
                i = (k[0] * BLOCK) % (len(x) - BLOCK)
                mic.publish(block_msg(x[i:i + BLOCK]))
                k[0] += 1
                next_t[0] += BLOCK / FS
            return until()
        return step

    has_rows = lambda: any(decode_table(m)[1].shape[0] > 0 for _, m in detections)
    assert spin(node, stream(lambda: has_rows() and k[0] * BLOCK / FS > 2.0), 20.0, step_s=0.005)
    assert all(m.data is False for _, m in req)
    assert probe.values('/detector')['requests'] == '0'

    # Active: the squeal that goes on is requested; deactivation withdraws the standing request.
    transition('detector', Transition.TRANSITION_ACTIVATE)
    assert spin(node, stream(lambda: req[-1][1].data is True), 10.0, step_s=0.005), str(probe.values('/detector'))
    t_req = req[-1][0]
    transition('detector', Transition.TRANSITION_DEACTIVATE)
    assert spin(node, stream(lambda: req[-1][1].data is False), 5.0, step_s=0.005)
    assert state('detector') == State.PRIMARY_STATE_INACTIVE
    n_req = len(req)
    t_off = time.monotonic()
    # squeal goes on: no request (the False state is republished every second; never a True)
    assert not spin(node, stream(lambda: any(m.data for _, m in req[n_req:])), 2.0, step_s=0.005)
    assert any(t > t_off and decode_table(m)[1].shape[0] > 0 for t, m in detections)   # still analysed
    assert req[-1][0] > t_req

    # An inactive lubricator refuses applications and says why; active again, it applies.
    apply = node.create_client(Trigger, '/friction_modifier/apply')
    transition('lubricator_sim', Transition.TRANSITION_DEACTIVATE)
    res = call(node, spin, apply, Trigger.Request())
    assert res.success is False and 'inactive' in res.message
    transition('lubricator_sim', Transition.TRANSITION_ACTIVATE)
    res = call(node, spin, apply, Trigger.Request())
    assert res.success is True and res.message.startswith('applied for 30 s')

    # Parameters: an integer for a double stays a double; a new hardware_id reaches /diagnostics.
    params = AsyncParameterClient(node, 'detector')
    assert spin(node, lambda: params.services_are_ready(), 10.0)

    def doubles(*names):
        future = params.get_parameters(list(names))
        assert spin(node, future.done, 10.0)
        values = future.result().values
        assert all(v.type == ParameterType.PARAMETER_DOUBLE for v in values), values
        return [v.double_value for v in values]
    assert doubles('release_s', 'min_interval_s') == [3.0, 0.0]    # integers given at start-up (-p release_s:=3)
    future = params.set_parameters([Parameter('release_s', Parameter.Type.INTEGER, 7),
                                    Parameter('hardware_id', Parameter.Type.STRING, 'rack-7')])
    assert spin(node, future.done, 10.0)
    assert all(r.successful for r in future.result().results), future.result()
    assert doubles('release_s') == [7.0]
    probe.status.pop('/detector', None)
    assert spin(node, lambda: '/detector' in probe.status and probe.status['/detector'].hardware_id == 'rack-7', 5.0)


def test_two_microphone_site_in_a_namespace(nodes, ros, probe, spin):
    ctx, node = ros
    proc = nodes.start('run_all', '-r', '__ns:=/site1', args=('--site', 'config/nodes/two_mic_site.yaml'))
    names = ('/site1/predictor', '/site1/mic1_detector', '/site1/mic2_detector', '/site1/lubricator_sim')
    assert spin(node, lambda: all(n in probe.status for n in names) or proc.poll() is not None, START_S)
    assert proc.poll() is None, nodes.log(proc)
    assert probe.status['/site1/mic1_detector'].hardware_id == 'mic1'
    assert probe.status['/site1/mic2_detector'].hardware_id == 'mic2'

    # Every topic of the chain is in the namespace (the only exception: the one /diagnostics of ROS).
    ours = {t for t, _ in node.get_topic_names_and_types()
            if any(i.node_namespace == '/site1' for i in node.get_publishers_info_by_topic(t)
                   + node.get_subscriptions_info_by_topic(t))}
    assert ours - {'/diagnostics', '/rosout', '/parameter_events'}
    assert all(t.startswith('/site1/') for t in ours - {'/diagnostics', '/rosout', '/parameter_events'}), ours
    for mic, det in (('mic1', 'mic1_detector'), ('mic2', 'mic2_detector')):
        subs = node.get_subscriptions_info_by_topic(f'/site1/{mic}/audio')
        assert [(i.node_namespace, i.node_name) for i in subs] == [('/site1', det)]

    # The fixed-site predictor (radius 150 m from the site file) predicts from the speed alone; a squeal at the
    # predicted tone on microphone 2 becomes mic 2's request and an application by the one lubricator.
    tones = probe.record(Float64MultiArray, '/site1/squeal/predicted_tones', LATCHED)
    req2 = probe.record(Bool, '/site1/mic2/friction_modifier/request', LATCHED)
    req1 = probe.record(Bool, '/site1/mic1/friction_modifier/request', LATCHED)
    state = probe.record(Bool, '/site1/friction_modifier/state', LATCHED)
    speed = node.create_publisher(Float64, '/site1/train/speed', SENSOR_QOS)
    mic2 = node.create_publisher(Float32MultiArray, '/site1/mic2/audio', SENSOR_QOS)
    last = [0.0]
    x = None
    k = [0]
    next_t = [0.0]

    def feed(until):
        def step():
            now = time.monotonic()
            if now - last[0] > 0.1:
                speed.publish(Float64(data=8.333))
                last[0] = now
            if x is not None and now >= next_t[0]:
                i = (k[0] * BLOCK) % (len(x) - BLOCK)
                mic2.publish(block_msg(x[i:i + BLOCK]))
                k[0] += 1
                next_t[0] = max(next_t[0] + BLOCK / FS, now - 0.5)
            return until()
        return step

    rows = lambda: decode_table(tones[-1][1])[1] if tones else np.zeros((0, len(PREDICTED_COLUMNS)))
    assert spin(node, feed(lambda: rows().shape[0] > 0), 30.0)
    c = {n: i for i, n in enumerate(PREDICTED_COLUMNS)}
    table = rows()
    fund = table[np.isnan(table[:, c['harmonic_of_hz']])]
    # The dominant tone (rank 1): only a likely tone reaches the decision's confidence.
    tone = fund[fund[:, c['rank']] == 1.0][0]
    f0, spl = tone[c['frequency_hz']], tone[c['spl_db']]
    assert tone[c['dominant']] == 1.0 and 400.0 < f0 < 10000.0
    # A squealing wheel passing the wayside microphone at 7.5 m with the Doppler glide of 30 km/h, heard from
    # 30 m before to 30 m after the closest approach (a steady tone at f0 would be no passing wheel).
    t = np.arange(int(20.0 * FS)) / FS
    heard = np.abs(t - 6.0) <= 30.0 / 8.333
    x = (sy.doppler_passby(20.0, FS, f0, spl, 8.333, 7.5, 6.0) * heard
         + sy.rolling_noise(20.0, FS, spl - 15.0, 5)).astype(np.float32)
    next_t[0] = time.monotonic()
    assert spin(node, feed(lambda: any(m.data for _, m in req2)), 20.0, step_s=0.005), \
        probe.values('/site1/mic2_detector')
    assert spin(node, feed(lambda: any(m.data for _, m in state)), 10.0, step_s=0.005), \
        probe.values('/site1/lubricator_sim')
    assert all(m.data is False for _, m in req1)   # microphone 1 heard nothing
