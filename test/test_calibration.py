"""Site calibration: a synthetic fleet whose wheels ring 2.5 % below the preset, learnt over trains."""
import math
from dataclasses import replace

import numpy as np
import pytest

from squeal_ros.detection import synthetic as syn
from squeal_ros.detection.doppler import source_frequency
from squeal_ros.detection.matching import MatchingConfig, PredictedTone, match_source, tones_from_rows
from squeal_ros.model.prediction import SquealPredictor
from squeal_ros.model.scenario import load_scenario
from squeal_ros.runtime.calibration import (
    MAX_OBSERVATIONS,
    RESOLUTION_HZ,
    RESOLUTION_REL,
    CalibrationLearner,
    apply_calibration,
    load_calibration,
    save_calibration,
)
from squeal_ros.validation import ParameterError
from squeal_ros.wire import PREDICTED_COLUMNS, mode_id, mode_label

V, R, D = 8.33, 100.0, 7.5
SHIFT = 0.975
#: Wheel-to-wheel scatter of the mode frequencies (relative, one standard deviation).
SCATTER = 0.001


def scaled(sc, factor):
    modes = tuple(replace(m, frequency_hz=m.frequency_hz * factor) for m in sc.wheel.modes)
    return replace(sc, wheel=replace(sc.wheel, modes=modes, _arrays={}))


def in_band(pred):
    return [t for t in pred.fundamentals if 400.0 <= t.frequency_hz <= 10000.0 and t.limit_cycle == 'stable cycle']


@pytest.fixture(scope='module')
def fleet():
    return make_fleet()


def make_fleet():
    """60 trains; each squeals at two modes of the real wheel (all modes 2.5 % below the preset)."""
    sc = load_scenario('metro_wheel')
    preset = SquealPredictor(sc).predict_for(V, R)
    true = {t.mode: t.frequency_hz for t in in_band(SquealPredictor(scaled(sc, SHIFT)).predict_for(V, R))}
    tones = tones_from_rows(PREDICTED_COLUMNS, preset.rows())
    labelled = [replace(t, label=p.mode) for t, p in zip(tones, preset.tones)]
    rng = np.random.default_rng(2026)
    learner = CalibrationLearner('metro_wheel')
    modes = sorted(true)
    for train in range(60):
        v = V * (1 + 0.03 * rng.standard_normal())
        for mode in rng.choice(modes, size=2, replace=False):
            f0 = true[mode] * (1 + SCATTER * rng.standard_normal())   # wheel-to-wheel scatter
            t0 = rng.uniform(-0.5, 0.5)
            t = np.arange(-2.0, 2.0, 0.05)
            f = syn.passby_received_frequency(t, f0, v, D, t0) + rng.normal(0.0, 1.0, t.size)
            src = source_frequency(t, f, 'wayside', V, D)
            assert src.method == 'glide'
            learner.observe(src.frequency_hz, labelled, train)
    return sc, preset, true, labelled, learner


def test_fleet_calibration_moves_the_lines_and_narrows_the_windows(fleet, tmp_path):
    sc, preset, true, labelled, learner = fleet
    cal = learner.calibration()
    assert cal.trains == 60
    applied = {m.mode: m for m in cal.modes if m.applied}
    assert set(applied) == set(true)
    for m in applied.values():
        assert m.matches >= 5 and m.trains >= 5
        # the robust estimate finds the 2.5 % shift (the crossing moves nearly as its mode)
        assert m.ratio == pytest.approx(SHIFT, abs=0.004)
        assert m.measured_frequency_hz == pytest.approx(true[m.mode], rel=0.003)
        assert 0.0 < m.spread < 0.006
        # the 90 % prediction interval t_0.95(n-1) s sqrt(1 + 1/n) (Student quantiles of tables) over the
        # half-width the matching accepts for the least likely rank, sqrt(2 ln 2.5)/2 of u, at least the
        # resolution of one source frequency at the mode's frequency
        t95 = {4: 2.1318, 5: 2.0150, 6: 1.9432, 7: 1.8946, 8: 1.8595, 9: 1.8331, 10: 1.8125, 11: 1.7959,
               12: 1.7823, 13: 1.7709, 14: 1.7613, 15: 1.7531, 16: 1.7459, 17: 1.7396, 18: 1.7341}
        interval = t95[m.matches - 1] * m.spread * math.sqrt(1 + 1 / m.matches)
        floor = math.sqrt((RESOLUTION_HZ / m.measured_frequency_hz) ** 2 + RESOLUTION_REL ** 2)
        assert m.uncertainty == pytest.approx(max(interval / (math.sqrt(2 * math.log(2.5)) / 2), floor), rel=1e-4)
    path = save_calibration(cal, tmp_path / 'site.yaml')
    back = load_calibration(path)
    assert [m.mode for m in back.modes] == [m.mode for m in cal.modes] and back.trains == 60
    assert back.mode('(4,0)').ratio == pytest.approx(cal.mode('(4,0)').ratio, abs=1e-6)
    calibrated = SquealPredictor(apply_calibration(sc, back)).predict_for(V, R)
    cal_tones = tones_from_rows(PREDICTED_COLUMNS, calibrated.rows())
    by_mode = {t.mode: t for t in in_band(calibrated)}
    for mode, f in true.items():
        # the predicted line moved onto the measured one; its uncertainty is the measured spread's
        assert by_mode[mode].frequency_hz == pytest.approx(f, rel=0.004)
        assert by_mode[mode].relative_uncertainty == pytest.approx(applied[mode].uncertainty, rel=1e-3)
        assert by_mode[mode].relative_uncertainty < 0.02
    cfg = MatchingConfig()
    rng = np.random.default_rng(7)
    # tones at the true frequencies (with the fleet's scatter): matched after, rarely before
    real = [true[m] * (1 + SCATTER * rng.standard_normal()) for m in sorted(true) for _ in range(10)]
    before = np.mean([match_source(f, None, labelled, cfg) is not None for f in real])
    after = np.mean([match_source(f, None, cal_tones, cfg) is not None for f in real])
    assert after >= 0.9 and before <= 0.5
    # random stationary tones 1-8 kHz, judged by frequency alone: far fewer matched after
    rand = rng.uniform(1000.0, 8000.0, 2000)
    r_before = np.mean([match_source(f, None, labelled, cfg) is not None for f in rand])
    r_after = np.mean([match_source(f, None, cal_tones, cfg) is not None for f in rand])
    assert r_before <= 0.2 and r_after <= 0.05 and r_after < 0.4 * r_before


def test_calibrated_window_matches_the_next_wheel_at_its_coverage():
    # Fleets of n wheels whose mode scatters normally by 0.3 % about 0.975 of a 3 kHz line (floor
    # 0.12 %, below the interval). By design the next wheel's tone is matched, by the matching itself,
    # in 90 % of the fleets when its tone is the least likely one and in about 97 % when it is the
    # most likely one. Measured over 1000 fleets (binomial standard error 1 %): less, because the
    # robust pick of the consistent matches trims the scatter's tails (the spread comes out ~0.87 of
    # the scatter at n = 10); the bounds below hold what is reached, and the old 3 x the spread's
    # upper bound (which matched > 99 %) would fail the upper ones.
    from squeal_ros.detection.matching import PredictedTone
    tones = [syn_tone(3000.0, '(5,0)')]
    rng = np.random.default_rng(12)
    cfg = MatchingConfig()
    rates = []
    for n in (10, 20):
        least, most, dropped = [], [], 0
        for _ in range(1000):
            lr = CalibrationLearner(max_spread=0.05)
            r = 0.975 * (1 + 0.003 * rng.standard_normal(n + 1))
            for i in range(n):
                lr.observe(3000.0 * r[i], tones, i)
            m = lr.calibration().mode('(5,0)')
            if not m.applied:
                dropped += 1   # the robust pick kept fewer than 5 (a chance cluster in the scatter)
                continue
            line = PredictedTone(3000.0 * m.ratio, relative_uncertainty=m.uncertainty, likelihood=1e-9, label='a')
            top = PredictedTone(9000.0, likelihood=1.0, label='b')   # the most likely tone, elsewhere
            least.append(match_source(3000.0 * r[n], None, [line, top], cfg) is not None)
            most.append(match_source(3000.0 * r[n], None, [replace(line, likelihood=1.0)], cfg) is not None)
        rates.append((n, float(np.mean(least)), float(np.mean(most)), dropped))
        assert dropped <= 10
        assert 0.81 <= np.mean(least) <= 0.93 and 0.89 <= np.mean(most) <= 0.985, rates


def test_glide_resolution_within_the_floor():
    # The floor of a calibrated window is the 95 % error of one glide source frequency from the
    # shortest track that shows the glide (2 d / V) with 1 Hz per-frame jitter: measured here.
    rng = np.random.default_rng(4)
    for f0 in (470.0, 2000.0, 6330.0):
        e = []
        for _ in range(200):
            t = np.arange(-D / V - 0.05, D / V + 0.05, 0.05)
            f = syn.passby_received_frequency(t, f0, V * (1 + 0.03 * rng.standard_normal()), D,
                                              rng.uniform(-0.3, 0.3)) + rng.normal(0.0, 1.0, t.size)
            src = source_frequency(t, f, 'wayside', V, D)
            if src.method == 'glide':
                e.append(abs(src.frequency_hz / f0 - 1.0))
        assert len(e) >= 190
        floor = math.hypot(RESOLUTION_HZ / f0, RESOLUTION_REL)
        q95 = float(np.quantile(e, 0.95))
        assert q95 <= floor and q95 >= 0.2 * floor   # covered, and not by a floor many times too wide


def test_learner_rules_and_evidence():
    tones = [syn_tone(2000.0, '(4,0)'), syn_tone(3000.0, '(5,0)'), syn_tone(4000.0, '(4,0)', harmonic_of=2000.0)]
    lr = CalibrationLearner('x')
    # beyond 5 % of every fundamental: never associated (the model keeps the last word)
    assert lr.observe(2000.0 * 0.94, tones, 1) is None
    # the harmonic is skipped: 4010 Hz is 0.25 % off it but 25 % off (5,0)
    assert lr.observe(4010.0, tones, 1) is None
    for i in range(4):
        assert lr.observe(2000.0 * (0.97 + 0.001 * (i % 2)), tones, i) == '(4,0)'
    m = lr.calibration().mode('(4,0)')
    assert not m.applied and '4 consistent matches' in m.note
    lr.observe(2000.0 * 0.9705, tones, 9)
    lr.observe(2000.0 * 0.96, tones, 10)    # an outlier: not consistent, not counted
    m = lr.calibration().mode('(4,0)')
    assert m.applied and m.matches == 5 and m.trains == 5
    assert m.ratio == pytest.approx(0.9705, abs=1e-9)
    # sample standard deviation of 0.970, 0.971, 0.970, 0.971, 0.9705 over their median
    assert m.spread == pytest.approx(np.std([0.970, 0.971, 0.970, 0.971, 0.9705], ddof=1) / 0.9705, rel=1e-6)
    assert lr.calibration().trains == 6   # trains 0-3, 9, 10
    # scattered associations are no wheel frequency
    lr2 = CalibrationLearner()
    for i, r in enumerate((0.955, 0.97, 0.985, 1.0, 1.015, 1.03, 1.045)):
        lr2.observe(3000.0 * r, tones, i)
    m2 = lr2.calibration().mode('(5,0)')
    assert not m2.applied and m2.matches < 5
    lr.reset()
    assert lr.calibration().modes == ()


def syn_tone(f, label, harmonic_of=None):
    from squeal_ros.detection.matching import PredictedTone
    return PredictedTone(f, harmonic_of_hz=harmonic_of, label=label)


def test_atomic_write_and_bad_files(tmp_path, monkeypatch):
    lr = CalibrationLearner('metro_wheel')
    tones = [syn_tone(2000.0, '(4,0)')]
    for i in range(6):
        lr.observe(1950.0 + i * 0.5, tones, i)
    path = tmp_path / 'cal.yaml'
    save_calibration(lr.calibration(), path)
    old = path.read_text()
    # a failure while replacing leaves the old file whole and no temporary file behind
    import os

    def boom(a, b):
        raise OSError('disk full')
    monkeypatch.setattr(os, 'replace', boom)
    with pytest.raises(OSError):
        save_calibration(replace(lr.calibration(), trains=99), path)
    monkeypatch.undo()
    assert path.read_text() == old and sorted(p.name for p in tmp_path.iterdir()) == ['cal.yaml']
    bad = tmp_path / 'bad.yaml'
    bad.write_text('site_calibration: 1\nmodes:\n  - {mode: "(4,0)", model_frequency_hz: 2000, '
                   'measured_frequency_hz: 1800, ratio: 0.9, spread: 0.001, matches: 9}\n')
    with pytest.raises(ParameterError, match=r'calibration\.modes\[0\]\.ratio'):
        load_calibration(bad)
    with pytest.raises(ParameterError, match='readable'):
        load_calibration(tmp_path / 'missing.yaml')


@pytest.mark.parametrize('edit,field', [
    ('applied: "no"', r'calibration\.modes\[0\]\.applied'),   # bool('no') is True: it applied the mode
    ('applied: 1', r'calibration\.modes\[0\]\.applied'),
    ('mode: 4', r'calibration\.modes\[0\]\.mode'),
])
def test_hand_edited_mode_fields_are_refused_by_name(tmp_path, edit, field):
    base = {'mode': '"(4,0)"', 'model_frequency_hz': '2000', 'measured_frequency_hz': '2001', 'ratio': '1.0005',
            'spread': '0.001', 'matches': '9', 'applied': 'true'}
    key, value = edit.split(': ')
    base[key] = value
    path = tmp_path / 'cal.yaml'
    path.write_text('site_calibration: 1\nmodes:\n  - {' + ', '.join(f'{k}: {v}' for k, v in base.items()) + '}\n')
    with pytest.raises(ParameterError, match=field):
        load_calibration(path)


def test_observations_that_are_no_list_are_refused_by_name(tmp_path):
    path = tmp_path / 'cal.yaml'
    path.write_text('site_calibration: 1\nmodes: []\nobservations: -1\n')   # TypeError before
    with pytest.raises(ParameterError, match=r'calibration\.observations = -1'):
        load_calibration(path)
    path.write_text('site_calibration: 1\nmodes: []\nobservations: []\n')
    assert load_calibration(path).modes == ()


def test_squeal_predict_with_calibration(tmp_path, capsys):
    import json

    from squeal_ros.cli.predict import main
    lr = CalibrationLearner('metro_wheel')
    base = SquealPredictor(load_scenario('metro_wheel')).predict_for(V, R)
    f40 = next(t.frequency_hz for t in base.fundamentals if t.mode == '(4,0)')
    for i in range(8):
        lr.observe(f40 * (0.98 + 0.0005 * (i % 3)), [syn_tone(f40, '(4,0)')], i)
    path = save_calibration(lr.calibration(), tmp_path / 'site.yaml')
    assert main(['metro_wheel', '--speed', str(V), '--radius', str(R), '--json', '--calibration', str(path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out['calibration']['applied_modes'] == ['(4,0)'] and out['calibration']['trains'] == 8
    t40 = next(t for t in out['tones'] if t['mode'] == '(4,0)' and t['harmonic_of'] is None)
    assert t40['frequency_hz'] == pytest.approx(f40 * 0.9805, rel=0.002)
    ratios = [0.98 + 0.0005 * (i % 3) for i in range(8)]
    interval = 1.8946 * np.std(ratios, ddof=1) / np.median(ratios) * math.sqrt(1 + 1 / 8) / 0.6769  # t_0.95(7)
    floor = math.hypot(RESOLUTION_HZ / (f40 * np.median(ratios)), RESOLUTION_REL)
    assert interval < floor   # eight nearly equal matches: the resolution of one estimate bounds the window
    assert t40['relative_uncertainty'] == pytest.approx(floor, rel=1e-3)
    assert all(math.isclose(t['relative_uncertainty'], 0.02) for t in out['tones'] if t['mode'] != '(4,0)')
    assert main(['metro_wheel', '--calibration', str(tmp_path / 'none.yaml')]) == 2
    assert 'calibration' in capsys.readouterr().err


def test_squeal_analyze_learns_the_calibration_over_a_set_of_recordings(tmp_path, capsys):
    # Five wayside recordings of trains whose (4,0) rings 2.5 % below the preset's line: each
    # squeal-analyze run adds its event; the fifth calibrates the mode.
    from squeal_ros.cli.analyze import main as analyze
    from squeal_ros.detection.wavio import write_wav
    base = SquealPredictor(load_scenario('metro_wheel')).predict_for(V, R)
    f40 = next(t.frequency_hz for t in base.fundamentals if t.mode == '(4,0)')
    fs = 24000.0
    cal_path = tmp_path / 'site.yaml'
    for k in range(5):
        f0 = f40 * SHIFT * (1 + 0.0005 * (k - 2))
        x = syn.doppler_passby(6.0, fs, f0, 85.0, V, D, 3.0) + syn.rolling_noise(6.0, fs, 60.0, 40 + k)
        wav = tmp_path / f'train{k}.wav'
        write_wav(wav, x / 20.0 * 32767.0, fs, bits=16)
        assert analyze([str(wav), '-o', str(tmp_path / f'out{k}'), '--speed', str(V), '--radius', str(R),
                        '--sensitivity', str(20.0 / 32767.0), '--calibration', str(cal_path)]) == 0
        cal = load_calibration(cal_path)
        assert cal.trains == k + 1
        m = cal.mode('(4,0)')
        assert m.matches == k + 1 and m.applied == (k == 4)
    out = capsys.readouterr().out
    assert '1 modes calibrated ((4,0))' in out
    assert m.ratio == pytest.approx(SHIFT, abs=0.002) and len(cal.observations) == 5
    moved = SquealPredictor(apply_calibration(load_scenario('metro_wheel'), cal)).predict_for(V, R)
    t40 = next(t for t in moved.fundamentals if t.mode == '(4,0)')
    assert t40.frequency_hz == pytest.approx(f40 * SHIFT, rel=0.002)


def test_learner_keeps_the_latest_observations_and_resumes_as_it_was(tmp_path):
    # A long-running detector node: 700 events of one mode of a wheel 1 % low. Only the latest
    # MAX_OBSERVATIONS are kept (bounded memory and clustering), live as after a restart from the file.
    tone = [PredictedTone(2000.0, label='(4,0)')]
    learner = CalibrationLearner('metro_wheel')
    for i in range(700):
        learner.observe(2000.0 * 0.99 * (1 + 1e-4 * ((i % 7) - 3)), tone, i // 2)
    cal = learner.calibration()
    m = cal.mode('(4,0)')
    assert MAX_OBSERVATIONS == 500 and m.matches == 500 and len(cal.observations) == 500
    assert m.ratio == pytest.approx(0.99, abs=1e-4) and m.applied and m.trains == 250
    resumed = CalibrationLearner.from_calibration(load_calibration(save_calibration(cal, tmp_path / 's.yaml')))
    back = resumed.calibration().mode('(4,0)')
    assert (back.matches, back.trains, back.applied) == (m.matches, m.trains, m.applied)
    assert back.ratio == pytest.approx(m.ratio, abs=1e-6) and back.spread == pytest.approx(m.spread, rel=1e-4)


def test_mode_ids_on_the_wire_round_trip_the_labels():
    labels = ['(4,0)', '(0,0)', '(12,3)', '(2,R)', '(6,C)', 'rigid@180Hz']
    ids = [mode_id(label) for label in labels]
    assert ids == [10400.0, 10000.0, 11203.0, 20200.0, 30600.0, 40180.0]
    assert [mode_label(i) for i in ids] == labels
    assert math.isnan(mode_id('track')) and mode_label(math.nan) == '' and mode_label(20201.0) == ''
    # every mode of the preset crosses the table with its label
    pred = SquealPredictor(load_scenario('metro_wheel')).compute(V, R)
    tones = tones_from_rows(PREDICTED_COLUMNS, pred.rows())
    assert [t.label for t in tones] == [t.mode for t in pred.tones]
    assert all(t.calibration_ratio == 1.0 for t in tones)


@pytest.mark.parametrize('matches', [0, 2, 3, 5, 12, 40, 400])
def test_uncertainty_quantile_is_scipy_stats_students_t(matches):
    """The t quantile comes from scipy.special.stdtrit (scipy.stats is not imported at run time)."""
    from scipy.stats import t as student

    from squeal_ros.runtime.calibration import ACCEPTANCE, COVERAGE, ModeCalibration, resolution_floor

    m = ModeCalibration('(4,0)', 2000.0, 1950.0, 0.975, 0.004, matches, 6, True)
    n = max(matches, 2)
    interval = float(student.ppf(0.5 * (1.0 + COVERAGE), n - 1)) * 0.004 * math.sqrt(1.0 + 1.0 / n)
    assert interval / ACCEPTANCE > 5.0 * resolution_floor(1950.0)   # the quantile, not the floor, is compared
    assert m.uncertainty == pytest.approx(interval / ACCEPTANCE, rel=1e-14)
