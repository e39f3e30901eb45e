"""Pass-by summary through both command-line tools: one file, one set of numbers; float files; bag audio to WAV."""
import csv
import gc
import json
import math
from pathlib import Path

import numpy as np
import pytest

from squeal_ros.acoustics import P_REF_PA, a_weighting_db
from squeal_ros.cli import analyze, detect
from squeal_ros.detection import synthetic as syn
from squeal_ros.detection.wavio import read_wav, write_wav

FS = 24000.0
BAGS = Path(__file__).resolve().parents[1] / 'bags'


@pytest.fixture(scope='module')
def recording(tmp_path_factory):
    d = tmp_path_factory.mktemp('passby')
    x = (syn.tone(8.0, FS, 2010.0, 84.0, start_s=1.0, end_s=6.0) + syn.rolling_noise(8.0, FS, 68.0, 4)
         + syn.flanging_noise(8.0, FS, 80.0, 5, start_s=6.5, end_s=7.5))
    sens = 20.0 / 8388607   # 24-bit full scale is 20 Pa peak
    wav = d / 'passby.wav'
    write_wav(wav, x / sens, FS, bits=24)
    pa = d / 'pa_float.wav'   # pressure in Pa as float: peaks beyond 1.0
    write_wav(pa, 3.0 * x, FS, bits=32, format='float')
    return d, x, sens, wav, pa


def detect_json(capsys, argv):
    assert detect.main(argv + ['--json']) == 0
    return json.loads(capsys.readouterr().out)


def analyze_json(capsys, argv, out):
    assert analyze.main(argv + ['-o', str(out)]) == 0
    text = capsys.readouterr().out
    return json.loads((out / 'events.json').read_text()), text


@pytest.mark.parametrize('calibrated', [True, False])
def test_same_wav_same_numbers_in_both_tools(capsys, recording, tmp_path, calibrated):
    _, x, sens, wav, _ = recording
    extra = ['--sensitivity', str(sens)] if calibrated else []
    det = detect_json(capsys, [str(wav)] + extra)
    ana, text = analyze_json(capsys, [str(wav)] + extra, tmp_path / 'out')
    ref = 'dB re 20 uPa' if calibrated else 'dBFS'
    assert det['level_reference'] == ana['level_reference'] == ref
    assert det['summary']['level_reference'] == ana['summary']['level_reference'] == ref
    a, b = det['summary'], ana['summary']
    for key in ('laeq_db', 'lafmax_db', 'lcpeak_db', 'third_octave_leq_db', 'squeal_duration_s',
                'flanging_duration_s', 'tones', 'events'):
        assert a[key] == b[key], key
    assert [(e['start_s'], e['frequency_hz'], e['level_db'], e['lafmax_db'], e['band_hz']) for e in det['events']] \
        == [(e['start_s'], e['frequency_hz'], e['level_db'], e['lafmax_db'], e['band_hz']) for e in ana['events']]
    # independent: LAeq of the whole record from the A-weighted FFT of the pressure
    p = np.fft.rfft(x)
    f = np.fft.rfftfreq(x.size, 1 / FS)
    with np.errstate(divide='ignore'):
        g = 10 ** (a_weighting_db(f) / 10)
    g[0] = 0.0
    laeq = 10 * math.log10(np.sum(np.abs(p) ** 2 * g) * 2 / x.size**2 / P_REF_PA**2)
    if not calibrated:   # dBFS: 0 dBFS is a sine of 20 Pa peak here, i.e. 20 lg(20 / sqrt 2 / 20 uPa) dB re 20 uPa
        laeq -= 20 * math.log10(20.0 / math.sqrt(2) / P_REF_PA)
    assert a['laeq_db'] == pytest.approx(laeq, abs=0.1)
    squeal = [e for e in a['events'] if e['kind'] == 'squeal' and abs(e['frequency_hz'] - 2010) < 20]
    assert squeal and squeal[0]['band_hz'] == 2000.0
    assert a['squeal_duration_s'] == pytest.approx(5.0, abs=0.3)
    assert a['tones'][0]['frequency_hz'] == pytest.approx(2010.0, abs=2.0)
    assert ref in text   # the printout names the reference


@pytest.mark.parametrize('fmt,subtype,suffix', [('OGG', 'VORBIS', '.ogg'), ('MP3', 'MPEG_LAYER_III', '.mp3')])
def test_a_lossy_file_gives_the_same_numbers_in_both_tools(capsys, recording, tmp_path, fmt, subtype, suffix):
    """squeal-analyze takes an Ogg or MP3 file as an audio file (by its suffix; the reader checks its
    content) and gives squeal-detect's numbers; the coder keeps the 2010 Hz squeal and its level."""
    import soundfile
    _, x, _, _, _ = recording
    path = tmp_path / f'passby{suffix}'
    soundfile.write(path, x / (4.0 * np.max(np.abs(x))), int(FS), format=fmt, subtype=subtype)
    det = detect_json(capsys, [str(path)])
    ana, _ = analyze_json(capsys, [str(path)], tmp_path / 'out')
    assert det['level_reference'] == ana['level_reference'] == 'dBFS'
    for key in ('laeq_db', 'lafmax_db', 'lcpeak_db', 'third_octave_leq_db', 'squeal_duration_s', 'tones'):
        assert det['summary'][key] == ana['summary'][key], key
    ref = detect_json(capsys, [str(recording[3])])   # the 24-bit original, dBFS
    # The file was written 20 lg(4 max|x| / (20 Pa)) dB away from the original's full scale
    shift = 20 * math.log10(20.0 / (4.0 * np.max(np.abs(x))))
    assert det['summary']['laeq_db'] == pytest.approx(ref['summary']['laeq_db'] + shift, abs=0.2)
    tone = next(e for e in det['events'] if e['kind'] == 'squeal')
    ref_tone = next(e for e in ref['events'] if e['kind'] == 'squeal')
    assert tone['frequency_hz'] == pytest.approx(ref_tone['frequency_hz'], abs=1.0)
    assert tone['level_db'] == pytest.approx(ref_tone['level_db'] + shift, abs=0.3)


def test_csv_outputs_carry_the_reference(capsys, recording, tmp_path):
    _, _, sens, wav, _ = recording
    out_csv = tmp_path / 'sum.csv'
    assert detect.main([str(wav), '--sensitivity', str(sens), '--csv', str(out_csv)]) == 0
    text = capsys.readouterr().out
    assert 'pass-by summary' in text and 'LAFmax' in text and 'dB re 20 uPa' in text
    rows = list(csv.DictReader(out_csv.open()))
    assert len(rows) == 1 and rows[0]['level_reference'] == 'dB re 20 uPa' and float(rows[0]['laeq_db']) > 60
    ev = list(csv.DictReader((tmp_path / 'sum_events.csv').open()))
    assert ev and all(r['level_reference'] == 'dB re 20 uPa' for r in ev) and ev[0]['lafmax_db']
    out = tmp_path / 'ana'
    assert analyze.main([str(wav), '--sensitivity', str(sens), '-o', str(out), '--csv', str(tmp_path / 'a.csv')]) == 0
    capsys.readouterr()
    assert gc.get_freeze_count() == 0   # an in-process call hands its frozen objects back to the collector
    a_rows = list(csv.DictReader((tmp_path / 'a.csv').open()))
    assert a_rows == list(csv.DictReader((out / 'summary.csv').open()))
    assert a_rows[0]['laeq_db'] == rows[0]['laeq_db'] and a_rows[0]['Leq_2000Hz'] == rows[0]['Leq_2000Hz']
    assert 'lafmax_db' in (out / 'events.csv').read_text().splitlines()[0]


def test_float_wav_in_pa_is_not_clipped_at_one(capsys, recording):
    _, x, _, _, pa = recording
    assert np.max(np.abs(read_wav(pa).samples)) > 1.0
    out = detect_json(capsys, [str(pa), '--sensitivity', '1'])
    assert not [i for i in out['input_issues'] if i['kind'] == 'clipping']
    assert out['full_scale'] is None
    tone = [e for e in out['events'] if e['kind'] == 'squeal'][0]
    assert tone['level_db'] == pytest.approx(84.0 + 20 * math.log10(3.0), abs=0.5)
    clipped = detect_json(capsys, [str(pa), '--sensitivity', '1', '--full-scale', '1.0'])
    assert [i for i in clipped['input_issues'] if i['kind'] == 'clipping']
    # Uncalibrated: dBFS re 1.0, the float file read as it is (a 3-Pa-scaled tone reads above 0 dBFS at its peak).
    fs_out = detect_json(capsys, [str(pa)])
    assert fs_out['level_reference'] == 'dBFS' and not fs_out['input_issues']


def test_bad_full_scale_and_wav_arguments_exit_2(capsys, recording, tmp_path):
    _, _, _, wav, _ = recording
    assert detect.main([str(wav), '--full-scale', '0']) == 2
    assert '--full-scale' in capsys.readouterr().err
    assert analyze.main([str(wav), '--wav', str(tmp_path / 'x.wav')]) == 2
    assert '--wav' in capsys.readouterr().err
    assert analyze.main([str(wav)]) == 2
    assert '-o/--output' in capsys.readouterr().err


def test_bag_audio_to_wav_round_trip(capsys, tmp_path):
    from squeal_ros.bags.reader import BagReader
    bag = BAGS / 'onboard_run'
    out = tmp_path / 'onboard.wav'
    assert analyze.main([str(bag), '--wav', str(out)]) == 0
    assert 'written' in capsys.readouterr().out
    with BagReader(bag) as reader:
        x = np.concatenate([np.asarray(m.message.data, np.float32) for m in reader.messages(['/mic/audio'])])
    wav = read_wav(out)
    assert (wav.format, wav.bits, wav.sample_rate_hz) == ('float', 32, 24000.0)
    np.testing.assert_array_equal(wav.samples, x.astype(np.float64))
    # with -o the analysis writes the same file while it runs, and the WAV analysed again gives the
    # bag's levels (bag audio is Pa: --sensitivity 1)
    out2 = tmp_path / 'during.wav'
    assert analyze.main([str(bag), '-o', str(tmp_path / 'res'), '--wav', str(out2)]) == 0
    capsys.readouterr()
    assert out2.read_bytes() == out.read_bytes()
    from_bag = json.loads((tmp_path / 'res' / 'events.json').read_text())['summary']
    from_wav = detect_json(capsys, [str(out2), '--sensitivity', '1'])['summary']
    for key in ('laeq_db', 'lafmax_db', 'lcpeak_db', 'third_octave_leq_db'):
        assert from_bag[key] == from_wav[key], key


def test_bag_summaries_per_train_and_report_panels(monkeypatch, tmp_path, recording):
    """Wayside bag: one summary per train of the ground truth; the report has a speed panel for the bag
    and none for a WAV without speed, and its events table stays inside its axes."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib.figure import Figure

    from squeal_ros.cli.report import plot_report
    from squeal_ros.runtime.analysis import AnalysisConfig, analyze_bag, analyze_wav

    res = analyze_bag(BAGS / 'wayside_curve')
    trains = [t for t in res.truth['events'] if t['kind'] in ('squeal_train', 'quiet_train')]
    assert len(res.summaries) == 1 + len(trains) == 5
    for s, t in zip(res.summaries[1:], trains):
        assert s.start_s == pytest.approx(t['start_s'], abs=0.01) and s.level_reference == 'dB re 20 uPa'
        if t['kind'] == 'squeal_train':
            assert s.squeal_share > 0.5 and abs(s.tones[0]['frequency_hz'] - 2010) < 60
        else:
            assert s.squeal_duration_s == 0.0 and s.tones == ()
    # LAeq of the file from the trains and the rest: energy adds up (independent of the summary code)
    whole = res.summaries[0]
    assert whole.laeq_db > max(s.laeq_db + 10 * math.log10(s.duration_s / whole.duration_s) for s in res.summaries[1:])
    assert len(res.event_levels) == len(res.events)
    figs = []
    monkeypatch.setattr(Figure, 'savefig', lambda self, *a, **k: figs.append(self))
    plot_report(res, tmp_path / 'bag.png')
    wav_res = analyze_wav(recording[3], AnalysisConfig(sensitivity_pa_per_unit=recording[2]))
    plot_report(wav_res, tmp_path / 'wav.png')
    bag_fig, wav_fig = figs
    labels = [[ax.get_ylabel() for ax in f.axes] for f in (bag_fig, wav_fig)]
    assert 'speed [m/s]' in labels[0] and 'speed [m/s]' not in labels[1]
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    for f in figs:
        canvas = FigureCanvasAgg(f)   # closed figures lose their canvas
        canvas.draw()
        for ax in f.axes:
            for tb in ax.tables:
                box = tb.get_window_extent(canvas.get_renderer())
                assert box.x0 >= 0 and box.y0 >= 0 and box.x1 <= f.bbox.x1 and box.y1 <= f.bbox.y1
