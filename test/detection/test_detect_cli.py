"""squeal-detect on WAV files written here."""
import json
from pathlib import Path

import numpy as np
import pytest

from squeal_ros.cli.detect import main
from squeal_ros.detection import synthetic as syn
from squeal_ros.detection.wavio import write_wav

FS = 48000.0
SENS = 2.0 / 32767  # Pa per unit: int16 full scale is 2 Pa peak


@pytest.fixture(scope='module')
def recording(tmp_path_factory):
    d = tmp_path_factory.mktemp('cli')
    x = (syn.tone(6.0, FS, 1856.0, 80.0, start_s=1.0, end_s=5.0) + syn.rolling_noise(6.0, FS, 70.0, 1)
         + syn.flanging_noise(6.0, FS, 82.0, 2, start_s=5.2, end_s=5.9))
    wav = d / 'squeal.wav'
    write_wav(wav, x / SENS, FS, bits=16)
    stereo = d / 'stereo.wav'
    write_wav(stereo, np.column_stack([syn.rolling_noise(6.0, FS, 60.0, 3) / SENS, x / SENS]), FS, bits=24)
    tones = d / 'tones.json'
    tones.write_text(json.dumps({'operating_point': {'speed_m_s': 10.0}, 'tones': [
        {'frequency_hz': 1850.0, 'mode': '0L4', 'spl_db': 82.0, 'lw_db': 110.0, 'harmonic_of': None},
        {'frequency_hz': 3700.0, 'mode': '0L4', 'spl_db': 60.0, 'lw_db': 90.0, 'harmonic_of': 1850.0}]}))
    return d, wav, stereo, tones


def run_json(capsys, argv):
    assert main(argv + ['--json']) == 0
    return json.loads(capsys.readouterr().out)


def test_json_calibrated_with_prediction_and_plot(capsys, recording):
    d, wav, _, tones = recording
    png = d / 'out.png'
    # A steady tone is squeal only onboard (wayside, a wheel's tone glides through the pass-by:
    # a steady one is a stationary source).
    out = run_json(capsys, [str(wav), '--sensitivity', str(SENS), '--predicted', str(tones), '--plot', str(png),
                            '--mounting', 'onboard'])
    assert out['level_reference'] == 'dB re 20 uPa'
    assert out['speed_m_s'] == 10.0  # from the prediction's operating point
    squeal = [e for e in out['events'] if e['kind'] == 'squeal']
    flanging = [e for e in out['events'] if e['kind'] == 'flanging']
    assert len(squeal) == 1 and len(flanging) == 1
    e = squeal[0]
    for key in ('start_s', 'end_s', 'kind', 'frequency_hz', 'level_db', 'prominence_db', 'harmonics_hz',
                'matched_frequency_hz'):
        assert key in e
    assert e['frequency_hz'] == pytest.approx(1856.0, abs=1.0)
    assert e['level_db'] == pytest.approx(80.0, abs=0.5)
    assert e['start_s'] == pytest.approx(1.0, abs=0.1) and e['end_s'] == pytest.approx(5.0, abs=0.1)
    assert e['matched_frequency_hz'] == 1850.0 and e['matched_label'] == '0L4'
    assert e['level_difference_db'] == pytest.approx(e['level_db'] - 82.0, abs=0.01)
    assert flanging[0]['matched_frequency_hz'] is None and flanging[0]['harmonics_hz'] == []
    assert len(out['requests']) == 1
    r = out['requests'][0]
    assert r['rule'] == 'duration' and r['time_s'] == pytest.approx(3.0, abs=0.15) and '1850.0 Hz' in r['reason']
    assert png.stat().st_size > 10000 and png.read_bytes()[:4] == b'\x89PNG'


def test_dbfs_without_sensitivity_and_channel_choice(capsys, recording):
    _, wav, stereo, _ = recording
    out = run_json(capsys, [str(wav)])
    assert out['level_reference'] == 'dBFS'
    e = [e for e in out['events'] if e['kind'] == 'squeal'][0]
    # 80 dB re 20 uPa is 0.2828 Pa peak; full scale is 2 Pa peak: 20 lg(0.2828 / 2) = -17.0 dBFS
    assert e['level_db'] == pytest.approx(20 * np.log10(syn.amplitude_from_level(80.0) / 2.0), abs=0.5)
    assert out['requests'] == []  # nothing predicted: nothing matched
    out1 = run_json(capsys, [str(stereo), '--channel', '1', '--sensitivity', str(SENS)])
    out0 = run_json(capsys, [str(stereo), '--channel', '0', '--sensitivity', str(SENS)])
    assert [round(e['frequency_hz']) for e in out1['events'] if e['kind'] == 'squeal'] == [1856]
    assert out0['events'] == []


def test_table_output(capsys, recording):
    _, wav, _, tones = recording
    assert main([str(wav), '--sensitivity', str(SENS), '--predicted', str(tones), '--mounting', 'onboard']) == 0
    text = capsys.readouterr().out
    assert 'squeal' in text and 'flanging' in text and '1850.0' in text and 'friction-modifier requests' in text


def test_bad_files_and_arguments_exit_2(capsys, recording, tmp_path):
    d, wav, _, _ = recording
    assert main([str(tmp_path / 'missing.wav')]) == 2
    assert 'cannot be opened' in capsys.readouterr().err
    empty = tmp_path / 'empty.wav'
    empty.write_bytes(b'')
    assert main([str(empty)]) == 2
    assert 'empty' in capsys.readouterr().err
    assert main([str(wav), '--channel', '2']) == 2
    assert 'channel' in capsys.readouterr().err
    assert main([str(wav), '--sensitivity', '-1']) == 2
    assert '--sensitivity' in capsys.readouterr().err
    bad = tmp_path / 'bad.json'
    bad.write_text('[{"mode": "x"}]')
    assert main([str(wav), '--predicted', str(bad)]) == 2
    assert 'frequency_hz' in capsys.readouterr().err
    assert main([str(wav), '--speed', '-3']) == 2
    assert 'speed_m_s' in capsys.readouterr().err
    assert main([str(wav), '--mounting', 'roof']) == 2
    assert 'invalid choice' in capsys.readouterr().err


def test_flanging_not_judged_at_8_khz_is_said_not_reported_as_none(capsys, tmp_path):
    """An 8 kHz recording holds too little of flanging's band to judge it: squeal-detect's JSON says
    ``flanging_judged`` false with the reason and gives no flanging duration (null, not 0 s), the
    table and the picture's title say "not judged", the summary CSV leaves the cells empty; and
    squeal-analyze says the same. A 16 kHz copy is judged and reports its flanging in seconds."""
    import csv

    from squeal_ros.cli import analyze as analyze_cli
    paths = {}
    for fs in (8000.0, 16000.0):
        x = syn.rolling_noise(4.0, fs, 70.0, 1) + syn.flanging_noise(4.0, fs, 84.0, 2, band_hz=(3000.0, 0.49 * fs),
                                                                     start_s=1.0, end_s=3.0)
        paths[fs] = tmp_path / f'rec{fs:.0f}.wav'
        write_wav(paths[fs], x / SENS, fs, bits=16)
    out = run_json(capsys, [str(paths[8000.0]), '--sensitivity', str(SENS)])
    assert out['flanging_judged'] is False and 'flanging not judged' in out['flanging_note']
    assert out['summary']['flanging_duration_s'] is None and out['summary']['flanging_share'] is None
    png = tmp_path / 'p.png'
    assert main([str(paths[8000.0]), '--sensitivity', str(SENS), '--csv', str(tmp_path / 's.csv'),
                 '--plot', str(png)]) == 0
    text = capsys.readouterr().out
    assert 'flanging not judged' in text and 'no squeal detected' in text and png.stat().st_size > 10000
    rows = list(csv.DictReader(open(tmp_path / 's.csv', encoding='utf-8')))
    assert rows[0]['flanging_duration_s'] == '' and rows[0]['flanging_share'] == ''
    assert analyze_cli.main([str(paths[8000.0]), '-o', str(tmp_path / 'a'), '--sensitivity', str(SENS)]) == 0
    captured = capsys.readouterr()
    assert 'flanging not judged' in captured.out and 'flanging not judged' in captured.err
    judged = run_json(capsys, [str(paths[16000.0]), '--sensitivity', str(SENS)])
    assert judged['flanging_judged'] is True and judged['flanging_note'] is None
    assert judged['summary']['flanging_duration_s'] > 1.0


def test_several_files_one_after_the_other(capsys, recording, tmp_path):
    """A campaign: several files in one call. Each is analysed as alone (the same events as its own
    run), the JSON is the list of the results in the order given, the CSV has one summary row per
    file and the events with their file in a first column (partner tones joined, not a Python list),
    a picture per file through {stem}; a bad file among them is named, the others are analysed, and
    the exit code is 2. --plot without {stem} is refused before any analysis."""
    import csv
    d, wav, stereo, _ = recording
    quiet = tmp_path / 'quiet.wav'
    write_wav(quiet, syn.rolling_noise(3.0, FS, 60.0, 4) / SENS, FS, bits=16)
    bad = tmp_path / 'bad.wav'
    bad.write_bytes(b'not audio at all')
    alone = run_json(capsys, [str(wav), '--sensitivity', str(SENS)])
    code = main([str(wav), str(bad), str(quiet), '--sensitivity', str(SENS), '--json', '--csv', str(tmp_path / 'c.csv'),
                 '--plot', str(tmp_path / 'p_{stem}.png')])
    captured = capsys.readouterr()
    assert code == 2
    assert str(bad) in captured.err and '1 of 3 files could not be analysed' in captured.err
    out = json.loads(captured.out)
    assert [Path(r['file']).name for r in out] == ['squeal.wav', 'quiet.wav']
    assert out[0]['events'] == alone['events'] and out[0]['summary'] == alone['summary']
    rows = list(csv.DictReader(open(tmp_path / 'c.csv', encoding='utf-8')))
    assert [r['label'] for r in rows] == ['squeal.wav', 'quiet.wav']
    events = list(csv.DictReader(open(tmp_path / 'c_events.csv', encoding='utf-8')))
    assert events and {e['file'] for e in events} == {'squeal.wav'} and len(events) == len(alone['events'])
    assert all('[' not in e['partner_tones_hz'] for e in events)
    assert (tmp_path / 'p_squeal.png').stat().st_size > 10000 and (tmp_path / 'p_quiet.png').is_file()
    assert main([str(wav), str(quiet), '--plot', str(tmp_path / 'one.png')]) == 2
    assert '{stem}' in capsys.readouterr().err and not (tmp_path / 'one.png').exists()
    # One file: {stem} stands for its name too (it was written to a file named 'q_{stem}.png').
    assert main([str(quiet), '--plot', str(tmp_path / 'q_{stem}.png')]) == 0
    assert (tmp_path / 'q_quiet.png').is_file() and not (tmp_path / 'q_{stem}.png').exists()


def test_several_files_read_the_predicted_tones_once(capsys, recording, tmp_path, monkeypatch):
    """A campaign reads --predicted once (it was read again for every file); each file is matched
    against those tones as it is when alone, the speed of their operating point included."""
    import squeal_ros.cli.detect as detect_cli
    d, wav, _, tones = recording
    args = ['--sensitivity', str(SENS), '--predicted', str(tones), '--mounting', 'onboard']
    alone = run_json(capsys, [str(wav), *args])
    assert any(e['matched_label'] == '0L4' for e in alone['events']) and alone['speed_m_s'] == 10.0
    reads = []
    real = detect_cli.load_predicted_tones
    monkeypatch.setattr(detect_cli, 'load_predicted_tones', lambda p: reads.append(p) or real(p))
    out = run_json(capsys, [str(wav), str(wav), *args])
    assert len(reads) == 1
    assert [r['events'] for r in out] == [alone['events']] * 2 and out[1]['speed_m_s'] == 10.0
