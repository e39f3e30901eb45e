"""Curvature estimator and lubricator simulator nodes over real DDS."""
import math
import time

from sensor_msgs.msg import Imu
from std_msgs.msg import Bool, Float64
from std_srvs.srv import Trigger

from squeal_ros.nodes.qos import EVENTS, LATCHED

START_S = 90.0


def test_curvature_estimator_radius_tangent_faults_and_stale(nodes, ros, probe, spin):
    ctx, node = ros
    nodes.start('curvature_estimator_node', '-p', 'time_constant_s:=0.2', '-p', 'input_timeout_s:=0.5')
    radius = probe.record(Float64, '/track/curve_radius', EVENTS)
    imu = probe.publisher(Imu, '/imu')
    speed = probe.publisher(Float64, '/train/speed')
    assert spin(node, lambda: '/curvature_estimator' in probe.status, START_S), nodes.log(nodes.procs[0][0])
    yaw = [0.05]
    last = [0.0]

    def feed(until, timeout_s, with_speed=True):
        def step():
            if time.monotonic() - last[0] >= 0.01:   # 100 Hz IMU
                m = Imu()
                m.angular_velocity.z = yaw[0]
                imu.publish(m)
                if with_speed:
                    speed.publish(Float64(data=10.0))
                last[0] = time.monotonic()
            return until()
        return spin(node, step, timeout_s, step_s=0.002)

    # V = 10 m/s, yaw rate 0.05 rad/s: R = V / omega = 200 m once the 0.2 s filter has settled.
    assert feed(lambda: radius and abs(radius[-1][1].data - 200.0) < 2.0, 20.0)
    # Left and right curves give the same radius.
    yaw[0] = -0.05
    t0 = time.monotonic()
    assert feed(lambda: time.monotonic() - t0 > 3.0 and abs(radius[-1][1].data - 200.0) < 2.0, 10.0)
    # Straight track: +inf.
    yaw[0] = 0.0
    assert feed(lambda: math.isinf(radius[-1][1].data), 10.0)
    # Faulty gyro (NaN, absurd): rejected and diagnosed, the node keeps publishing.
    for bad in (math.nan, 5.0):
        yaw[0] = bad
        t0 = time.monotonic()
        feed(lambda: time.monotonic() - t0 > 0.3, 2.0)
    yaw[0] = 0.0
    assert feed(lambda: int(probe.values('/curvature_estimator').get('imu rejected', 0)) >= 20, 5.0)
    assert 'yaw_rate_rad_s' in probe.values('/curvature_estimator')['imu last error']
    n = len(radius)
    assert feed(lambda: len(radius) > n + 5, 5.0)
    # No speed: the radius is not published any more, status STALE.
    n = len(radius)
    assert feed(lambda: probe.level('/curvature_estimator') == 3, 10.0, with_speed=False)
    n = len(radius)
    t0 = time.monotonic()
    feed(lambda: time.monotonic() - t0 > 1.0, 2.0, with_speed=False)
    assert len(radius) == n


def test_lubricator_topic_service_and_lockout(nodes, ros, probe, spin):
    ctx, node = ros
    nodes.start('lubricator_sim_node', '-p', 'apply_duration_s:=1.0', '-p', 'lockout_s:=1.0')
    state = probe.record(Bool, '/friction_modifier/state', LATCHED)
    request = probe.publisher(Bool, '/friction_modifier/request', LATCHED)
    client = node.create_client(Trigger, '/friction_modifier/apply')
    assert spin(node, lambda: state and client.service_is_ready(), START_S), nodes.log(nodes.procs[0][0])
    assert state[-1][1].data is False
    request.publish(Bool(data=True))
    assert spin(node, lambda: state[-1][1].data is True, 10.0)
    t_on = state[-1][0]
    # The same application answers a service call meanwhile (busy but on).
    fut = client.call_async(Trigger.Request())
    assert spin(node, fut.done, 10.0)
    assert fut.result().success and fut.result().message.startswith('busy')
    assert spin(node, lambda: state[-1][1].data is False, 10.0)
    assert 0.8 < state[-1][0] - t_on < 1.6   # applied for 1 s
    # Within the 1 s lockout the service refuses with the reason; after it, it applies.
    fut = client.call_async(Trigger.Request())
    assert spin(node, fut.done, 10.0)
    assert not fut.result().success and fut.result().message.startswith('lockout')
    time.sleep(1.0)
    fut = client.call_async(Trigger.Request())
    assert spin(node, fut.done, 10.0) and fut.result().success
    assert spin(node, lambda: state[-1][1].data is True, 10.0)


def test_bad_start_up_parameter_exits_2_and_sigterm_is_clean(nodes):
    import signal
    # The open bound and a value outside the descriptor range alike, in the package's one form.
    for value, text in (('0.0', 'apply_duration_s = 0.0 is invalid: allowed (0, 3600] s'),
                        ('-1.0', 'apply_duration_s = -1.0 is invalid: allowed (0, 3600] s')):
        proc = nodes.start('lubricator_sim_node', '-p', f'apply_duration_s:={value}')
        assert proc.wait(START_S) == 2
        assert text in nodes.log(proc)
    proc = nodes.start('lubricator_sim_node')
    time.sleep(1.0)
    deadline = time.monotonic() + START_S
    while 'lubricator_sim' not in ' '.join(_node_names(nodes.domain_id)) and time.monotonic() < deadline:
        time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(20.0) == 0
    assert 'Traceback' not in nodes.log(proc)


def _node_names(domain_id):
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    try:
        n = rclpy.create_node('name_probe', context=ctx)
        time.sleep(1.0)
        names = n.get_node_names()
        n.destroy_node()
        return names
    finally:
        rclpy.try_shutdown(context=ctx)
