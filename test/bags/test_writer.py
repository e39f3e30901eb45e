"""BagWriter: round trips, the rosbag2 Jazzy layout, message helpers, checkpoints."""
from __future__ import annotations

import shutil
import sqlite3

import numpy as np
import pytest
from rosbags.rosbag2.metadata import parse_qos
from ruamel.yaml import YAML

from squeal_ros.bags import BagReader, BagWriter, TopicQos, make_qos, read_bag, topic_qos
from squeal_ros.bags import messages as M
from squeal_ros.bags.salvage import salvage_mcap
from squeal_ros.validation import ParameterError

T0 = 1_765_000_000_123_456_789


def fill(writer: BagWriter, rng: np.random.Generator) -> list[tuple[str, str, int, bytes]]:
    """Write a mixed recording out of time order; return what was written."""
    writer.add_topic('/squeal/enabled', 'std_msgs/msg/Bool', qos=[make_qos(transient_local=True, depth=1)])
    writer.add_topic('/raw', 'acme_msgs/msg/Blob')  # a type no typestore knows
    ts = writer.typestore
    out = []
    stamps = T0 + rng.permutation(300) * 3_333_333
    for k, t in enumerate(stamps):
        kind = k % 5
        if kind == 0:
            msg, topic = M.float32_multi_array(rng.normal(size=64)), '/mic/audio'
        elif kind == 1:
            msg, topic = M.imu(int(t), 'imu', rng.normal(size=3), [0.0, 0.0, 9.81]), '/imu'
        elif kind == 2:
            msg, topic = M.float64(float(rng.uniform(0, 30))), '/speed'
        elif kind == 3:
            msg, topic = M.diagnostic_array(int(t), [M.Status('det', 'WARN', f'{k}', 'mic0', {'k': str(k)})]), '/diag'
        else:
            data = b'\x00\x01\x00\x00' + rng.bytes(12)
            writer.write('/raw', int(t), data)
            out.append(('/raw', 'acme_msgs/msg/Blob', int(t), data))
            continue
        writer.write_message(topic, int(t), msg)
        out.append((topic, msg.__msgtype__, int(t), bytes(ts.serialize_cdr(msg, msg.__msgtype__))))
    writer.write_message('/squeal/enabled', T0 - 1, M.boolean(True))
    out.append(('/squeal/enabled', 'std_msgs/msg/Bool', T0 - 1, bytes(ts.serialize_cdr(M.boolean(True),
                                                                                    'std_msgs/msg/Bool'))))
    return out


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_round_trip_identical(tmp_path, storage):
    with BagWriter(tmp_path / 'bag', storage=storage, custom_data={'scenario': 'wayside_curve'}) as w:
        written = fill(w, np.random.default_rng(7))
    topics, got, problems = read_bag(tmp_path / 'bag')
    assert problems == []
    assert [(m.topic, m.msgtype, m.timestamp_ns, m.rawdata) for m in got] == sorted(written, key=lambda m: m[2])
    assert {n: t.message_count for n, t in topics.items()} == {
        '/mic/audio': 60, '/imu': 60, '/speed': 60, '/diag': 60, '/raw': 60, '/squeal/enabled': 1}
    assert topic_qos(topics['/squeal/enabled'].offered_qos) == TopicQos(True, True, 1)
    assert topics['/raw'].known is False and all(m.message is None for m in got if m.topic == '/raw')
    with BagReader(tmp_path / 'bag') as bag:
        assert bag.custom_data == {'scenario': 'wayside_curve'}


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_jazzy_layout(tmp_path, storage):
    with BagWriter(tmp_path / 'bag', storage=storage) as w:
        written = fill(w, np.random.default_rng(3))
    info = YAML(typ='safe').load((tmp_path / 'bag' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    # Every key rosbag2 Jazzy's decoder (rosbag2_storage/yaml.hpp) reads for version 9.
    assert info['version'] == 9 and info['storage_identifier'] == storage
    assert info['message_count'] == len(written) == info['files'][0]['message_count']
    stamps = [m[2] for m in written]
    assert info['starting_time']['nanoseconds_since_epoch'] == min(stamps)
    assert info['duration']['nanoseconds'] == max(stamps) - min(stamps)
    assert (tmp_path / 'bag' / info['relative_file_paths'][0]).is_file()
    assert info['compression_format'] == '' and info['compression_mode'] == ''
    assert isinstance(info['ros_distro'], str)
    for entry in info['topics_with_message_count']:
        meta = entry['topic_metadata']
        assert meta['serialization_format'] == 'cdr' and meta['type_description_hash'].startswith('RIHS01_')
        assert entry['message_count'] == sum(1 for m in written if m[0] == meta['name'])
        qos = meta['offered_qos_profiles'][0]
        assert qos['history'] == 'keep_last' and qos['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
    storage_file = tmp_path / 'bag' / info['relative_file_paths'][0]
    if storage == 'sqlite3':
        con = sqlite3.connect(storage_file)
        assert con.execute('SELECT schema_version FROM schema').fetchone() == (4,)
        rows = dict(con.execute('SELECT name, offered_qos_profiles FROM topics'))
        assert parse_qos(rows['/squeal/enabled'])[0] == make_qos(transient_local=True, depth=1)
        defs = dict(con.execute('SELECT topic_type, encoding FROM message_definitions'))
        assert defs['sensor_msgs/msg/Imu'] == 'ros2msg'
        con.close()
    else:
        # An independent record-by-record parse of the MCAP file finds the same messages.
        scan = salvage_mcap(storage_file)
        assert scan.problems == []
        names = {c.id: (c.topic, c.msgtype) for c in scan.connections}
        assert sorted((names[c] + (t, d)) for t, c, d in scan.messages) == sorted(written)
        latched = next(c for c in scan.connections if c.topic == '/squeal/enabled')
        assert latched.ext.offered_qos_profiles == [make_qos(transient_local=True, depth=1)]
        assert latched.msgdef.data == 'bool data\n'


def test_message_helpers_values(tmp_path):
    with BagWriter(tmp_path / 'bag') as w:
        w.write_message('/a2', T0, M.float32_multi_array(np.arange(12.0).reshape(3, 4), labels=['band', 'frame']))
        w.write_message('/imu', T0, M.imu(T0 + 5, 'imu_link', [0.1, -0.2, 0.3], [1.0, 2.0, 9.81]))
        w.write_message('/imu_q', T0, M.imu(T0, 'imu_link', [0, 0, 0], [0, 0, 0], orientation=[0, 0, 0.6, 0.8],
                                            angular_velocity_covariance=np.eye(3).ravel() * 1e-4))
        w.write_message('/diag', T0, M.diagnostic_array(T0, [M.Status('a', 'ERROR', 'bad', 'mic', {'x': '1', 'y': '2'}),
                                                             M.Status('b')]))
        w.write_message('/v', T0, M.float64(12.5))
        w.write_message('/b', T0, M.boolean(False))
        w.write_message('/d', T0, M.float64_multi_array([1e-300, 2.0]))
    got = {m.topic: m.message for m in read_bag(tmp_path / 'bag')[1]}
    a2 = got['/a2']
    assert [(d.label, d.size, d.stride) for d in a2.layout.dim] == [('band', 3, 12), ('frame', 4, 4)]
    np.testing.assert_array_equal(a2.data, np.arange(12.0, dtype=np.float32))
    imu = got['/imu']
    assert (imu.header.stamp.sec, imu.header.stamp.nanosec) == divmod(T0 + 5, 10**9)
    assert imu.header.frame_id == 'imu_link' and imu.orientation_covariance[0] == -1.0  # Imu.msg: no orientation
    assert (imu.angular_velocity.x, imu.angular_velocity.y, imu.linear_acceleration.z) == (0.1, -0.2, 9.81)
    q = got['/imu_q']
    assert (q.orientation.z, q.orientation.w, q.orientation_covariance[0]) == (0.6, 0.8, 0.0)
    assert q.angular_velocity_covariance[4] == 1e-4
    diag = got['/diag']
    assert [(s.name, s.level, s.message) for s in diag.status] == [('a', 2, 'bad'), ('b', 0, '')]
    assert [(kv.key, kv.value) for kv in diag.status[0].values] == [('x', '1'), ('y', '2')]
    assert got['/v'].data == 12.5 and got['/b'].data is False
    np.testing.assert_array_equal(got['/d'].data, [1e-300, 2.0])
    with pytest.raises(ParameterError, match='statuses'):
        M.diagnostic_array(T0, [M.Status('a', 'FATAL')])
    with pytest.raises(ParameterError, match='angular_velocity'):
        M.imu(T0, 'imu', [0, 0], [0, 0, 0])


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_checkpoint_survives_a_crash(tmp_path, storage):
    """A copy taken before close (as if the recorder was killed) holds every checkpointed message."""
    w = BagWriter(tmp_path / 'bag', storage=storage).open()
    sent = []
    for i in range(120):
        data = M.float64(float(i))
        w.write_message('/v', T0 + i * 10**7, data)
        sent.append(i)
        if i == 79:
            w.checkpoint()
    shutil.copytree(tmp_path / 'bag', tmp_path / 'crashed')
    w.close()
    with BagReader(tmp_path / 'crashed') as bag:
        values = [m.message.data for m in bag.messages()]
        assert any('metadata.yaml is missing' in p for p in bag.problems)
    assert values == [float(i) for i in range(80)]
    assert [m.message.data for m in read_bag(tmp_path / 'bag')[1]] == [float(i) for i in sent]


def test_writer_refuses_bad_use(tmp_path):
    (tmp_path / 'exists').mkdir()
    with pytest.raises(ParameterError, match='output'):
        BagWriter(tmp_path / 'exists')
    with pytest.raises(ParameterError, match='storage'):
        BagWriter(tmp_path / 'new', storage='rosbag1')
    with BagWriter(tmp_path / 'ok') as w:
        w.add_topic('/a', 'std_msgs/msg/Bool')
        with pytest.raises(ParameterError, match='topic'):
            w.add_topic('/a', 'std_msgs/msg/Bool')
        with pytest.raises(ParameterError, match='add_topic'):
            w.write('/b', T0, b'')
