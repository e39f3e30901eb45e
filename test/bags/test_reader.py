"""BagReader on bags in the layout ROS 2 Jazzy writes, and on damaged bags.

The Jazzy-layout bags are built without squeal_ros' writer: the MCAP one with
rosbags' own writer plus a metadata.yaml written as rosbag2 Jazzy's yaml-cpp
encoder lays it out (version 9), the sqlite3 one by hand with the stdlib
sqlite3 module and the DDL of rosbag2's sqlite3 storage plugin (schema 4).
"""
from __future__ import annotations

import sqlite3
from pathlib import Path

import numpy as np
import pytest
from rosbags.interfaces import QosDurability, QosReliability
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from squeal_ros.bags import BagError, BagReader, TopicQos, make_qos, play_window, read_bag, topic_qos
from squeal_ros.bags.reader import register_definition
from squeal_ros.validation import ParameterError

TS = get_typestore(Stores.ROS2_JAZZY)
T0 = 1_700_000_000_000_000_000  # ns since epoch
QOS_LATCHED = """- history: keep_last
  depth: 1
  reliability: reliable
  durability: transient_local
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: automatic
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false"""
QOS_BEST_EFFORT = QOS_LATCHED.replace('depth: 1', 'depth: 5').replace('reliable', 'best_effort').replace(
    'transient_local', 'volatile')

# rosbag2 Jazzy, rosbag2_storage_default_plugins/src/.../sqlite_storage.cpp (schema version 4).
JAZZY_SQLITE_DDL = """
CREATE TABLE schema(schema_version INTEGER PRIMARY KEY,ros_distro TEXT NOT NULL);
CREATE TABLE metadata(id INTEGER PRIMARY KEY,metadata_version INTEGER NOT NULL,metadata TEXT NOT NULL);
CREATE TABLE topics(id INTEGER PRIMARY KEY,name TEXT NOT NULL,type TEXT NOT NULL,
  serialization_format TEXT NOT NULL,offered_qos_profiles TEXT NOT NULL,type_description_hash TEXT NOT NULL);
CREATE TABLE message_definitions(id INTEGER PRIMARY KEY,topic_type TEXT NOT NULL,encoding TEXT NOT NULL,
  encoded_message_definition TEXT NOT NULL,type_description_hash TEXT NOT NULL);
CREATE TABLE messages(id INTEGER PRIMARY KEY,topic_id INTEGER NOT NULL,timestamp INTEGER NOT NULL,
  data BLOB NOT NULL);
CREATE INDEX timestamp_idx ON messages (timestamp ASC);
INSERT INTO schema(schema_version, ros_distro) VALUES (4, 'jazzy');
"""


def indent(text: str, n: int) -> str:
    return '\n'.join(' ' * n + line for line in text.splitlines())


def jazzy_metadata(storage: str, file: str, topics: list[tuple[str, str, str, str, int]], stamps: list[int],
                   qos_as_string: bool) -> str:
    """metadata.yaml in the key order and style of rosbag2 Jazzy (yaml-cpp)."""
    lines = ['rosbag2_bagfile_information:', '  version: 9', f'  storage_identifier: {storage}',
             '  duration:', f'    nanoseconds: {max(stamps) - min(stamps)}', '  starting_time:',
             f'    nanoseconds_since_epoch: {min(stamps)}', f'  message_count: {len(stamps)}',
             '  topics_with_message_count:']
    for name, msgtype, qos, digest, count in topics:
        lines += ['    - topic_metadata:', f'        name: {name}', f'        type: {msgtype}',
                  '        serialization_format: cdr']
        if qos_as_string:
            lines.append('        offered_qos_profiles: "' + qos.replace('\n', '\\n') + '"')
        else:
            lines += ['        offered_qos_profiles:', indent(qos, 10)]
        lines += [f'        type_description_hash: {digest}', f'      message_count: {count}']
    lines += ['  compression_format: ""', '  compression_mode: ""', '  relative_file_paths:', f'    - {file}',
              '  files:', f'    - path: {file}', '      starting_time:',
              f'        nanoseconds_since_epoch: {min(stamps)}', '      duration:',
              f'        nanoseconds: {max(stamps) - min(stamps)}', f'      message_count: {len(stamps)}',
              '  custom_data:', '    squeal_truth: "events.json"', '  ros_distro: jazzy', '']
    return '\n'.join(lines)


def sample_messages() -> list[tuple[str, str, int, bytes]]:
    """Topic, type, timestamp and CDR of a small recording (serialised by rosbags)."""
    out = [('/squeal/enabled', 'std_msgs/msg/Bool', T0, bytes(TS.serialize_cdr(
        TS.types['std_msgs/msg/Bool'](data=True), 'std_msgs/msg/Bool')))]
    vec, quat = TS.types['geometry_msgs/msg/Vector3'], TS.types['geometry_msgs/msg/Quaternion']
    for i in range(12):
        t = T0 + 10_000_000 + i * 50_000_000
        arr = TS.types['std_msgs/msg/Float32MultiArray'](
            layout=TS.types['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0),
            data=np.array([i, i + 0.5, -i], dtype=np.float32))
        out.append(('/mic/audio', 'std_msgs/msg/Float32MultiArray', t,
                    bytes(TS.serialize_cdr(arr, 'std_msgs/msg/Float32MultiArray'))))
        if i % 3 == 0:
            hdr = TS.types['std_msgs/msg/Header'](
                stamp=TS.types['builtin_interfaces/msg/Time'](sec=t // 10**9, nanosec=t % 10**9), frame_id='imu')
            imu = TS.types['sensor_msgs/msg/Imu'](
                header=hdr, orientation=quat(x=0.0, y=0.0, z=0.0, w=1.0), orientation_covariance=np.zeros(9),
                angular_velocity=vec(x=0.0, y=0.0, z=0.01 * i), angular_velocity_covariance=np.zeros(9),
                linear_acceleration=vec(x=0.0, y=0.0, z=9.81), linear_acceleration_covariance=np.zeros(9))
            out.append(('/imu', 'sensor_msgs/msg/Imu', t + 1, bytes(TS.serialize_cdr(imu, 'sensor_msgs/msg/Imu'))))
    return out


def topic_rows(msgs):
    qos = {'/squeal/enabled': QOS_LATCHED, '/mic/audio': QOS_LATCHED.replace('depth: 1', 'depth: 10').replace(
        'transient_local', 'volatile'), '/imu': QOS_BEST_EFFORT}
    names = list(dict.fromkeys(m[0] for m in msgs))
    types = {m[0]: m[1] for m in msgs}
    return [(n, types[n], qos[n], TS.hash_rihs01(types[n]), sum(1 for m in msgs if m[0] == n)) for n in names]


def write_jazzy_sqlite3(path: Path, msgs, qos_as_string: bool = True) -> Path:
    path.mkdir()
    db = path / f'{path.name}_0.db3'
    con = sqlite3.connect(db)
    con.executescript(JAZZY_SQLITE_DDL)
    rows = topic_rows(msgs)
    for i, (name, msgtype, qos, digest, _) in enumerate(rows, start=1):
        con.execute('INSERT INTO topics VALUES(?,?,?,?,?,?)', (i, name, msgtype, 'cdr', qos, digest))
        text, _ = TS.generate_msgdef(msgtype, ros_version=2)
        con.execute('INSERT INTO message_definitions(topic_type, encoding, encoded_message_definition,'
                    ' type_description_hash) VALUES(?,?,?,?)', (msgtype, 'ros2msg', text, digest))
    ids = {r[0]: i for i, r in enumerate(rows, start=1)}
    for topic, _, t, data in msgs:
        con.execute('INSERT INTO messages(topic_id, timestamp, data) VALUES(?,?,?)', (ids[topic], t, data))
    meta = jazzy_metadata('sqlite3', db.name, rows, [m[2] for m in msgs], qos_as_string)
    con.execute('INSERT INTO metadata(metadata_version, metadata) VALUES(?,?)', (9, meta))
    con.commit()
    con.close()
    (path / 'metadata.yaml').write_text(meta)
    return path


def write_jazzy_mcap(path: Path, msgs, qos_as_string: bool = False) -> Path:
    """rosbags' writer for the storage file, then a Jazzy-style metadata.yaml."""
    from rosbags.rosbag2.metadata import parse_qos

    rows = topic_rows(msgs)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {name: w.add_connection(name, msgtype, typestore=TS, offered_qos_profiles=parse_qos(qos))
                 for name, msgtype, qos, _, _ in rows}
        for topic, _, t, data in msgs:
            w.write(conns[topic], t, data)
    mcap = next(path.glob('*.mcap'))
    (path / 'metadata.yaml').write_text(jazzy_metadata('mcap', mcap.name, rows, [m[2] for m in msgs], qos_as_string))
    return path


def check_sample(path: Path) -> None:
    msgs = sample_messages()
    topics, got, problems = read_bag(path)
    assert problems == []
    assert {n: (t.msgtype, t.message_count) for n, t in topics.items()} == {
        '/squeal/enabled': ('std_msgs/msg/Bool', 1), '/mic/audio': ('std_msgs/msg/Float32MultiArray', 12),
        '/imu': ('sensor_msgs/msg/Imu', 4)}
    latched = topic_qos(topics['/squeal/enabled'].offered_qos)
    assert latched == TopicQos(reliable=True, transient_local=True, depth=1)
    assert topic_qos(topics['/imu'].offered_qos) == TopicQos(reliable=False, transient_local=False, depth=5)
    assert topics['/imu'].type_hash == TS.hash_rihs01('sensor_msgs/msg/Imu')
    assert [(m.topic, m.msgtype, m.timestamp_ns, m.rawdata) for m in got] == sorted(msgs, key=lambda m: m[2])
    audio = [m.message for m in got if m.topic == '/mic/audio']
    np.testing.assert_array_equal(audio[7].data, np.array([7, 7.5, -7], dtype=np.float32))
    gyro = [m.message.angular_velocity.z for m in got if m.topic == '/imu']
    np.testing.assert_allclose(gyro, [0.0, 0.03, 0.06, 0.09])


@pytest.mark.parametrize('qos_as_string', [False, True])
def test_reads_jazzy_mcap_bag(tmp_path, qos_as_string):
    check_sample(write_jazzy_mcap(tmp_path / 'bag', sample_messages(), qos_as_string))
    with BagReader(tmp_path / 'bag') as bag:
        assert bag.custom_data == {'squeal_truth': 'events.json'}
        assert bag.start_ns == T0 and bag.end_ns == T0 + 10_000_000 + 11 * 50_000_000


def test_reads_jazzy_sqlite3_bag(tmp_path):
    check_sample(write_jazzy_sqlite3(tmp_path / 'bag', sample_messages(), qos_as_string=True))
    # The storage file alone (no metadata.yaml) reads the same: QoS from the topics table.
    check_sample(next((tmp_path / 'bag').glob('*.db3')))


def test_unknown_type_kept_raw_and_stored_definition_used(tmp_path):
    raw = b'\x00\x01\x00\x00' + np.float64(2.5).tobytes() + (5).to_bytes(4, 'little') + b'mic0\x00'
    with Writer(tmp_path / 'bag', version=9, storage_plugin=StoragePlugin.MCAP) as w:
        bare = w.add_connection('/widget', 'acme_msgs/msg/Widget', msgdef='', rihs01='RIHS01_' + 'a' * 64)
        w.write(bare, T0, raw)
        defined = w.add_connection('/gadget', 'acme_msgs/msg/Gadget', msgdef='float64 level\nstring name\n',
                                   rihs01='RIHS01_' + 'b' * 64)
        w.write(defined, T0 + 1, raw)
    topics, got, problems = read_bag(tmp_path / 'bag')
    assert problems == []
    assert topics['/widget'].known is False and topics['/gadget'].known is True
    widget, gadget = got
    assert (widget.msgtype, widget.message, widget.rawdata) == ('acme_msgs/msg/Widget', None, raw)
    assert gadget.rawdata == raw and gadget.message.level == 2.5 and gadget.message.name == 'mic0'
    # A stored definition never replaces the Jazzy one of a known type.
    assert register_definition(TS, 'std_msgs/msg/Bool', 'ros2msg', 'int32 data\n')
    assert TS.fielddefs['std_msgs/msg/Bool'][1][0][1][1][0] == 'bool'


def payload(i: int) -> bytes:
    """A unique, findable Float64MultiArray CDR of 32 values."""
    arr = TS.types['std_msgs/msg/Float64MultiArray'](
        layout=TS.types['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0),
        data=np.arange(32, dtype=np.float64) + 1000.0 * i)
    return bytes(TS.serialize_cdr(arr, 'std_msgs/msg/Float64MultiArray'))


def write_many(path: Path, storage: str, n: int) -> list[bytes]:
    with Writer(path, version=9, storage_plugin=StoragePlugin[storage.upper()]) as w:
        conn = w.add_connection('/frames', 'std_msgs/msg/Float64MultiArray', typestore=TS,
                                offered_qos_profiles=[make_qos()])
        for i in range(n):
            w.write(conn, T0 + i * 1_000_000, payload(i))
    return [payload(i) for i in range(n)]


def test_truncated_mcap_returns_complete_messages(tmp_path):
    sent = write_many(tmp_path / 'bag', 'mcap', 400)
    mcap = next((tmp_path / 'bag').glob('*.mcap'))
    blob = mcap.read_bytes()
    cut = int(len(blob) * 0.6)
    mcap.write_bytes(blob[:cut])
    # Independent expectation: the messages whose bytes lie wholly before the cut.
    expected = [i for i, p in enumerate(sent) if 0 <= blob.find(p) and blob.find(p) + len(p) <= cut]
    assert 100 < len(expected) < 400
    with BagReader(tmp_path / 'bag') as bag:
        got = list(bag.messages())
        text = ' '.join(bag.problems)
    assert [m.rawdata for m in got] == [sent[i] for i in expected]
    assert [m.timestamp_ns for m in got] == [T0 + i * 1_000_000 for i in expected]
    assert str(mcap) in text and 'truncated' in text and f'read {len(expected)} of the 400 messages' in text
    with pytest.raises(BagError, match='truncated|magic'):
        BagReader(tmp_path / 'bag', strict=True).open()


def test_corrupt_sqlite3_returns_readable_rows(tmp_path):
    sent = write_many(tmp_path / 'bag', 'sqlite3', 2000)
    db = next((tmp_path / 'bag').glob('*.db3'))
    blob = bytearray(db.read_bytes())
    page = int.from_bytes(blob[16:18], 'big')
    hit = blob.find(sent[1000])
    start = hit - hit % page
    blob[start:start + page] = b'\xa5' * page  # one leaf page of the messages table destroyed
    db.write_bytes(bytes(blob))
    rows_per_page_max = page // len(sent[0]) + 1
    with BagReader(tmp_path / 'bag') as bag:
        got = list(bag.messages())
        text = ' '.join(bag.problems)
    index = {p: i for i, p in enumerate(sent)}
    got_ids = [index[m.rawdata] for m in got]
    assert got_ids == sorted(got_ids) and 1000 not in got_ids
    assert all(m.timestamp_ns == T0 + index[m.rawdata] * 1_000_000 for m in got)
    assert 2000 - rows_per_page_max - 1 <= len(got) < 2000
    assert str(db) in text and 'malformed' in text


def test_not_a_bag_names_file(tmp_path):
    bad = tmp_path / 'x.mcap'
    bad.write_bytes(b'hello world, not an mcap file')
    with pytest.raises(BagError, match=r'x\.mcap.*(magic|not an MCAP)'):
        BagReader(bad).open()
    with pytest.raises(BagError, match='no such file'):
        BagReader(tmp_path / 'missing')


def test_missing_topics_and_window_selection(tmp_path):
    sent = write_many(tmp_path / 'bag', 'mcap', 50)  # one message per ms
    with BagReader(tmp_path / 'bag') as bag:
        with pytest.raises(ParameterError, match=r"/nope.*topics of .*bag: /frames"):
            list(bag.messages(['/frames', '/nope']))
        win = play_window(bag.start_ns, bag.end_ns, start_s=0.010, duration_s=0.0205)
        got = [m.rawdata for m in bag.messages(['/frames'], win.start_ns, win.stop_ns)]
    # [10 ms, 30.5 ms) after the first message holds messages 10..30.
    assert got == sent[10:31]
    with pytest.raises(ParameterError, match='start'):
        play_window(T0, T0 + 10**9, start_s=2.0)
    with pytest.raises(ParameterError, match='duration'):
        play_window(T0, T0 + 10**9, duration_s=0.0)


def test_topic_qos_reduction():
    rel, be = make_qos(depth=3), make_qos(reliable=False, depth=7)
    latched = make_qos(transient_local=True, depth=1)
    assert topic_qos([rel, be]) == TopicQos(False, False, 7)  # one best-effort offer: best effort
    assert topic_qos([latched, latched]) == TopicQos(True, True, 1)
    assert topic_qos([latched, rel]) == TopicQos(True, False, 3)  # one volatile offer: volatile
    assert topic_qos([]) == TopicQos()
    unknown_depth = make_qos(depth=0)
    assert topic_qos([unknown_depth]).depth == 10
    assert rel.reliability == QosReliability.RELIABLE and latched.durability == QosDurability.TRANSIENT_LOCAL
