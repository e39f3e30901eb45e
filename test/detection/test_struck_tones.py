"""Struck tones (a bell, a wheel ringing after impacts) are never matched as squeal; squeal is.

A struck resonator rises within a frame at each strike and then decays freely at one rate
(8.69 / tau dB/s); squeal is a self-excited limit cycle that holds its level, modulated. The
level-crossing bells here span strike intervals of 0.3-1.5 s and decay times of 0.1-1.0 s with
two partial sets (the synthetic bell's and another); the squeal is modulated 20 % and 6 dB at
2-10 Hz, or squeals in bursts that grow, hold and fade.
"""
import math

import numpy as np
import pytest
from squeal_run import run_squeal

from squeal_ros.detection import synthetic as syn
from squeal_ros.detection.matching import PredictedTone
from squeal_ros.detection.struck import StrikeMemory, struck_tone

FS, HOP = 48000.0, 0.05
DB_PER_NEPER = 20.0 / math.log(10.0)


def run(x, tones, speed=0.0):
    return run_squeal(x, tones, speed)


def test_sawtooth_level_history_gives_its_decay_rate_and_interval():
    # Levels of a tone struck every 0.5 s with a 0.35 s decay time (amplitude), sampled every hop:
    # in dB a sawtooth falling at 8.69 / 0.35 = 24.8 dB/s.
    t = np.arange(0.0, 4.0, HOP)
    amp = sum(np.where(t >= ts, np.exp(-(t - ts) / 0.35), 0.0) for ts in np.arange(0.0, 4.0, 0.5))
    lv = 80.0 + DB_PER_NEPER * np.log(amp)
    s = struck_tone(t, lv, HOP)
    assert s is not None and s.strikes >= 7
    assert s.decay_db_per_s == pytest.approx(DB_PER_NEPER / 0.35, rel=0.02)
    assert s.decay_time_s == pytest.approx(0.35, rel=0.02)
    assert s.interval_s == pytest.approx(0.5, abs=HOP)
    # the same levels reversed in time (slow rises, sharp drops) are no strikes
    assert struck_tone(t, lv[::-1], HOP) is None


@pytest.mark.parametrize('fm', [2.0, 3.0, 4.0, 5.0, 7.0, 10.0])
def test_sinusoidal_level_modulation_is_not_struck(fm):
    t = np.arange(0.0, 4.0, HOP)
    rng = np.random.default_rng(1)
    for depth_db in (3.5, 6.0, 12.0):
        lv = 80.0 + 0.5 * depth_db * np.sin(2 * np.pi * fm * t) + rng.normal(0.0, 0.1, t.size)
        assert struck_tone(t, lv, HOP) is None, depth_db


def test_separate_strikes_are_judged_together_by_the_memory():
    # A strike that dies away before the next (decay 0.1 s, every 1.5 s): each is its own track.
    memory = StrikeMemory(HOP)
    verdicts = []
    for k in range(4):
        t = 1.5 * k + np.arange(0.0, 0.4, HOP)
        lv = 80.0 - DB_PER_NEPER * (t - t[0]) / 0.1
        f = np.full(t.size, 2000.0)
        verdicts.append(memory.judge(t, f, lv))
        memory.add(t, f, lv)
    assert verdicts[0] is None and verdicts[1] is None
    assert verdicts[2] is not None and verdicts[3] is not None
    assert verdicts[3].decay_db_per_s == pytest.approx(DB_PER_NEPER / 0.1, rel=0.02)
    # another tone (3 % off) is not joined with them
    t = 6.0 + np.arange(0.0, 0.4, HOP)
    assert memory.judge(t, np.full(t.size, 2060.0), 80.0 - DB_PER_NEPER * (t - t[0]) / 0.1) is None


def test_levels_at_one_frame_time_count_as_the_largest():
    # The tracks of one tone heard at once (two peaks within 1 %) are joined into one history with
    # repeated frame times: judged as the history of the louder peak per frame, never a division
    # by a zero spread of times (the voice of test_tonal.py raised ZeroDivisionError here).
    rng = np.random.default_rng(4)
    t = 1.0 + np.arange(0.0, 3.0, HOP)
    interval, tau = 0.5, 0.15
    lv = 80.0 - DB_PER_NEPER * ((t - 1.0) % interval) / tau
    quiet = lv - 6.0 - rng.uniform(0.0, 3.0, t.size)   # the weaker twin, at the same frames
    tt, ll = np.concatenate((t, t)), np.concatenate((quiet, lv))
    order = np.argsort(tt, kind='stable')
    joined = struck_tone(tt[order], ll[order], HOP)
    alone = struck_tone(t, lv, HOP)
    assert alone is not None and joined is not None and joined == alone
    assert joined.decay_db_per_s == pytest.approx(DB_PER_NEPER / tau, rel=0.02)
    # a steady tone twice at each frame: no pattern, and no error
    assert struck_tone(np.repeat(t, 2), np.full(2 * t.size, 70.0), HOP) is None


PARTIALS = ((1520.0, 2470.0, 3190.0, 4060.0), (880.0, 1990.0, 2730.0, 5120.0))


@pytest.mark.parametrize('partials', PARTIALS)
@pytest.mark.parametrize('interval,decay', [(0.3, 0.2), (0.3, 1.0), (0.5, 0.35), (0.5, 0.1), (0.8, 0.6),
                                            (1.0, 0.2), (1.5, 0.1), (1.5, 1.0)])
def test_bell_with_unknown_speed_is_never_requested_and_not_matched_once_struck(partials, interval, decay):
    # Predicted tones at the bell's own partials and no speed: only the struck-tone test can tell.
    # Strikes that ring into each other are one event: never matched. Strikes that die away
    # before the next are events of their own: the first two cannot be judged (one strike is
    # no pattern); from the third on they are refused. No request in either case.
    tones = [PredictedTone(f, None, label=f'{f:.0f}') for f in partials]
    x = syn.warning_bell(8.0, FS, 85.0, partials_hz=partials, strike_interval_s=interval, decay_s=decay,
                         start_s=0.5, end_s=7.5) + syn.rolling_noise(8.0, FS, 70.0, 8)
    ev, req = run(x, tones)
    assert ev, 'the bell partials are tonal'
    assert req == []
    for e in ev:
        if e.matched_frequency_hz is not None:
            assert e.start_s < 0.5 + 3 * interval - 0.1, (e.start_s, e.frequency_hz)
            assert e.kind == 'squeal'
        else:
            # judged struck: an event of its own kind, no squeal time
            assert 'struck tone' in (e.source_note or '') and e.kind == 'struck'
    late = [e for e in ev if e.start_s > 0.5 + 3 * interval]
    assert all(e.matched_frequency_hz is None for e in late)


def test_metro_bell_with_unknown_speed_is_never_matched():
    # The bench_matching case: the 4060 Hz partial 0.2 % from (4,1) at 4051 Hz, no speed.
    from squeal_ros.detection.matching import tones_from_rows
    from squeal_ros.model.prediction import SquealPredictor
    from squeal_ros.model.scenario import load_scenario
    from squeal_ros.wire import PREDICTED_COLUMNS
    pred = SquealPredictor(load_scenario('metro_wheel')).predict_for(8.33, 100.0)
    tones = tones_from_rows(PREDICTED_COLUMNS, pred.rows())
    x = syn.warning_bell(8.0, FS, 85.0, start_s=0.5, end_s=7.5) + syn.rolling_noise(8.0, FS, 70.0, 8)
    ev, req = run(x, tones)
    assert ev and all(e.matched_frequency_hz is None and 'struck tone' in e.source_note and e.kind == 'struck'
                      for e in ev)
    assert req == []


@pytest.mark.parametrize('fm', [2.0, 3.0, 5.0, 7.0, 10.0])
def test_amplitude_modulated_squeal_still_matches_and_requests(fm):
    # A limit cycle modulated by the contact conditions: 20 % and 6 dB sinusoidal AM.
    t = np.arange(int(8.0 * FS)) / FS
    for f0 in (1170.0, 4051.0):
        for env in (1.0 + 0.2 * np.sin(2 * np.pi * fm * t), 10.0 ** (3.0 * np.sin(2 * np.pi * fm * t) / 20.0)):
            x = syn.tone(8.0, FS, f0, 85.0, start_s=1.0, end_s=7.0) * env + syn.rolling_noise(8.0, FS, 72.0, 3)
            ev, req = run(x, [PredictedTone(f0, None, label='m')])
            assert ev and all(e.matched_frequency_hz == f0 for e in ev), (f0, [e.source_note for e in ev])
            assert req and req[0].time_s - 1.0 <= 2.3


@pytest.mark.parametrize('hold', [0.2, 0.8])
def test_squeal_bursts_that_grow_hold_and_fade_still_match(hold):
    # Squeal in bursts every 1.5 s: growth at 60 /s from 30 dB below, 0.2 or 0.8 s at its limit
    # cycle, then a free decay (0.1 s): sharp onsets and free decays, but a plateau between them.
    # (A hold shorter than the 0.17 s analysis window cannot be seen: such bursts are struck.)
    t = np.arange(int(8.0 * FS)) / FS
    env = np.zeros_like(t)
    for t0 in np.arange(0.5, 7.0, 1.5):
        u = t - t0
        grow = np.minimum(np.exp(60.0 * (u - 0.0575)), 1.0)   # 30 dB in 57.5 ms
        env += (np.where((u >= 0) & (u < hold), grow, 0.0)
                + np.where(u >= hold, np.exp(-(u - hold) / 0.1), 0.0) * (u < hold + 0.6))
    x = syn.tone(8.0, FS, 2000.0, 85.0) * env + syn.rolling_noise(8.0, FS, 72.0, 5)
    ev, _ = run(x, [PredictedTone(2000.0, None, label='m')])
    assert len(ev) >= 3
    assert all(e.matched_frequency_hz == 2000.0 and 'struck' not in (e.source_note or '') for e in ev)


def _any_tonal(x, block=4800):
    """(requests, times of the frames flagged squeal) of a Detector with policy any_tonal, no prediction."""
    from squeal_ros.detection.decision import DecisionConfig
    from squeal_ros.detection.detector import Detector, DetectorConfig
    det = Detector(DetectorConfig(decision=DecisionConfig(policy='any_tonal', min_duration_s=1.0)))
    req, squeal_t = [], []
    for i in range(0, x.size, block):
        u = det.push(x[i:i + block])
        req += u.requests
        squeal_t += [f.time_s for f in u.frames if f.squeal]
    u = det.finish()
    return req + list(u.requests), squeal_t + [f.time_s for f in u.frames if f.squeal]


def test_policy_any_tonal_refuses_a_bell_and_keeps_modulated_squeal():
    # Policy any_tonal counts any tone, so the struck-tone test must refuse a bell in the squeal
    # state itself (under policy matched its match is refused): struck every 0.5 s with a 0.1 s
    # decay, its frames stop counting once two strikes are seen and the verdict is renewed
    # (every 10 detections), well before the 1 s of squeal a request needs; at 100 ms and 1 s
    # blocks alike. A squeal modulated by 6 dB at 3 Hz still asks for friction modifier.
    x = syn.warning_bell(8.0, FS, 85.0, strike_interval_s=0.5, decay_s=0.1, start_s=0.5,
                         end_s=7.5) + syn.rolling_noise(8.0, FS, 70.0, 8)
    for block in (4800, 48000):
        req, squeal_t = _any_tonal(x, block)
        assert req == [] and squeal_t and max(squeal_t) < 0.5 + 3 * 0.5 + 10 * HOP
    t = np.arange(int(8.0 * FS)) / FS
    am = syn.tone(8.0, FS, 2470.0, 85.0, start_s=1.0, end_s=7.0) * 10.0 ** (3.0 * np.sin(2 * np.pi * 3.0 * t) / 20.0)
    req, squeal_t = _any_tonal(am + syn.rolling_noise(8.0, FS, 72.0, 3))
    assert len(req) == 1 and req[0].time_s - 1.0 <= 1.3 and max(squeal_t) > 6.5
