"""The small typestore of squeal_ros.bags.types against rosbags' ROS 2 Jazzy store."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
from rosbags.typesys import Stores, get_typestore

from squeal_ros.bags import BagReader, BagWriter, messages
from squeal_ros.bags.types import FIELDDEFS, squeal_typestore

JAZZY = get_typestore(Stores.ROS2_JAZZY)


def test_definitions_are_the_jazzy_stores():
    small = squeal_typestore()
    assert set(FIELDDEFS) <= set(small.fielddefs)
    for name in small.fielddefs:
        assert small.fielddefs[name] == JAZZY.fielddefs[name], name
        assert small.generate_msgdef(name, ros_version=2) == JAZZY.generate_msgdef(name, ros_version=2), name
        assert small.hash_rihs01(name) == JAZZY.hash_rihs01(name), name
    # every type a squeal_ros topic or the meta topic carries
    for name in ('std_msgs/msg/Float32MultiArray', 'std_msgs/msg/Float64MultiArray', 'std_msgs/msg/Float64',
                 'std_msgs/msg/Bool', 'std_msgs/msg/String', 'sensor_msgs/msg/Imu'):
        assert name in small.fielddefs


def test_messages_serialise_to_the_same_bytes():
    small = squeal_typestore()
    built = [
        (lambda ts: messages.float32_multi_array(np.linspace(-1, 1, 7), typestore=ts), 'std_msgs/msg/Float32MultiArray'),
        (lambda ts: messages.float64_multi_array(np.arange(6.0).reshape(2, 3), ('rows', 'a,b,c'), typestore=ts),
         'std_msgs/msg/Float64MultiArray'),
        (lambda ts: messages.float64(8.25, ts), 'std_msgs/msg/Float64'),
        (lambda ts: messages.boolean(True, ts), 'std_msgs/msg/Bool'),
        (lambda ts: messages.imu(1_700_000_000_123_456_789, 'imu', (0.0, 0.0, 0.05), (0.1, 0.0, 9.81), typestore=ts),
         'sensor_msgs/msg/Imu'),
    ]
    for make, name in built:
        raw = bytes(small.serialize_cdr(make(small), name))
        assert raw == bytes(JAZZY.serialize_cdr(make(JAZZY), name)), name
        assert bytes(small.serialize_cdr(small.deserialize_cdr(raw, name), name)) == raw


def test_a_bag_written_with_it_is_byte_for_byte_the_jazzy_stores(tmp_path):
    def write(path: Path, ts) -> None:
        with BagWriter(path, typestore=ts, custom_data={'k': 'v'}) as w:
            w.add_topic('/squeal/detections', 'std_msgs/msg/Float64MultiArray')
            w.add_topic('/friction_modifier/request', 'std_msgs/msg/Bool')
            w.write_message('/squeal/detections', 1_000_000_000,
                            messages.float64_multi_array(np.ones((2, 3)), ('rows', 'a,b,c'), typestore=ts))
            w.write_message('/friction_modifier/request', 2_000_000_000, messages.boolean(True, ts))
    write(tmp_path / 'small' / 'bag', squeal_typestore())
    write(tmp_path / 'jazzy' / 'bag', JAZZY)
    for name in ('bag.mcap', 'metadata.yaml'):
        assert (tmp_path / 'small' / 'bag' / name).read_bytes() == (tmp_path / 'jazzy' / 'bag' / name).read_bytes()
    with BagReader(tmp_path / 'small' / 'bag', typestore=squeal_typestore()) as r:
        assert [m.message.data.tolist() if m.topic.endswith('detections') else m.message.data for m in r.messages()] \
            == [[1.0] * 6, True]


def test_squeal_analyze_never_builds_the_jazzy_store(tmp_path):
    bag = tmp_path / 'bag'
    with BagWriter(bag, custom_data={'squeal_ros.sample_rate_hz': '8000'}) as w:
        for k in range(10):
            w.write_message('/mic/audio', (k + 1) * 100_000_000,
                            messages.float32_multi_array(np.sin(np.arange(800) * 0.3) * 0.1))
        w.write_message('/train/speed', 50_000_000, messages.float64(8.0))
    code = ('import sys\n'
            'from squeal_ros.cli import analyze\n'
            f'assert analyze.main([{str(bag)!r}, "-o", {str(tmp_path / "out")!r}]) == 0\n'
            'loaded = [m for m in sys.modules if m.startswith("rosbags.typesys.stores.ros")]\n'
            'assert not loaded, loaded\n')
    subprocess.run([sys.executable, '-c', code], check=True, cwd=Path(__file__).resolve().parents[2],
                   capture_output=True)
