"""Relative topic names on the wire, absolute names in bags: squeal-analyze reads both spellings alike."""
import numpy as np
import pytest

from squeal_ros import wire
from squeal_ros.detection import synthetic as sy

FS = 24000.0
BLOCK = 2400


def test_node_topics_are_relative_and_resolve_to_the_documented_names():
    names = [wire.AUDIO_TOPIC, wire.SPEED_TOPIC, wire.RADIUS_TOPIC, wire.IMU_TOPIC, wire.FM_STATE_TOPIC,
             wire.TONES_TOPIC, wire.DETECTIONS_TOPIC, wire.REQUEST_TOPIC, wire.FM_APPLY_SERVICE]
    assert not any(n.startswith('/') for n in names)
    assert wire.absolute(wire.AUDIO_TOPIC) == wire.absolute('/mic/audio') == '/mic/audio'
    assert wire.absolute('//x') == '/x'


def _bag(path, audio_topic, speed_topic):
    from squeal_ros.bags import messages
    from squeal_ros.bags.writer import BagWriter
    x = sy.tone(6.0, FS, 1170.4, 85.0) + sy.rolling_noise(6.0, FS, 70.0, 3)
    with BagWriter(path, custom_data={'squeal_ros.sample_rate_hz': '24000', 'squeal_ros.mounting': 'wayside'}) as bag:
        bag.add_topic(audio_topic, 'std_msgs/msg/Float32MultiArray')
        bag.add_topic(speed_topic, 'std_msgs/msg/Float64')
        for k in range(x.size // BLOCK):
            t_ns = 10**9 + int((k + 1) * BLOCK / FS * 1e9)
            bag.write_message(speed_topic, t_ns - 1, messages.float64(8.333))
            bag.write_message(audio_topic, t_ns, messages.float32_multi_array(x[k * BLOCK:(k + 1) * BLOCK]))
    return path


def test_analysis_reads_absolute_and_relative_bag_topics_alike(tmp_path):
    from squeal_ros.runtime.analysis import AnalysisConfig, analyze_bag
    cfg = AnalysisConfig(radius_m=150.0)   # a fixed site: the speed comes from the bag
    a = analyze_bag(_bag(tmp_path / 'abs', '/mic/audio', '/train/speed'), cfg)
    r = analyze_bag(_bag(tmp_path / 'rel', 'mic/audio', 'train/speed'), cfg)
    assert a.events, 'the tone is an event'
    assert [e.frequency_hz for e in a.events] == pytest.approx([e.frequency_hz for e in r.events])
    assert [s for _, s in a.speed] == [s for _, s in r.speed] and a.speed
    assert np.isclose(a.duration_s, r.duration_s)


def test_analysis_names_the_audio_topic_it_wants(tmp_path):
    from squeal_ros.runtime.analysis import analyze_bag
    from squeal_ros.validation import ParameterError
    with pytest.raises(ParameterError) as err:
        analyze_bag(_bag(tmp_path / 'other', '/other/audio', '/train/speed'))
    assert 'an audio topic /mic/audio' in str(err.value) and '/other/audio' in str(err.value)
