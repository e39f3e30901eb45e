"""squeal-analyze on bad input: a clear error naming the problem, what could be read is analysed."""
import shutil
from pathlib import Path

import numpy as np
import pytest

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


def _detect(capsys, *args):
    from squeal_ros.cli import detect as detect_cli
    code = detect_cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_a_refused_block_keeps_the_levels_at_the_events_times(tmp_path, capsys):
    """A NaN in the first second of a float WAV (Pa) refuses that block; the levels of what follows
    stay at their times. The squeal event at 2.2-3.6 s has the LAFmax and band Leq of the same event
    in the file without the NaN (the value set to 0) within 0.05 dB, in squeal-detect and
    squeal-analyze alike, and the pass-by LAeq is that of the 3 valid seconds: the clean file's
    meter over 1-4 s, not lowered by the refused second (10 lg(4 / 3) = 1.25 dB as silence)."""
    import json

    from squeal_ros.detection.passby import PassByMeter
    fs = 48000.0
    x = synthetic.tone(4.0, fs, 1171.6, 90.0, start_s=2.2, end_s=3.6) + synthetic.rolling_noise(4.0, fs, 60.0, 2)
    x[24000] = 0.0
    clean, bad = tmp_path / 'clean.wav', tmp_path / 'nan.wav'
    write_wav(clean, x, fs, bits=32, format='float')
    y = x.copy()
    y[24000] = np.nan
    import soundfile  # write_wav refuses a NaN: libsndfile writes one
    soundfile.write(bad, y, int(fs), subtype='FLOAT')
    runs = {}
    for name, path in (('clean', clean), ('nan', bad)):
        code, out, err = _detect(capsys, path, '--sensitivity', '1', '--json')
        assert code == 0, err
        runs[name] = json.loads(out)
    issues = runs['nan']['input_issues']
    assert [i['kind'] for i in issues] == ['non_finite'] and issues[0]['start_s'] == 0.0
    ev = {k: [e for e in r['events'] if e['kind'] == 'squeal'] for k, r in runs.items()}
    assert len(ev['clean']) == len(ev['nan']) == 1
    a, b = ev['clean'][0], ev['nan'][0]
    assert a['start_s'] == pytest.approx(2.2, abs=0.1) and b['start_s'] == pytest.approx(a['start_s'], abs=1e-6)
    for key in ('lafmax_db', 'band_leq_db'):
        assert b[key] == pytest.approx(a[key], abs=0.05)
    m = PassByMeter(fs)
    m.push(x)
    m.finish()
    assert runs['nan']['summary']['laeq_db'] == pytest.approx(m.levels(1.0, 4.0)['laeq_db'], abs=0.05)
    assert runs['nan']['summary']['end_s'] == pytest.approx(4.0)
    code, out, err = run(capsys, bad, '-o', tmp_path / 'o', '--sensitivity', '1')
    assert code == 0 and 'input: 1 block with non_finite, the first at 0.00 s' in err
    events = json.loads((tmp_path / 'o' / 'events.json').read_text())['events']
    squeal = [e for e in events if e['kind'] == 'squeal']
    assert len(squeal) == 1 and squeal[0]['lafmax_db'] == pytest.approx(a['lafmax_db'], abs=0.05)


@pytest.mark.parametrize('name,samples', [('silent', np.zeros(96000)), ('short', np.full(100, 0.01)),
                                          ('one_sample', np.full(1, 0.01)), ('absurd', np.full(96000, 1e30))])
def test_silent_short_and_absurd_files_give_a_report(tmp_path, capsys, name, samples):
    """Digital silence, 100 samples or 1 sample (shorter than any FFT of the pictures) and samples of
    1e30 (refused: beyond any sound pressure) give the summary, the events and both pictures, with
    no level where there is no sound, not a traceback."""
    import json
    path = tmp_path / f'{name}.wav'
    write_wav(path, samples, 48000.0, bits=32, format='float')
    code, out, err = run(capsys, path, '-o', tmp_path / 'o')
    assert code == 0, err
    assert (tmp_path / 'o' / 'report.png').stat().st_size > 10000
    assert ('out_of_range' in err) is (name == 'absurd')
    code, out, err = _detect(capsys, path, '--json', '--plot', tmp_path / 'p.png')
    assert code == 0, err
    assert (tmp_path / 'p.png').stat().st_size > 10000
    d = json.loads(out)
    assert d['events'] == []
    if name in ('silent', 'absurd'):
        assert d['summary']['laeq_db'] is None and d['summary']['end_s'] == pytest.approx(2.0)


def test_a_bag_message_beyond_any_sound_is_refused_alone(tmp_path, capsys):
    """One 100 ms audio message of 1e30 Pa among 40 (a broken driver's bytes) is refused alone, as the
    live node refuses it: the bag's messages are joined into 0.5 s blocks for the analysis, and a
    joined block would lose the four good messages with it. The squeal around it is still found."""
    import json
    fs = 48000.0
    x = (synthetic.tone(4.0, fs, 1171.6, 85.0, start_s=0.5, end_s=3.5)
         + synthetic.rolling_noise(4.0, fs, 60.0, 1)).astype(np.float32)
    x[12 * 4800:13 * 4800] = 1e30
    bag = tmp_path / 'huge_message'
    with BagWriter(bag, custom_data={'squeal_ros.sample_rate_hz': '48000'}) as w:
        w.add_topic('/mic/audio', 'std_msgs/msg/Float32MultiArray')
        for k in range(40):
            w.write_message('/mic/audio', (k + 1) * 100_000_000, messages.float32_multi_array(x[k * 4800:(k + 1) * 4800]))
    code, out, err = run(capsys, bag, '-o', tmp_path / 'o')
    assert code == 0 and 'input: 1 block with out_of_range' in err and '4800 of 4800 samples beyond 1e+06 Pa' in err
    data = json.loads((tmp_path / 'o' / 'events.json').read_text())
    assert [i['kind'] for i in data['input_issues']] == ['out_of_range']
    squeal = [e for e in data['events'] if e['kind'] == 'squeal']
    assert squeal and abs(squeal[0]['frequency_hz'] - 1171.6) < 2.0


def test_a_recording_cut_off_is_analysed_as_far_as_it_goes(tmp_path, capsys):
    """A WAV recording cut off at 3.5 s of its 6 s (a recorder losing power) is analysed up to its
    last whole frame, with a warning saying so: the squeal in it is found, with the levels of the
    same seconds of the whole file, and the summary covers the 3.5 s present."""
    import json
    fs = 48000.0
    x = synthetic.tone(6.0, fs, 1171.6, 90.0, start_s=1.0, end_s=5.0) + synthetic.rolling_noise(6.0, fs, 60.0, 1)
    whole, cut = tmp_path / 'whole.wav', tmp_path / 'cut.wav'
    write_wav(whole, x / 20.0 * 32767.0, fs, bits=16)
    data = whole.read_bytes()
    cut.write_bytes(data[:44 + int(3.5 * fs) * 2 + 1])   # and half a sample
    code, out, err = _detect(capsys, cut, '--sensitivity', str(20.0 / 32767.0), '--json')
    assert code == 0
    assert err.startswith(f'squeal-detect: warning: {cut}: cut off: the data chunk declares 576000 bytes')
    d = json.loads(out)
    assert d['duration_s'] == pytest.approx(3.5) and 'the 168000 whole frames present' in d['file_damage']
    assert d['summary']['end_s'] == pytest.approx(3.5)
    squeal = [e for e in d['events'] if e['kind'] == 'squeal']
    assert len(squeal) == 1 and squeal[0]['start_s'] == pytest.approx(1.0, abs=0.1)
    assert squeal[0]['end_s'] == pytest.approx(3.5, abs=0.1)
    code, out, err = run(capsys, cut, '-o', tmp_path / 'o', '--sensitivity', str(20.0 / 32767.0))
    assert code == 0 and 'cut.wav: cut off' in err and '3.5 s analysed, 1 squeal events' in out


def test_a_bag_whose_sample_rate_metadata_is_no_rate_is_refused_by_name(tmp_path, capsys):
    """The bag's metadata squeal_ros.sample_rate_hz is text: 'abc' raised ValueError with a
    traceback, and 1e9 Hz was written into an exported WAV. Both are refused in one line naming
    the metadata; --sample-rate overrides it."""
    x = synthetic.rolling_noise(1.0, 48000.0, 60.0, 1).astype(np.float32)
    for value in ('abc', '1e9'):
        bag = tmp_path / f'meta_{value}'
        with BagWriter(bag, custom_data={'squeal_ros.sample_rate_hz': value}) as w:
            w.add_topic('/mic/audio', 'std_msgs/msg/Float32MultiArray')
            for k in range(10):
                w.write_message('/mic/audio', (k + 1) * 100_000_000,
                                messages.float32_multi_array(x[k * 4800:(k + 1) * 4800]))
        for extra in (['-o', tmp_path / 'o'], ['--wav', tmp_path / 'a.wav']):
            code, _, err = run(capsys, bag, *extra)
            assert code == 2 and 'bag metadata squeal_ros.sample_rate_hz' in err and 'Traceback' not in err
        code, out, err = run(capsys, bag, '-o', tmp_path / 'o2', '--sample-rate', '48000')
        assert code == 0, err


def test_a_hand_edited_ground_truth_keeps_its_good_events(tmp_path, capsys):
    """A bag's ground truth with events the comparison cannot read (no times, times as text, a
    frequency list as text, null) raised KeyError, TypeError or AttributeError in the report. Now
    each such event is left out with a warning naming it, the good one is compared, and a truth that
    is no object (a list) is ignored with a warning."""
    import json
    fs = 48000.0
    x = (synthetic.tone(3.0, fs, 1171.6, 85.0, start_s=0.5, end_s=2.5)
         + synthetic.rolling_noise(3.0, fs, 60.0, 1)).astype(np.float32)
    good = {'kind': 'squeal_train', 'start_s': 0.0, 'end_s': 3.0, 'frequencies_hz': [1171.6]}
    truths = {'events': json.dumps({'events': [good, {'kind': 'squeal_train'},
                                               {'kind': 'quiet_train', 'start_s': 'a', 'end_s': 'b'},
                                               {'kind': 'squeal_train', 'start_s': 0, 'end_s': 1,
                                                'frequencies_hz': 'x'}, None]}),
              'list': '[1, 2]'}
    for tag, truth in truths.items():
        bag = tmp_path / tag
        with BagWriter(bag, custom_data={'squeal_ros.sample_rate_hz': '48000', 'squeal_ros.ground_truth': truth}) as w:
            w.add_topic('/mic/audio', 'std_msgs/msg/Float32MultiArray')
            for k in range(30):
                w.write_message('/mic/audio', (k + 1) * 100_000_000,
                                messages.float32_multi_array(x[k * 4800:(k + 1) * 4800]))
        code, out, err = run(capsys, bag, '-o', tmp_path / f'o_{tag}')
        assert code == 0 and 'Traceback' not in err, err
        if tag == 'list':
            assert 'ground truth ignored: list is not an object' in err
            continue
        for i, why in ((1, 'start_s None and end_s None are not finite numbers'),
                       (2, "start_s 'a' and end_s 'b' are not finite numbers"),
                       (3, "frequencies_hz 'x' is not a list of numbers"), (4, 'not an object')):
            assert f'ground-truth event {i} ignored: {why}' in err
        rows = json.loads((tmp_path / f'o_{tag}' / 'events.json').read_text())['ground_truth_comparison']
        assert len(rows) == 1 and rows[0]['found'] is True
