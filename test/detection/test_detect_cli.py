"""squeal-detect on WAV files written here."""
import json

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
