"""One event record for squeal-detect, squeal-analyze (JSON and CSV) and the wire module's schema."""
import json

from squeal_ros.cli import analyze as analyze_cli
from squeal_ros.cli import detect as detect_cli
from squeal_ros.detection import synthetic as syn
from squeal_ros.detection.wavio import write_wav
from squeal_ros.wire import EVENT_KEYS

FS = 24000.0


def test_detect_and_analyze_write_the_same_event_record(tmp_path, capsys):
    # 3 s of a 2 kHz squeal at 80 dB re 20 uPa (below 1 Pa peak) in rolling noise, written as a float WAV in Pa
    x = syn.tone(4.0, FS, 2000.0, 80.0, start_s=0.5, end_s=3.5) + syn.rolling_noise(4.0, FS, 45.0, seed=5)
    wav = tmp_path / 'squeal.wav'
    write_wav(wav, x, FS, bits=32, format='float')
    assert detect_cli.main([str(wav), '--sensitivity', '1', '--json']) == 0
    detected = json.loads(capsys.readouterr().out)
    assert analyze_cli.main([str(wav), '--sensitivity', '1', '-o', str(tmp_path / 'out')]) == 0
    capsys.readouterr()
    analysed = json.loads((tmp_path / 'out' / 'events.json').read_text())
    for result in (detected, analysed):
        squeal = [e for e in result['events'] if e['kind'] == 'squeal']
        assert squeal, result['events']
        assert all(list(e) == list(EVENT_KEYS) for e in result['events'])
        assert abs(squeal[0]['frequency_hz'] - 2000.0) < 10.0
    header = (tmp_path / 'out' / 'events.csv').read_text().splitlines()[0]
    assert header.split(',') == list(EVENT_KEYS)
