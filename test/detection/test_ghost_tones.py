"""Ghost tones: tones near predicted lines that are no squeal of a predicted mode, never matched as one.

metro_wheel at 8.33 m/s in a 100 m curve, wayside microphone at 7.5 m (the prediction of
bench_matching.py): (a) a tone at a predicted harmonic k f_p heard without its fundamental,
(b) a stable wheel mode ringing after impacts, gliding as the wheel passes, (c) a steady tone
at exactly a predicted frequency while the train passes. The level-crossing bell is in
test_matching.py.
"""
from dataclasses import replace

import numpy as np
import pytest
from squeal_run import run_squeal

from squeal_ros.detection import synthetic as syn
from squeal_ros.detection.matching import tones_from_rows
from squeal_ros.model.prediction import SquealPredictor
from squeal_ros.model.scenario import load_scenario
from squeal_ros.wire import PREDICTED_COLUMNS

FS, V, R, D = 48000.0, 8.33, 100.0, 7.5


@pytest.fixture(scope='module')
def metro():
    sc = load_scenario('metro_wheel')
    pred = SquealPredictor(sc).predict_for(V, R)
    tones = tuple(replace(t, label=p.mode) for t, p in zip(tones_from_rows(PREDICTED_COLUMNS, pred.rows()),
                                                            pred.tones))
    return sc, pred, tones


def run(x, tones, speed=V):
    return run_squeal(x, tones, speed)


def passby(f, level=85.0, seed=1):
    return syn.doppler_passby(8.0, FS, f, level, V, D, 4.0) + syn.rolling_noise(8.0, FS, 72.0, seed)


def test_harmonic_without_its_fundamental_is_not_a_harmonic(metro):
    # A passing tone at 2 f and 3 f of the (2,0) line (941 and 1412 Hz, no fundamental within 5 %),
    # its fundamental not heard: no match. At 2 f of (4,0) (4020 Hz) the (4,1) line at 4051 Hz is
    # 0.8 % away, inside its 2 % window: it may match (4,1) as a fundamental, never (4,0) as k = 2.
    _, pred, tones = metro
    f = {t.mode: t.frequency_hz for t in pred.fundamentals}
    funds = [t.frequency_hz for t in pred.fundamentals]
    for k, mode in ((2, '(2,0)'), (3, '(2,0)')):
        assert min(abs(k * f[mode] / g - 1) for g in funds) > 0.05
        ev, req = run(passby(k * f[mode]), tones)
        assert ev and all(e.matched_frequency_hz is None for e in ev), (k, mode)
        assert req == []
    ev, _ = run(passby(2 * f['(4,0)']), tones)
    assert ev
    for e in ev:
        assert e.matched_harmonic in (None, 1) and e.matched_label != '(4,0)'
    main = max(ev, key=lambda e: e.duration_s)
    assert main.source_method == 'glide' and main.matched_label == '(4,1)'


def test_stable_mode_ringing_after_impacts_is_not_matched(metro):
    # The radial modes (n,R) are stable at this operating point (no squeal): a wheel flat strikes
    # them once a revolution (0.32 s at 8.33 m/s) and they ring with their damping (zeta 1e-4: decay
    # time 1/(zeta w) = 0.4-0.7 s), gliding with the passing wheel. None lies within 2 % of an
    # unstable line (nearest: (4,R) 3150 Hz, 2.9 % from (5,0)), so none may match.
    sc, pred, tones = metro
    unstable = {t.mode for t in pred.fundamentals}
    stable = [m for m in sc.wheel.modes if m.label not in unstable and 1000.0 < m.frequency_hz < 8000.0]
    assert len(stable) >= 4
    t = np.arange(int(8.0 * FS)) / FS
    for i, m in enumerate(stable):
        tau = 1.0 / (m.damping_ratio * 2 * np.pi * m.frequency_hz)
        env = np.zeros_like(t)
        for ts in np.arange(0.5, 7.5, 0.32):
            on = t >= ts
            env[on] += np.exp(-(t[on] - ts) / tau)
        x = syn.doppler_passby(8.0, FS, m.frequency_hz, 82.0, V, D, 4.0) * env + syn.rolling_noise(8.0, FS, 72.0, i)
        assert min(abs(m.frequency_hz / g.frequency_hz - 1) for g in pred.fundamentals) > 0.02
        ev, req = run(x, tones)
        assert ev, f'{m.label} rings as a tone'
        assert all(e.matched_frequency_hz is None for e in ev), m.label
        assert req == []


def test_steady_tone_at_a_predicted_line_while_the_train_passes(metro):
    # A steady tone at exactly the (4,0) line for 9 s while the train passes at 8.33 m/s: a passing
    # wheel would glide by 2 V/c (4.9 %) within 2 d / V = 1.8 s, and would cross the audible +-30 m
    # in 7.2 s; a tone that stays flat that long is a stationary source: its event is never matched.
    # Shorter than 2 r / V it cannot be told from a wheel still 30-60 m away (its approach is flat
    # too): its event is matched only within the Doppler window, and says so.
    _, pred, tones = metro
    f40 = next(t.frequency_hz for t in pred.fundamentals if t.mode == '(4,0)')
    x = syn.tone(11.0, FS, f40, 85.0, start_s=1.0, end_s=10.0) + syn.rolling_noise(11.0, FS, 72.0, 4)
    ev, _ = run(x, tones)
    assert ev and all(e.source_method == 'stationary' and e.matched_frequency_hz is None for e in ev)
    x = syn.tone(6.0, FS, f40, 85.0, start_s=1.0, end_s=5.0) + syn.rolling_noise(6.0, FS, 72.0, 4)
    ev, _ = run(x, tones)
    assert ev and all(e.source_method == 'doppler_window' and 'stationary source' in (e.source_note or '')
                      for e in ev)


def test_steady_tone_at_a_predicted_line_requests_nothing(metro):
    # Live, before the track is long enough to be called stationary, its flat frequency already
    # says where a wheel could be: one that glides less than 0.25 bin over the track's span is
    # beyond +-d (even at 0.9 V and 2 d), heard at f_p / (1 -/+ M cos theta), |cos theta| >= 0.7,
    # never at f_p: the window match at the line loses its confidence within about 0.5 s.
    _, pred, tones = metro
    f40 = next(t.frequency_hz for t in pred.fundamentals if t.mode == '(4,0)')
    for length in (4.0, 9.0):
        x = syn.tone(length + 2.0, FS, f40, 85.0, start_s=1.0, end_s=1.0 + length) + syn.rolling_noise(
            length + 2.0, FS, 72.0, 4)
        ev, req = run(x, tones)
        assert req == [], length
        assert ev and all(e.matched_frequency_hz is None for e in ev), length


def test_steady_tones_across_the_middle_of_the_doppler_window_request_nothing(metro):
    # A steady tone heard where a passing wheel glides fastest: at the (4,0) line times
    # 1 + k V/c, |k| <= 0.5 (a wheel within +-0.58 d of the microphone), and at the (2,0) line.
    # Off the line at 470 Hz it cannot be refused: a quarter bin (1.5 Hz) is 0.3 % there, and
    # the model's 2 % lets the source sit where a far wheel is heard at 1 - V/(2c).
    _, pred, tones = metro
    mach = V / 343.0
    for mode, ks in (('(2,0)', (0.0,)), ('(4,0)', (-0.5, 0.0, 0.5))):
        fp = next(t.frequency_hz for t in pred.fundamentals if t.mode == mode)
        for k in ks:
            x = syn.tone(6.0, FS, fp * (1 + k * mach), 85.0, start_s=1.0, end_s=5.0) + syn.rolling_noise(
                6.0, FS, 72.0, 5)
            assert run(x, tones)[1] == [], (mode, k)


@pytest.mark.parametrize('speed', [5.0, 8.33, 12.0, 20.0])
@pytest.mark.parametrize('distance', [3.0, 7.5, 15.0])
def test_a_real_pass_by_is_still_requested_in_time(metro, speed, distance):
    # A wheel squealing at the (4,0) line (rank 2, confidence 0.42 in the Doppler window) from
    # 2 d or d before its closest approach: its tone sweeps through the middle of the window
    # while the decision counts, and must glide as fast as the physics says, so the request
    # comes after the decision's 2 s as without the glide rule. The rule assumes the configured
    # 7.5 m, the wheel up to 2 d farther (15 m) and the speed 10 % lower; the (2,0) line at
    # 470 Hz (a quarter bin is 0.3 % there) up to 12 m/s.
    _, pred, tones = metro
    f = {t.mode: t.frequency_hz for t in pred.fundamentals}
    modes = ('(4,0)', '(2,0)') if speed <= 12.0 else ('(4,0)',)
    for mode in modes:
        for x_on in (-2.0 * distance, -distance):
            dur = 5.5
            t = np.arange(int(dur * FS)) / FS
            x = syn.doppler_passby(dur, FS, f[mode], 85.0, speed, distance, 1.0 - x_on / speed) * (t > 1.0)
            x = x + syn.rolling_noise(dur, FS, 72.0, 3)
            _, req = run(x, tones, speed)
            assert req and req[0].time_s - 1.0 <= 2.5, (mode, x_on, [r.time_s for r in req])
            assert req[0].fields['label'] == mode
