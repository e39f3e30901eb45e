"""Matching with predicted tones: Doppler tolerance against the kinematics, harmonics, JSON."""
import json

import numpy as np
import pytest
from squeal_run import run_squeal

from squeal_ros.acoustics import SPEED_OF_SOUND_M_S
from squeal_ros.detection import synthetic as syn
from squeal_ros.detection.matching import (
    WINDOW_CONFIDENCE,
    MatchingConfig,
    PredictedTone,
    doppler_band_hz,
    load_predicted_tones,
    match_frequency,
    match_source,
)
from squeal_ros.validation import ParameterError

C = SPEED_OF_SOUND_M_S


def test_doppler_band_formula_and_kinematic_limits():
    lo, hi = doppler_band_hz(1000.0, 20.0, 0.03)
    assert lo == pytest.approx(970.0 / (1 + 20.0 / C), rel=1e-12)
    assert hi == pytest.approx(1030.0 / (1 - 20.0 / C), rel=1e-12)
    # with u = 0 the band is exactly the range of frequencies a pass-by produces
    lo0, hi0 = doppler_band_hz(1856.0, 25.0, 0.0)
    t = np.linspace(-60.0, 60.0, 2001)
    f = syn.passby_received_frequency(t, 1856.0, 25.0, 6.0, 0.0)
    assert f.min() == pytest.approx(lo0, rel=1e-4) and f.max() == pytest.approx(hi0, rel=1e-4)
    assert np.all((f >= lo0) & (f <= hi0))
    assert doppler_band_hz(1000.0, 20.0, 0.03, 'onboard') == pytest.approx((970.0, 1030.0))


def test_match_needs_the_doppler_term_for_an_approaching_source():
    tone = PredictedTone(2000.0, spl_db=90.0, label='0L5')
    v = 30.0
    f_meas = 2000.0 / (1 - v / C) * 0.999  # approaching, 8.7 % up, beyond the 3 % model tolerance
    cfg = MatchingConfig(relative_uncertainty=0.03)
    m = match_frequency(f_meas, 93.5, [tone], v, cfg)
    assert m is not None and m.tone is tone and m.harmonic == 1
    assert m.frequency_error_hz == pytest.approx(f_meas - 2000.0)
    assert m.relative_error == pytest.approx(f_meas / 2000.0 - 1.0)
    assert m.level_difference_db == pytest.approx(3.5)
    assert match_frequency(f_meas, 93.5, [tone], 0.0, cfg) is None
    assert match_frequency(f_meas, 93.5, [tone], v, MatchingConfig(mounting='onboard')) is None
    # onboard: the 2 % default uncertainty only
    assert match_frequency(2030.0, None, [tone], 0.0, MatchingConfig(mounting='onboard')) is not None
    assert match_frequency(2050.0, None, [tone], 0.0, MatchingConfig(mounting='onboard')) is None


def test_harmonics_only_with_their_fundamental():
    fund = PredictedTone(1100.0, spl_db=85.0, label='0L3')
    # an isolated tone at 2 f_p is matched as a fundamental only: no match
    assert match_frequency(2203.0, 70.0, [fund], 0.0, MatchingConfig()) is None
    # with a simultaneous tone at f/2 that matches the fundamental, it is the second harmonic
    m2 = match_frequency(2203.0, 70.0, [fund], 0.0, MatchingConfig(), simultaneous_hz=[1101.5])
    assert m2.harmonic == 2 and m2.predicted_frequency_hz == 2200.0 and m2.level_difference_db is None
    # a simultaneous tone not at f/2 (1 % tolerance), or not matching the fundamental, does not count
    assert match_frequency(2203.0, 70.0, [fund], 0.0, MatchingConfig(), simultaneous_hz=[1080.0]) is None
    assert match_source(2203.0, 70.0, [PredictedTone(1040.0)], MatchingConfig(), [1101.5]) is None
    assert match_frequency(2203.0, 70.0, [fund], 0.0, MatchingConfig(max_harmonic=1), simultaneous_hz=[1101.5]) is None
    explicit = PredictedTone(2200.0, spl_db=72.0, harmonic_of_hz=1100.0, label='0L3 k=2')
    assert match_frequency(2203.0, 70.0, [fund, explicit], 0.0, MatchingConfig()) is None
    m = match_frequency(2203.0, 70.0, [fund, explicit], 0.0, MatchingConfig(), simultaneous_hz=[1101.5])
    assert m.tone is explicit and m.harmonic == 1 and m.level_difference_db == pytest.approx(-2.0)
    # the most confident of two candidates wins
    other = PredictedTone(2260.0)
    assert match_frequency(2250.0, None, [fund, other], 0.0, MatchingConfig(), [1125.0]).tone is other


def test_confidence_from_error_rank_and_method():
    # confidence = exp(-z^2/2) (1 + p/p_max)/2 m, z = error / (u/2)
    top = PredictedTone(2000.0, rank=1, likelihood=0.6, relative_uncertainty=0.02)
    low = PredictedTone(3000.0, rank=5, likelihood=0.06, relative_uncertainty=0.01)
    tones = [top, low]
    m = match_source(2010.0, None, tones, MatchingConfig())
    assert m.tone is top and m.rank == 1 and m.method == 'source'
    assert m.confidence == pytest.approx(np.exp(-0.5 * 0.5 ** 2), rel=1e-12)
    assert m.frequency_error_percent == pytest.approx(0.5)
    m = match_source(3000.0 * 1.003, None, tones, MatchingConfig())
    assert m.confidence == pytest.approx(np.exp(-0.5 * 0.6 ** 2) * 0.5 * (1 + 0.1), rel=1e-12)
    # beyond the tone's own 1 % (the config's 2 % does not apply to a tone with its own)
    assert match_source(3000.0 * 1.015, None, tones, MatchingConfig()) is None
    # below min_confidence: no match
    assert match_source(3000.0 * 1.008, None, tones, MatchingConfig(min_confidence=0.2)) is None
    # the Doppler window: no error inside the Doppler interval, factor WINDOW_CONFIDENCE
    v = 8.33
    m = match_frequency(2000.0 / (1 - v / C), None, tones, v, MatchingConfig())
    assert m.method == 'doppler_window' and m.confidence == pytest.approx(WINDOW_CONFIDENCE, rel=1e-12)
    f = 2000.0 / (1 - v / C) + 0.01 * 2000.0
    m = match_frequency(f, None, tones, v, MatchingConfig())
    assert m.confidence == pytest.approx(WINDOW_CONFIDENCE * np.exp(-0.5), rel=1e-9)


def test_load_predicted_tones_from_squeal_predict_json(tmp_path):
    data = {'operating_point': {'speed_m_s': 8.3}, 'tones': [
        {'frequency_hz': 1856.0, 'mode': '0L4', 'loop_gain': 1.3, 'growth_rate_per_s': 4.0,
         'slip_velocity_m_s': 0.05, 'contact_force_n': 51000.0, 'lw_db': 118.0, 'spl_db': 96.0,
         'spl_dba': 96.2, 'harmonic_of': None},
        {'frequency_hz': 3712.0, 'mode': '0L4', 'lw_db': 100.0, 'spl_db': 78.0, 'harmonic_of': 1856.0}]}
    path = tmp_path / 'tones.json'
    path.write_text(json.dumps(data))
    tones = load_predicted_tones(path)
    assert tones == load_predicted_tones(data) == load_predicted_tones(data['tones'])
    assert tones[0] == PredictedTone(1856.0, 96.0, 118.0, None, '0L4')
    assert tones[1].harmonic_of_hz == 1856.0
    bad = {'tones': [{'frequency_hz': 1000.0}, {'mode': 'x'}]}
    with pytest.raises(ParameterError, match=r'predicted\.tones\[1\]\.frequency_hz'):
        load_predicted_tones(bad)
    with pytest.raises(ParameterError, match='frequency_hz'):
        load_predicted_tones({'tones': [{'frequency_hz': -5.0}]})
    (tmp_path / 'bad.json').write_text('{not json')
    with pytest.raises(ParameterError, match='predicted'):
        load_predicted_tones(tmp_path / 'bad.json')
    with pytest.raises(ParameterError, match='readable'):
        load_predicted_tones(tmp_path / 'missing.json')
    with pytest.raises(ParameterError, match='mounting'):
        MatchingConfig(mounting='roof')


# ----------------------------------------------------------------------------
# Source frequency from the glide (detection/doppler.py)

@pytest.mark.parametrize('f0', [470.0, 2010.0, 6330.0])
@pytest.mark.parametrize('window', [(-3.0, 3.0), (-1.2, 2.0), (-0.5, 2.5)])
def test_glide_gives_the_source_frequency_and_speed(f0, window):
    from squeal_ros.detection.doppler import source_frequency
    v, d = 8.33, 7.5
    rng = np.random.default_rng(int(f0))
    t = np.arange(window[0], window[1], 0.05)
    # exact retarded-time kinematics, 1 Hz frequency noise of the tracker
    f = syn.passby_received_frequency(t, f0, v, d, 0.0) + rng.normal(0.0, 1.0, t.size)
    s = source_frequency(t, f, 'wayside', v, d)
    assert s.method == 'glide' and s.note == ''
    assert s.frequency_hz == pytest.approx(f0, rel=0.003)
    # f_s is the harmonic mean of the fitted approach and recession frequencies; they imply V
    assert s.frequency_hz == pytest.approx(2 * s.approach_hz * s.recession_hz / (s.approach_hz + s.recession_hz))
    assert s.approach_hz == pytest.approx(f0 / (1 - v / C), rel=0.004)
    assert s.implied_speed_m_s == pytest.approx(v, rel=0.1)
    assert s.pass_time_s == pytest.approx(0.0, abs=0.1)


def test_short_track_stationary_tone_and_onboard():
    from squeal_ros.detection.doppler import glide_duration_s, source_frequency
    v, d = 8.33, 7.5
    assert glide_duration_s(v, d) == pytest.approx(2 * d / v)
    # shorter than 2 d / V: the glide cannot be resolved, and the event says so
    t = np.arange(0.0, 1.5, 0.05)
    s = source_frequency(t, syn.passby_received_frequency(t, 2000.0, v, d, 0.7), 'wayside', v, d)
    assert s.method == 'doppler_window' and 'shorter' in s.note
    # only the recession: no pass time in the track
    t = np.arange(0.5, 3.5, 0.05)
    s = source_frequency(t, syn.passby_received_frequency(t, 2000.0, v, d, 0.0), 'wayside', v, d)
    assert s.method == 'doppler_window' and 'pass time' in s.note
    # a wheel still 30-15 m away: its approach frequency changes by 0.2 % over 1.8 s (less than a
    # fifth of V/c): it cannot be told from a stationary source yet
    t = np.arange(-3.6, -1.7, 0.05)
    s = source_frequency(t, syn.passby_received_frequency(t, 2000.0, v, d, 0.0), 'wayside', v, d)
    assert s.method == 'doppler_window' and 'distant wheel or a stationary source' in s.note
    # a steady tone while a wheel would have crossed +-30 m (7.2 s at 8.33 m/s): a stationary
    # source (a bell), never a wheel
    t = np.arange(0.0, 7.5, 0.05)
    f = 3190.0 + np.random.default_rng(3).normal(0.0, 1.0, t.size)
    s = source_frequency(t, f, 'wayside', v, d)
    assert s.method == 'stationary' and 'stationary source' in s.note
    assert s.frequency_hz == pytest.approx(3190.0, abs=1.0) and abs(s.implied_speed_m_s) < 0.2
    assert source_frequency(t[:130], f[:130], 'wayside', v, d).method == 'doppler_window'   # 6.5 s
    s = source_frequency(t, f, 'wayside', 0.0, d)
    assert s.method == 'glide' and 'speed unknown' in s.note
    assert source_frequency(t, f, 'onboard', v, d, peak_frequency_hz=3191.0).frequency_hz == 3191.0
    with pytest.raises(ParameterError, match='track'):
        source_frequency([0.0, 1.0], [1.0], 'wayside', v, d)


def test_bell_near_predicted_metro_tones_never_matched_at_the_wayside():
    # The level-crossing bell (partials 1520, 2470, 3190, 4060 Hz) against the metro prediction at
    # 8.33 m/s in 100 m: 3190 Hz lies in the old window of (5,0) at 3061 Hz and 4060 Hz within 0.3 %
    # of (4,1) at 4051 Hz. The partials ring steadily for 9 s while the train passes: stationary
    # sources once a wheel would have crossed +-30 m (7.2 s); before that, through the Doppler
    # window, the least likely (4,1) scores 0.35, below the decision's 0.4.
    from squeal_ros.detection.matching import tones_from_rows
    from squeal_ros.model.prediction import SquealPredictor
    from squeal_ros.model.scenario import load_scenario
    from squeal_ros.wire import PREDICTED_COLUMNS
    pred = SquealPredictor(load_scenario('metro_wheel')).predict_for(8.33, 100.0)
    tones = tones_from_rows(PREDICTED_COLUMNS, pred.rows())
    assert any(abs(t.frequency_hz / 4060.0 - 1) < 0.01 for t in tones)
    fs = 48000.0
    x = syn.warning_bell(10.0, fs, 85.0, start_s=0.5, end_s=9.5) + syn.rolling_noise(10.0, fs, 70.0, 8)
    squeal, requests = run_squeal(x, tones, 8.33)
    assert squeal, 'the bell partials are tonal'
    heard = [f for e in squeal for f in (e.frequency_hz, *e.partner_tones_hz, *e.harmonics_hz)]
    assert any(abs(f - 4060.0) < 3.0 for f in heard) and any(abs(f - 3190.0) < 3.0 for f in heard)
    assert all(e.matched_frequency_hz is None and e.source_method == 'stationary' for e in squeal)
    assert requests == []


def test_loud_second_harmonic_matches_only_with_its_fundamental_heard():
    # Onboard: a squeal whose 2nd harmonic is 6 dB above its fundamental (the episode's dominant tone
    # is then 2 f0, the fundamental a partner tone): matched as harmonic 2 of the predicted f0.
    # The same 2 f0 alone is an isolated tone: matched as a fundamental only, so not at all.
    from squeal_ros.detection.detector import Detector, DetectorConfig
    fs, f0 = 48000.0, 1170.0
    cfg = DetectorConfig(matching=MatchingConfig(mounting='onboard'))

    def events(x):
        det = Detector(cfg)
        det.set_predicted([PredictedTone(f0, 85.0, label='(3,0)', rank=1, likelihood=1.0)])
        out = []
        for i in range(0, x.size, 4800):
            out += det.push(x[i:i + 4800]).events
        return [e for e in out + list(det.finish().events) if e.kind == 'squeal']

    noise = syn.rolling_noise(4.0, fs, 60.0, 5)
    both = syn.harmonic_tone(4.0, fs, f0, 80.0, (0.0, 6.0), start_s=1.0, end_s=3.0) + noise
    ev = events(both)
    assert len(ev) == 1 and ev[0].frequency_hz == pytest.approx(2 * f0, abs=2.0)
    assert ev[0].matched_harmonic == 2 and ev[0].matched_frequency_hz == pytest.approx(2 * f0)
    alone = syn.tone(4.0, fs, 2 * f0, 86.0, start_s=1.0, end_s=3.0) + noise
    ev = events(alone)
    assert len(ev) == 1 and ev[0].matched_frequency_hz is None


def test_passby_squeal_at_a_predicted_mode_requests_the_friction_modifier():
    # A wheel squealing at the metro (4,0), 0.5 % above its predicted line, heard from 33 m before
    # to 33 m after the pass (8.33 m/s, 7.5 m): its approach is nearly flat (a distant wheel), which
    # must not be taken for a stationary source; the request comes after 2 s of matched squeal.
    from squeal_ros.detection.matching import tones_from_rows
    from squeal_ros.model.prediction import SquealPredictor
    from squeal_ros.model.scenario import load_scenario
    from squeal_ros.wire import PREDICTED_COLUMNS
    pred = SquealPredictor(load_scenario('metro_wheel')).predict_for(8.33, 100.0)
    f40 = next(t.frequency_hz for t in pred.fundamentals if t.mode == '(4,0)')
    fs = 48000.0
    x = syn.doppler_passby(8.0, fs, f40 * 1.005, 85.0, 8.33, 7.5, 4.0) + syn.rolling_noise(8.0, fs, 70.0, 1)
    events, requests = run_squeal(x, tones_from_rows(PREDICTED_COLUMNS, pred.rows()), 8.33)
    assert len(requests) == 1 and requests[0].fields['matched_frequency_hz'] == pytest.approx(f40, abs=1e-3)
    e = max(events, key=lambda e: e.duration_s)
    assert e.source_method == 'glide' and e.matched_frequency_hz == pytest.approx(f40)
    assert e.frequency_error_percent == pytest.approx(0.5, abs=0.05)


def _run(x, tones, speed=8.33, mounting='wayside'):
    return run_squeal(x, tones, speed, mounting)


def _metro_tones():
    from dataclasses import replace

    from squeal_ros.detection.matching import tones_from_rows
    from squeal_ros.model.prediction import SquealPredictor
    from squeal_ros.model.scenario import load_scenario
    from squeal_ros.wire import PREDICTED_COLUMNS
    pred = SquealPredictor(load_scenario('metro_wheel')).predict_for(8.33, 100.0)
    tones = tuple(replace(t, label=p.mode) for t, p in zip(tones_from_rows(PREDICTED_COLUMNS, pred.rows()),
                                                            pred.tones))
    return pred, tones


@pytest.mark.parametrize('mounting', ['wayside', 'onboard'])
def test_event_matches_through_a_partner_tone_at_a_predicted_fundamental(mounting):
    # One wheel squealing at two tones at once: the dominant (6 dB louder) at 2500 Hz, no predicted
    # line within its window, and a partner at the metro (4,0). The event is squeal of that wheel
    # through its partner, with the partner's confidence and error; without the partner it is not.
    pred, tones = _metro_tones()
    f40 = next(t.frequency_hz for t in pred.fundamentals if t.mode == '(4,0)')
    assert all(abs(t.frequency_hz / 2500.0 - 1) > 0.05 for t in tones if t.harmonic_of_hz is None)
    fs, v, d = 48000.0, 8.33, 7.5
    if mounting == 'wayside':
        def sound(f, level):
            return syn.doppler_passby(8.0, fs, f, level, v, d, 4.0)
    else:
        def sound(f, level):
            return syn.tone(8.0, fs, f, level, start_s=1.0, end_s=7.0)
    noise = syn.rolling_noise(8.0, fs, 70.0, 3)
    ev, _ = _run(sound(2500.0, 88.0) + sound(f40 * 1.002, 82.0) + noise, tones, v, mounting)
    e = max(ev, key=lambda e: e.duration_s)
    assert e.frequency_hz == pytest.approx(2500.0, rel=0.03)            # the dominant tone is the 2.5 kHz one
    assert any(abs(p / f40 - 1) < 0.03 for p in e.partner_tones_hz)
    assert e.matched_label == '(4,0)' and e.matched_harmonic == 1
    assert e.matched_frequency_hz == pytest.approx(f40)
    assert e.frequency_error_percent == pytest.approx(0.2, abs=0.1)
    expect = match_source(f40 * 1.002, None, tones, MatchingConfig())
    assert e.match_confidence == pytest.approx(expect.confidence, abs=0.05)
    ev, _ = _run(sound(2500.0, 88.0) + noise, tones, v, mounting)
    assert ev and all(e.matched_frequency_hz is None for e in ev)
