"""squeal-analyze on bad input: a clear error naming the problem, what could be read is analysed."""
import shutil
from pathlib import Path

import numpy as np

from squeal_ros.bags import messages
from squeal_ros.bags.writer import BagWriter
from squeal_ros.cli import analyze as analyze_cli
from squeal_ros.detection import synthetic
from squeal_ros.detection.wavio import write_wav

BAGS = Path(__file__).resolve().parents[1] / 'bags'


def run(capsys, *args):
    code = analyze_cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_missing_input_and_missing_audio_topic(tmp_path, capsys):
    code, _, err = run(capsys, tmp_path / 'nope', '-o', tmp_path / 'o')
    assert code == 2 and 'input' in err
    bag = tmp_path / 'speed_only'
    with BagWriter(bag) as w:
        w.write_message('/train/speed', 1_000_000_000, messages.float64(5.0))
    code, _, err = run(capsys, bag, '-o', tmp_path / 'o')
    assert code == 2 and '/mic/audio' in err and '/train/speed' in err


def test_audio_topic_of_the_wrong_type(tmp_path, capsys):
    bag = tmp_path / 'wrong_type'
    with BagWriter(bag) as w:
        w.write_message('/mic/audio', 1_000_000_000, messages.float64(5.0))
    code, _, err = run(capsys, bag, '-o', tmp_path / 'o')
    assert code == 2 and 'std_msgs/msg/Float64' in err and 'Float32MultiArray' in err


def test_wav_without_audio_and_wav_analysis(tmp_path, capsys):
    empty = tmp_path / 'empty.wav'
    write_wav(empty, np.zeros(0), 48000.0)
    code, _, err = run(capsys, empty, '-o', tmp_path / 'o')
    assert code == 2 and 'wav' in err.lower()
    fs = 48000.0
    x = synthetic.tone(6.0, fs, 1171.6, 90.0, start_s=1.0, end_s=5.0) + synthetic.rolling_noise(6.0, fs, 60.0, 1)
    wav = tmp_path / 'squeal.wav'
    write_wav(wav, x / 20.0 * 32767.0, fs, bits=16)   # 16-bit integers: 20 Pa full scale
    code, out, err = run(capsys, wav, '-o', tmp_path / 'w', '--speed', '8.33', '--radius', '100',
                         '--sensitivity', str(20.0 / 32767.0))
    assert code == 0, err
    assert '1 matched' in out or 'matched)' in out
    events = (tmp_path / 'w' / 'events.json').read_text()
    assert '1171' in events or '1172' in events


def test_truncated_bag_is_analysed_as_far_as_it_can_be_read(tmp_path, capsys):
    bag = tmp_path / 'cut'
    shutil.copytree(BAGS / 'onboard_run', bag)
    mcap = next(bag.glob('*.mcap'))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    code, out, err = run(capsys, bag, '-o', tmp_path / 'o')
    assert code == 0
    assert 'warning' in err and mcap.name in err
    analysed = float(out.split(' s analysed')[0].split()[-1])
    assert 10.0 < analysed < 30.0   # about half of the 40 s recording
    assert (tmp_path / 'o' / 'events.json').is_file() and (tmp_path / 'o' / 'report.png').is_file()


def test_audio_message_that_does_not_decode_is_skipped_and_reported(tmp_path, capsys):
    """A truncated audio message is left out (as a lost message) and named in a warning, not a crash."""
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    fs = 48000.0
    x = (synthetic.tone(3.0, fs, 1171.6, 80.0) + synthetic.rolling_noise(3.0, fs, 60.0, 1)).astype(np.float32)
    bag = tmp_path / 'bad_message'
    with BagWriter(bag, custom_data={'squeal_ros.sample_rate_hz': '48000'}) as w:
        w.add_topic('/mic/audio', 'std_msgs/msg/Float32MultiArray')
        for k in range(30):
            raw = bytes(ts.serialize_cdr(messages.float32_multi_array(x[k * 4800:(k + 1) * 4800]),
                                         'std_msgs/msg/Float32MultiArray'))
            w.write('/mic/audio', (k + 1) * 100_000_000, raw[:-9] if k == 10 else raw)
    code, out, err = run(capsys, bag, '-o', tmp_path / 'o', '--wav', tmp_path / 'a.wav')
    assert code == 0
    assert 'warning' in err and '1 messages on /mic/audio do not deserialise' in err
    assert '2.9 s analysed' in out   # 29 of the 30 blocks, stamped up to 3.0 s
    assert (tmp_path / 'o' / 'report.png').is_file()
    from squeal_ros.detection.wavio import AudioStream
    with AudioStream(tmp_path / 'a.wav') as stream:
        assert stream.info.n_frames == 29 * 4800
