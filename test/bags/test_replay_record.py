"""squeal-replay and squeal-record over real DDS between processes.

Each test runs the tools as subprocesses on its own ROS_DOMAIN_ID (150+) and
talks to them from an rclpy context of the test process on the same domain.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from geometry_msgs.msg import PoseStamped  # noqa: E402
from nav_msgs.msg import Goals  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.duration import Duration  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402
from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from std_msgs.msg import Bool, Float32MultiArray, Float64  # noqa: E402

from squeal_ros.bags import BagReader, BagWriter, make_qos, read_bag, topic_qos  # noqa: E402
from squeal_ros.bags import messages as M  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
T0 = 1_765_000_000_000_000_000
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Start when the test's subscriber is matched and, at the end, wait until it
# acknowledged everything: a subscriber that learns of the player a little
# late gets the first messages repaired (reliable QoS) instead of lost.
FULL_DELIVERY = ['--delay', 0, '--wait-for-subscribers', '--wait-for-all-acked']


class Probe:
    """An rclpy context on one domain with a node spun in a thread; stores what it hears."""

    def __init__(self, domain: int) -> None:
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('probe', context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.heard: dict[str, list[tuple[int, object]]] = defaultdict(list)
        self.sent_at: dict[str, list[int]] = defaultdict(list)  # DDS source timestamps, ns
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.02)

    def listen(self, topic: str, cls: type, qos: QoSProfile | int = 100, raw: bool = True) -> None:
        def on_msg(msg, info, topic=topic):
            self.heard[topic].append((time.monotonic_ns(), msg))
            self.sent_at[topic].append(info['source_timestamp'])
        self.node.create_subscription(cls, topic, on_msg, qos, raw=raw)

    def wait(self, cond, timeout: float = 20.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if cond():
                return True
            time.sleep(0.02)
        return cond()

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


@pytest.fixture
def probe(request):
    made = []

    def make(domain: int) -> Probe:
        made.append(Probe(domain))
        return made[-1]
    yield make
    for p in made:
        p.close()


def start(module: str, args: list[str], domain: int) -> subprocess.Popen:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    return subprocess.Popen([sys.executable, '-m', module, *map(str, args)], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(proc: subprocess.Popen, timeout: float = 30.0) -> tuple[int, str]:
    _, err = proc.communicate(timeout=timeout)
    return proc.returncode, err


def value_bag(path: Path, stamps_ns: list[int], topic: str = '/x') -> None:
    """std_msgs/Float64 messages whose value is their index."""
    with BagWriter(path) as w:
        for i, t in enumerate(stamps_ns):
            w.write_message(topic, t, M.float64(float(i)))


def index_of(raw: bytes) -> int:
    return int(np.frombuffer(raw[4:12], dtype='<f8')[0])


def timing_errors(recv_ns: np.ndarray, bag_ns: np.ndarray, rate: float) -> np.ndarray:
    """Receive time minus scheduled time, ms, with the constant latency removed."""
    offset = recv_ns - (bag_ns - bag_ns[0]) / rate
    return (offset - np.median(offset)) / 1e6


def timing_problems(sent_ns: np.ndarray, bag_ns: np.ndarray, rate: float) -> list[str]:
    """How the player's publication times miss the recorded timing at ``rate`` (empty: on time).

    ``sent_ns`` are the DDS source timestamps (the player's write times), so
    that delays of the receiving test process do not count. Checked: the mean
    of each class of recorded interval (10, 20, 30, 70 ms, about 10 samples
    each) within 4 ms of its value divided by the rate; the overall speed
    within 2 %; the median error under 5 ms (idle machine: errors about
    0.2 ms, p99 3 ms, see bench/bench_replay.py). A player that ignored the
    recorded intervals or the rate, or drifted, fails.
    """
    out = []
    gaps_bag, gaps_sent = np.diff(bag_ns) / 1e6 / rate, np.diff(sent_ns) / 1e6
    classes = np.round(gaps_bag, 3)
    for gap in np.unique(classes):
        got = gaps_sent[classes == gap]
        if abs(got.mean() - gap) >= 4.0:
            out.append(f'{gap:g} ms intervals played as {np.round(got, 1)} ms')
    slope = np.polyfit((bag_ns - bag_ns[0]) / 1e9, (sent_ns - sent_ns[0]) / 1e9, 1)[0]
    if abs(slope * rate - 1.0) >= 0.02:
        out.append(f'speed {1 / slope:.3f} instead of {rate:g}')
    err_ms = timing_errors(sent_ns, bag_ns, rate)
    if np.median(np.abs(err_ms)) >= 5.0:
        out.append(f'median error {np.median(np.abs(err_ms)):.1f} ms')
    return out


def replay_on_time(p: Probe, args: list, domain: int, bag_ns: list[int], rate: float,
                   attempts: int = 3) -> str:
    """Replay until the timing is right, at most ``attempts`` times; returns stderr.

    The 2-core machine is shared with other test runs, whose load can stall
    the player for tens of ms; a correct player is on time in at least one
    of three runs, a wrong one in none. Fails with the problems of the last run.
    """
    problems: list[str] = []
    for _ in range(attempts):
        p.heard.clear()
        p.sent_at.clear()
        rc, err = finish(start('squeal_ros.cli.replay', args, domain))
        assert rc == 0, err
        assert p.wait(lambda: len(p.heard['/x']) >= len(bag_ns), 5.0)
        assert [index_of(m) for _, m in p.heard['/x']] == [STAMP_INDEX[t] for t in bag_ns]
        problems = timing_problems(np.array(p.sent_at['/x'], dtype=float), np.array(bag_ns, dtype=float), rate)
        if not problems:
            return err
    raise AssertionError('; '.join(problems))


def canonical(typestore, msgtype: str, raw: bytes) -> bytes:
    """CDR re-serialised by rosbags, so that undefined padding bytes compare equal.

    rclpy/Fast DDS leave CDR padding bytes undefined (seen: a transient-local
    Bool delivered with a different trailing padding byte), so payloads are
    compared by content, through rosbags' deserialiser and serialiser.
    """
    return bytes(typestore.serialize_cdr(typestore.deserialize_cdr(raw, msgtype), msgtype))


# Irregular intervals 10, 30, 70 and 20 ms, 41 messages over 1.3 s.
STAMPS = [int(t) for t in T0 + np.cumsum([0] + [10, 30, 70, 20] * 10) * 1_000_000]
STAMP_INDEX = {t: i for i, t in enumerate(STAMPS)}


def test_replay_timing_1x_and_clock(tmp_path, probe):
    value_bag(tmp_path / 'bag', STAMPS)
    p = probe(151)
    p.listen('/x', Float64)
    p.listen('/clock', Clock, raw=False)
    replay_on_time(p, [tmp_path / 'bag', '--clock', 100, *FULL_DELIVERY], 151, STAMPS, 1.0)
    # /clock: bag time, advancing at the rate, equal to the message times when they are published.
    ticks = [m.clock.sec * 10**9 + m.clock.nanosec for _, m in p.heard['/clock']]
    wall = np.array(p.sent_at['/clock'], dtype=float)
    bag = np.array(ticks, dtype=float)
    assert np.all(np.diff(bag) >= 0) and bag[0] >= STAMPS[0] and bag[-1] <= STAMPS[-1]
    assert 0.8 * 130 <= len(ticks) <= 1.2 * 130 + 2  # 1.3 s at 100 Hz
    slope = np.polyfit((wall - wall[0]) / 1e9, (bag - bag[0]) / 1e9, 1)[0]
    assert abs(slope - 1.0) < 0.02
    at_msgs = np.interp(np.array(p.sent_at['/x'], dtype=float), wall, bag)
    assert np.median(np.abs(at_msgs - np.array(STAMPS, dtype=float))) / 1e6 < 6.0


def test_replay_2x_with_start_and_duration(tmp_path, probe):
    value_bag(tmp_path / 'bag', STAMPS)
    p = probe(152)
    p.listen('/x', Float64)
    # [0.2 s, 0.8 s) of bag time after the first message.
    expected = [t for t in STAMPS if T0 + 2 * 10**8 <= t < T0 + 8 * 10**8]
    assert len(expected) == 19
    replay_on_time(p, [tmp_path / 'bag', '--rate', 2, '--start', 0.2, '--duration', 0.6, *FULL_DELIVERY], 152,
                   expected, 2.0)


def test_unknown_types_replayed_raw(tmp_path, probe):
    goals = Goals()
    goals.header.frame_id = 'map'
    for k in range(2):
        pose = PoseStamped()
        pose.pose.position.x = 1.5 + k
        goals.goals.append(pose)
    goals_cdr = serialize_message(goals)
    widget_cdr = b'\x00\x01\x00\x00' + bytes(range(16))
    # Written like a bag of ROS 2 with types the Jazzy typestore lacks and no stored definition.
    with Writer(tmp_path / 'bag', version=9, storage_plugin=StoragePlugin.MCAP) as w:
        g = w.add_connection('/goals', 'nav_msgs/msg/Goals', msgdef='', rihs01='RIHS01_' + '1' * 64,
                             offered_qos_profiles=[make_qos()])
        wd = w.add_connection('/widget', 'acme_msgs/msg/Widget', msgdef='', rihs01='RIHS01_' + '2' * 64)
        for i in range(3):
            w.write(g, T0 + i * 10**8, goals_cdr)
            w.write(wd, T0 + i * 10**8 + 1, widget_cdr)
    with BagReader(tmp_path / 'bag') as bag:
        assert not bag.topics['/goals'].known and not bag.topics['/widget'].known
    p = probe(153)
    p.listen('/goals', Goals)
    proc = start('squeal_ros.cli.replay', [tmp_path / 'bag', *FULL_DELIVERY], 153)
    rc, err = finish(proc)
    assert rc == 0, err
    assert p.wait(lambda: len(p.heard['/goals']) == 3, 5.0)
    assert all(m == goals_cdr for _, m in p.heard['/goals'])
    assert 'skipping /widget' in err and 'acme_msgs/msg/Widget' in err


def test_transient_local_reaches_late_joiner(tmp_path, probe):
    with BagWriter(tmp_path / 'bag') as w:
        w.add_topic('/latched', 'std_msgs/msg/Bool', qos=[make_qos(transient_local=True, depth=1)])
        w.write_message('/latched', T0, M.boolean(True))
        w.write_message('/vol', T0, M.boolean(True))
        # 10 s of ticks and 3 s of delay: on a loaded host DDS discovery took more than the 1 s
        # delay and the 2.5 s of ticks this test had (no tick heard); /latched must still be joined
        # while the bag plays.
        for i in range(100):
            w.write_message('/tick', T0 + i * 10**8, M.float64(float(i)))
    p = probe(154)
    p.listen('/tick', Float64)
    proc = start('squeal_ros.cli.replay', [tmp_path / 'bag', '--delay', 3.0], 154)
    try:
        assert p.wait(lambda: len(p.heard['/tick']) >= 3)
        p.listen('/latched', Bool, LATCHED)
        p.listen('/vol', Bool, 10)
        assert p.wait(lambda: len(p.heard['/latched']) == 1, 15.0)
        assert p.heard['/vol'] == []  # a volatile topic published before joining is not delivered
        assert proc.poll() is None  # the late joiner was served while playing
        proc.send_signal(signal.SIGTERM)
        t_term = time.monotonic()
    finally:
        rc, err = finish(proc)
    # SIGTERM stops playback at once (the bag had more than a second left) and cleanly.
    assert rc == 0 and 'interrupted' in err, err
    assert time.monotonic() - t_term < 5.0 and len(p.heard['/tick']) < 100


def test_record_replay_record_round_trip(tmp_path, probe):
    src = probe(155)
    pubs = {'/mic/audio': src.node.create_publisher(Float32MultiArray, '/mic/audio', 100),
            '/imu': src.node.create_publisher(Imu, '/imu', 100),
            '/goals': src.node.create_publisher(Goals, '/goals', 10),
            '/latched': src.node.create_publisher(Bool, '/latched', LATCHED)}
    # Published as CDR bytes: rclpy's serialiser leaves CDR padding bytes
    # undefined, so only bytes sent as such can be compared byte for byte.
    pubs['/latched'].publish(serialize_message(Bool(data=True)))  # before the recorder exists
    rec_a = start('squeal_ros.cli.record', ['-o', tmp_path / 'a', *pubs, '--storage', 'sqlite3'], 155)
    assert src.wait(lambda: all(p.get_subscription_count() for p in pubs.values()))
    time.sleep(0.3)
    sent = defaultdict(list)
    rng = np.random.default_rng(1)
    for k in range(30):
        msgs = {'/mic/audio': Float32MultiArray(data=rng.normal(size=256).astype(np.float32).tolist())}
        if k % 3 == 0:
            imu = Imu()
            imu.angular_velocity.z = 0.01 * k
            msgs['/imu'] = imu
        if k % 10 == 0:
            g = Goals()
            g.header.frame_id = f'goal{k}'
            msgs['/goals'] = g
        for topic, msg in msgs.items():
            sent[topic].append(serialize_message(msg))
            pubs[topic].publish(sent[topic][-1])
        time.sleep(0.02)
    sent['/latched'] = [serialize_message(Bool(data=True))]
    # Everything delivered (a late-matched reader gets repairs) before stopping the recorder.
    assert all(p.wait_for_all_acked(Duration(seconds=10)) for p in pubs.values())
    time.sleep(0.2)
    rec_a.send_signal(signal.SIGINT)
    rc, err = finish(rec_a)
    assert rc == 0, err
    with BagReader(tmp_path / 'a') as bag_a:
        topics_a, msgs_a = bag_a.topics, list(bag_a.messages())
        assert bag_a.problems == []
        types = {t: i.msgtype for t, i in topics_a.items()}
        store = bag_a.typestore  # holds nav_msgs/msg/Goals from the definition stored by the recorder
        want = {t: [canonical(store, types[t], raw) for raw in raws] for t, raws in sent.items()}

    def payloads(msgs):
        out = defaultdict(list)
        for m in msgs:
            out[m.topic].append(canonical(store, m.msgtype, m.rawdata))
        return out
    assert payloads(msgs_a) == want
    assert topic_qos(topics_a['/latched'].offered_qos).transient_local
    assert topics_a['/goals'].known  # definition taken from the installed .msg files
    assert [m.message.header.frame_id for m in msgs_a if m.topic == '/goals'] == ['goal0', 'goal10', 'goal20']
    assert topics_a['/goals'].type_hash == 'RIHS01_02305a51633b5c04d8979b878a7577cafd422f8a07465c878b17a920af3759e9'

    rec_b = start('squeal_ros.cli.record', ['-o', tmp_path / 'b', *pubs], 156)
    play = start('squeal_ros.cli.replay', [tmp_path / 'a', *FULL_DELIVERY], 156)
    rc, err = finish(play)
    assert rc == 0, err
    time.sleep(0.5)
    rec_b.send_signal(signal.SIGTERM)
    rc, err = finish(rec_b)
    assert rc == 0, err
    topics_b, msgs_b, problems = read_bag(tmp_path / 'b')
    assert problems == [] and payloads(msgs_b) == want
    assert topic_qos(topics_b['/latched'].offered_qos).transient_local
    stamps = {bag: np.array([m.timestamp_ns for m in msgs if m.topic == '/mic/audio'], dtype=float)
              for bag, msgs in (('a', msgs_a), ('b', msgs_b))}
    # Receive times of the two recordings: same timing within the scheduling
    # noise of two processes on a shared machine.
    assert np.median(np.abs(timing_errors(stamps['b'], stamps['a'], 1.0))) < 10.0


def test_record_duration_and_missing_topic(tmp_path):
    t = time.monotonic()
    rc, err = finish(start('squeal_ros.cli.record', ['-o', tmp_path / 'c', '/nobody', '--duration', 1.0], 157))
    assert rc == 0 and time.monotonic() - t < 15.0
    assert '/nobody never appeared' in err
    assert read_bag(tmp_path / 'c') == ({}, [], [])
    rc, err = finish(start('squeal_ros.cli.record', ['-o', tmp_path / 'c', '/x'], 157))
    assert rc == 2 and 'output' in err  # never overwrites a bag


def test_replay_bad_input(tmp_path):
    value_bag(tmp_path / 'bag', STAMPS[:5])
    rc, err = finish(start('squeal_ros.cli.replay', [tmp_path / 'bag', '--topics', '/x', '/nope'], 158))
    assert rc == 2 and '/nope' in err and 'topics of' in err and '/x' in err
    rc, err = finish(start('squeal_ros.cli.replay', [tmp_path / 'none'], 158))
    assert rc == 2 and 'no such file' in err
    rc, err = finish(start('squeal_ros.cli.replay', [tmp_path / 'bag', '--rate', 0], 158))
    assert rc == 2 and 'rate' in err


def test_replay_truncated_bag_plays_what_was_read(tmp_path, probe):
    stamps = [T0 + i * 10**7 for i in range(200)]
    value_bag(tmp_path / 'bag', stamps)
    mcap = next((tmp_path / 'bag').glob('*.mcap'))
    blob = mcap.read_bytes()
    mcap.write_bytes(blob[:len(blob) // 2])
    n_readable = len(read_bag(tmp_path / 'bag')[1])
    assert 50 < n_readable < 200
    p = probe(159)
    p.listen('/x', Float64)
    rc, err = finish(start('squeal_ros.cli.replay', [tmp_path / 'bag', '--rate', 4, *FULL_DELIVERY], 159))
    assert rc == 1 and str(mcap) in err and 'truncated' in err
    assert p.wait(lambda: len(p.heard['/x']) == n_readable, 5.0)
    assert [index_of(m) for _, m in p.heard['/x']] == list(range(n_readable))


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_killed_recorder_keeps_checkpointed_messages(tmp_path, probe, storage):
    src = probe(161 if storage == 'mcap' else 162)
    pub = src.node.create_publisher(Float64, '/v', 100)
    rec = start('squeal_ros.cli.record', ['-o', tmp_path / 'k', '/v', '--storage', storage, '--checkpoint', 0.2],
                161 if storage == 'mcap' else 162)
    assert src.wait(lambda: pub.get_subscription_count() > 0)
    time.sleep(0.3)
    for i in range(20):
        pub.publish(Float64(data=float(i)))
        time.sleep(0.01)
    assert pub.wait_for_all_acked(Duration(seconds=10))
    # Several checkpoints after the last message (0.2 s apart; a loaded host may delay them: the
    # bag is read until it holds them all, at most 10 s, before the kill).
    time.sleep(1.0)
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        try:
            with BagReader(tmp_path / 'k') as bag:
                if len(list(bag.messages())) >= 20:
                    break
        except Exception:   # noqa: BLE001  (a bag read while it is written: the assertions below judge it)
            pass
        time.sleep(0.2)
    rec.kill()  # SIGKILL: no handler, no close
    finish(rec)
    with BagReader(tmp_path / 'k') as bag:
        values = [m.message.data for m in bag.messages()]
        assert any('metadata.yaml is missing' in p for p in bag.problems)
    assert values == [float(i) for i in range(20)]


def test_replay_loop_repeats_until_interrupted(tmp_path, probe):
    value_bag(tmp_path / 'bag', [T0, T0 + 50_000_000, T0 + 100_000_000])
    p = probe(163)
    p.listen('/x', Float64)
    proc = start('squeal_ros.cli.replay', [tmp_path / 'bag', '--loop', '--delay', 0, '--wait-for-subscribers'],
                 163)
    try:
        assert p.wait(lambda: len(p.heard['/x']) >= 10)
    finally:
        proc.send_signal(signal.SIGINT)
        rc, err = finish(proc)
    assert rc == 0 and 'interrupted' in err, err
    got = [index_of(m) for _, m in p.heard['/x']]
    assert got == [0, 1, 2] * (len(got) // 3) + [0, 1, 2][:len(got) % 3]
    # Each pass lasts the 100 ms of the bag (the loop restarts right after the last message).
    t = np.array([t for t, _ in p.heard['/x']], dtype=float)
    starts = t[[i for i, k in enumerate(got) if k == 0]]
    assert 80 < np.median(np.diff(starts)) / 1e6 < 130
