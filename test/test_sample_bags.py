"""The sample bags in bags/: regenerated identically, and their ground truth recovered offline.

Every squeal train found, no request for the friction-modified train, the bell and the
flanging never matched; the bags together at most 15 MB.
"""
import json
from pathlib import Path

import numpy as np
import pytest

from squeal_ros.bags.reader import BagReader
from squeal_ros.cli import analyze as analyze_cli
from squeal_ros.cli.report import compare_with_truth
from squeal_ros.cli.synthesis import synthesise
from squeal_ros.runtime.analysis import AnalysisConfig, analyze_bag
from squeal_ros.wire import EVENT_KEYS

BAGS = Path(__file__).resolve().parents[1] / 'bags'


def test_sample_bags_small_enough():
    total = sum(f.stat().st_size for f in BAGS.rglob('*') if f.is_file())
    assert total <= 15e6


@pytest.mark.parametrize('name', ['wayside_curve', 'onboard_run'])
def test_bag_regenerates_identically(name):
    # squeal-synth is deterministic: the committed bag is what the generator writes today.
    rec = synthesise(name)
    block = int(round(rec.block_s * rec.sample_rate_hz))
    with BagReader(BAGS / name) as bag:
        truth = json.loads(bag.custom_data['squeal_ros.ground_truth'])
        audio = [np.asarray(m.message.data) for m in bag.messages(['/mic/audio'])]
        assert set(bag.topics) >= {'/mic/audio', '/train/speed'}
    # The same events, times and frequencies (to 1e-9) and levels (to 0.01 dB): numbers move in their
    # last digits when the model's root finders change; the audio then moves by as little.
    _assert_close(truth, json.loads(json.dumps(rec.truth_json(), sort_keys=True)))
    assert json.loads((BAGS / name / 'ground_truth.json').read_text()) == truth
    assert len(audio) == rec.audio_pa.size // block
    scale = float(np.max(np.abs(rec.audio_pa)))
    for k in (0, len(audio) // 2, len(audio) - 1):
        np.testing.assert_allclose(audio[k], rec.audio_pa[k * block:(k + 1) * block], rtol=0, atol=1e-4 * scale)


def _assert_close(a, b, path='truth'):
    if isinstance(a, dict):
        assert set(a) == set(b), path
        for key in a:
            _assert_close(a[key], b[key], f'{path}.{key}')
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _assert_close(x, y, f'{path}[{i}]')
    elif isinstance(a, float) or isinstance(b, float):
        if '.levels_db' in path:
            assert a == pytest.approx(b, abs=0.01), path
        else:
            assert a == pytest.approx(b, rel=1e-9), path
    else:
        assert a == b, path


def test_wayside_ground_truth_recovered():
    result = analyze_bag(BAGS / 'wayside_curve', AnalysisConfig())
    rows = compare_with_truth(result)
    kinds = [r['kind'] for r in rows]
    assert kinds.count('squeal_train') == 3 and 'quiet_train' in kinds and 'bell' in kinds and 'flanging' in kinds
    for r in rows:
        if r['kind'] == 'squeal_train':
            assert r['found'] and r['matched'], r
        if r['kind'] == 'quiet_train':
            assert r['friction_modifier'] and not r['request'] and not r['matched'] and r['detected_hz'] == []
        if r['kind'] in ('bell', 'flanging'):
            assert not r['matched'] and not r['request'], r
        if r['kind'] == 'flanging':
            assert r['flanging_detected']
    # the first squealing train asks for the friction modifier, with its reason
    assert result.requests and result.requests[0].time_s < rows[0]['end_s']
    assert 'matched squeal' in result.requests[0].reason
    # no flanging event is ever called squeal, and no squeal event is matched during the bell
    bell = next(r for r in rows if r['kind'] == 'bell')
    for e in result.events:
        if e.kind == 'squeal' and bell['start_s'] <= e.start_s <= bell['end_s']:
            assert e.matched_frequency_hz is None


def test_onboard_ground_truth_recovered():
    result = analyze_bag(BAGS / 'onboard_run', AnalysisConfig())
    rows = compare_with_truth(result)
    squeal = [r for r in rows if r['kind'] == 'squeal_train']
    assert squeal and all(r['found'] and r['matched'] for r in squeal)
    # the curvature estimator on /imu gives the 120 m curve and tangent track
    radii = np.array([r for t, r in result.radius])
    times = np.array([t for t, r in result.radius])
    in_curve = (times > 18) & (times < 27)
    assert np.all(np.abs(radii[in_curve] - 120.0) < 12.0)
    assert np.isinf(radii[times < 7]).all()
    # squeal starts after the transition into the curve and stops after the way out
    main = max((e for e in result.events if e.kind == 'squeal'), key=lambda e: e.end_s - e.start_s)
    truth = squeal[0]
    assert main.start_s == pytest.approx(truth['start_s'], abs=1.5)
    assert main.end_s == pytest.approx(truth['end_s'], abs=1.5)


def test_analyze_cli_outputs(tmp_path, capsys):
    out = tmp_path / 'out'
    assert analyze_cli.main([str(BAGS / 'onboard_run'), '-o', str(out)]) == 0
    text = capsys.readouterr().out
    assert 'squeal_train' in text and 'ok' in text
    events = json.loads((out / 'events.json').read_text())
    assert events['level_reference'] == 'dB re 20 uPa'
    assert events['events'] and {'start_s', 'end_s', 'kind', 'frequency_hz', 'level_db', 'prominence_db',
                                 'harmonics_hz', 'matched_frequency_hz'} <= set(events['events'][0])
    assert (out / 'events.csv').read_text().startswith('start_s,end_s,kind')
    assert (out / 'report.png').stat().st_size > 30000
    with BagReader(out / 'result_bag') as bag:
        assert set(bag.topics) == {'/squeal/predicted_tones', '/squeal/detections', '/friction_modifier/request'}
        req = [m.message.data for m in bag.messages(['/friction_modifier/request'])]
        # the latch as the live detector node publishes it: False at start, then each request with its release
        assert req[0] is False and True in req
        assert req[1:] == [c.requested for c in analyze_bag(BAGS / 'onboard_run').request_changes]
        assert req[-1] is False   # every request released (or withdrawn) by the end of the recording
        tones = next(bag.messages(['/squeal/predicted_tones'])).message
        assert tones.layout.dim[0].label == 'tone'
        assert tones.layout.dim[1].label.split(',')[0] == 'frequency_hz'
    assert events['request_changes'] and [c['requested'] for c in events['request_changes']] == req[1:]
    assert set(events['events'][0]) == set(EVENT_KEYS)


def test_tones_heard_chains_a_glide_and_ranks_by_power():
    """The truth tables' tones: detection rows chained within 2 % are one tone (a Doppler glide
    460-482 Hz, 0.5 % steps), given as their median and ranked by summed power; rows outside the
    event's span plus 1 s, or without a frequency, are left out."""
    from squeal_ros.cli.report import tones_heard
    from squeal_ros.wire import DETECTION_COLUMNS

    def row(f, level):
        r = np.full(len(DETECTION_COLUMNS), np.nan)
        r[DETECTION_COLUMNS.index('frequency_hz')], r[DETECTION_COLUMNS.index('level_db')] = f, level
        return r

    glide = 460.0 * 1.005 ** np.arange(10)   # 460-481 Hz
    detections = [(1.0 + 0.05 * i, np.vstack([row(g, 70.0), row(2005.0 + i, 80.0), row(940.0, 60.0)]))
                  for i, g in enumerate(glide)]
    detections += [(0.2, np.vstack([row(3000.0, 99.0)])),            # before the span less 1 s
                   (1.2, np.vstack([row(np.nan, 99.0)])), (1.3, np.zeros((0, len(DETECTION_COLUMNS))))]
    tones = tones_heard(detections, 2.0, 3.0)
    assert tones == pytest.approx([float(np.median(2005.0 + np.arange(10))), float(np.median(glide)), 940.0])
    assert tones_heard(detections, 10.0, 11.0) == []


def _legends(monkeypatch, run) -> list[list[str]]:
    """The legend labels of the first axes (the spectrogram) of every figure saved while ``run()`` draws."""
    from matplotlib.figure import Figure
    saved: list[list[str]] = []
    original = Figure.savefig

    def savefig(self, *args, **kwargs):
        legend = self.axes[0].get_legend()
        saved.append([t.get_text() for t in legend.get_texts()] if legend else [])
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Figure, 'savefig', savefig)
    run()
    return saved


def test_the_pictures_legends_list_what_is_drawn(tmp_path, monkeypatch, capsys):
    # The wayside bag holds matched squeal, a struck bell, flanging, one request, predictions and no
    # unmatched squeal: the report's key lists those five and not the unmatched squeal it lacks.
    result = analyze_bag(BAGS / 'wayside_curve')
    kinds = {e.kind for e in result.events}
    assert kinds == {'squeal', 'struck', 'flanging'} and result.requests
    assert all(e.matched_frequency_hz for e in result.events if e.kind == 'squeal')
    from squeal_ros.cli.report import plot_report
    (report,) = _legends(monkeypatch, lambda: plot_report(result, tmp_path / 'r.png'))
    assert report == ['predicted tone (dotted: harmonic)', 'matched squeal', 'struck tone (bell)', 'flanging',
                      'friction-modifier request']
    # squeal-detect's picture of rolling noise alone, no prediction: no squeal, flanging, request or
    # predicted-tone entry (the peaks the tonal rules found, if any, only).
    from squeal_ros.cli import detect as detect_cli
    from squeal_ros.detection import synthetic as syn
    from squeal_ros.detection.wavio import write_wav
    wav = tmp_path / 'quiet.wav'
    write_wav(wav, syn.rolling_noise(3.0, 48000.0, 60.0, 4) / 0.05, 48000.0, bits=16)
    (quiet,) = _legends(monkeypatch, lambda: detect_cli.main([str(wav), '--plot', str(tmp_path / 'q.png')]))
    assert set(quiet) <= {'detected tone peaks'}
    capsys.readouterr()
