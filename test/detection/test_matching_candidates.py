"""The matching's prepared candidates (built once per tuple of tones) against the plain loop over every tone.

match_frequency and match_source score only the candidates whose Doppler band can hold the
frequency, from arrays built once per tuple of predicted tones. Here every result is compared,
field for field and bit for bit, with the computation of the module docstring written out as a
loop over every tone and harmonic, on the metro_wheel prediction of bench_matching.py (61 tones,
their likelihoods and uncertainties) and on a set with listed harmonics.
"""
import math
from dataclasses import replace

import numpy as np
import pytest

from squeal_ros.acoustics import SPEED_OF_SOUND_M_S
from squeal_ros.detection.doppler import track_ratios
from squeal_ros.detection.matching import (
    WINDOW_CONFIDENCE,
    Match,
    MatchingConfig,
    PredictedSet,
    PredictedTone,
    match_frequency,
    match_source,
    tones_from_rows,
)
from squeal_ros.model.prediction import SquealPredictor
from squeal_ros.model.scenario import load_scenario
from squeal_ros.wire import PREDICTED_COLUMNS

V = 8.33


def plain_match(f, level_db, tones, config, mach, simultaneous_hz=(), ratios=None):
    """The matching of the module docstring, every tone and harmonic scored in turn."""
    if not tones or not (f > 0.0 and math.isfinite(f)):
        return None
    scale = WINDOW_CONFIDENCE if mach > 0.0 else 1.0
    p_max = max((t.likelihood for t in tones if t.likelihood is not None and t.harmonic_of_hz is None),
                default=0.0)
    funds = {round(t.frequency_hz, 6): t for t in tones if t.harmonic_of_hz is None}
    listed = {round(t.frequency_hz, 6) for t in tones if t.harmonic_of_hz is not None}
    others = [g for g in simultaneous_hz if g > 0.0 and math.isfinite(g)]

    def error(q, lo, hi):
        if ratios is None:
            return (lo - q) if q < lo else ((q - hi) if q > hi else 0.0)
        d = [0.0 if max(a, lo) <= q <= min(b, hi) else min(abs(q - max(a, lo)), abs(q - min(b, hi)))
             for a, b in ratios if max(a, lo) <= min(b, hi)]
        return min(d) if d else (0.0 if lo <= q <= hi else min(abs(q - lo), abs(q - hi)))

    def score(g, fp, u, glide):
        lo, hi = fp * (1.0 - u) / (1.0 + mach), fp * (1.0 + u) / (1.0 - mach)
        if not lo <= g <= hi:
            return 0.0, lo, hi
        a, b = fp / (1.0 + mach), fp / (1.0 - mach)
        if glide:
            e = error(g / fp, a / fp, b / fp)
        else:
            e = (a - g) / fp if g < a else ((g - b) / fp if g > b else 0.0)
        z = e / (0.5 * u)
        return math.exp(-0.5 * z * z) * scale, lo, hi

    best = None
    for tone in tones:
        u = tone.relative_uncertainty or config.relative_uncertainty
        fund = tone if tone.harmonic_of_hz is None else funds.get(round(tone.harmonic_of_hz, 6), tone)
        rank = 1.0 if fund.likelihood is None or p_max <= 0.0 else 0.5 * (1.0 + fund.likelihood / p_max)
        if tone.harmonic_of_hz is not None:
            cands = [(max(2, round(tone.frequency_hz / tone.harmonic_of_hz)), tone.frequency_hz, tone.harmonic_of_hz)]
        else:
            cands = [(k, k * tone.frequency_hz, tone.frequency_hz) for k in range(1, config.max_harmonic + 1)]
        for k, fp, f1 in cands:
            c, lo, hi = score(f, fp, u, ratios is not None)
            if c <= 0.0 or (tone.harmonic_of_hz is None and k > 1 and round(fp, 6) in listed):
                continue
            if k > 1 and not any(abs(g * k / f - 1.0) <= config.harmonic_tolerance_rel
                                 and score(g, f1, u, False)[0] > 0.0 for g in others):
                continue
            c *= rank
            if c < config.min_confidence:
                continue
            diff = (float(level_db) - tone.spl_db if (k == 1 or tone.harmonic_of_hz is not None)
                    and tone.spl_db is not None and level_db is not None else None)
            m = Match(tone, 1 if tone.harmonic_of_hz is not None else k, fp, f - fp, (f - fp) / fp, diff, (lo, hi),
                      c, 'doppler_window' if mach > 0.0 else 'source')
            key = (-c, 0 if tone.harmonic_of_hz is not None else 1)
            if best is None or key < best[0]:
                best = (key, m)
    return None if best is None else best[1]


@pytest.fixture(scope='module')
def metro_tones():
    pred = SquealPredictor(load_scenario('metro_wheel')).predict_for(V, 100.0)
    return tuple(replace(t, label=p.mode) for t, p in zip(tones_from_rows(PREDICTED_COLUMNS, pred.rows()),
                                                          pred.tones))


def listed_harmonics():
    # Fundamentals with and without likelihoods and own uncertainties, and harmonics the prediction
    # lists with their level (the generated ones at those frequencies are left out).
    return (PredictedTone(1000.0, 90.0, likelihood=0.6, rank=1, label='a'),
            PredictedTone(2000.0, 80.0, harmonic_of_hz=1000.0, label='a2'),
            PredictedTone(1490.0, 85.0, likelihood=0.3, rank=2, relative_uncertainty=0.05, label='b'),
            PredictedTone(2980.0, 75.0, harmonic_of_hz=1490.0, label='b2'),
            PredictedTone(3010.0, 88.0, label='c'))


def frequencies(tones, n, seed):
    # Frequencies at and around every candidate's band: inside, at the edges, beyond.
    rng = np.random.default_rng(seed)
    fp = np.array([k * t.frequency_hz for t in tones for k in (1, 2, 3)])
    return (rng.choice(fp, n) * rng.uniform(0.9, 1.1, n)).tolist() + [float(g) for g in fp] + [
        float(g) * (1.0 + 0.02) / (1.0 - V / SPEED_OF_SOUND_M_S) for g in fp]


@pytest.mark.parametrize('which', ['metro', 'listed'])
@pytest.mark.parametrize('mounting', ['wayside', 'onboard'])
def test_prepared_candidates_give_the_plain_loops_matches(metro_tones, which, mounting):
    tones = metro_tones if which == 'metro' else listed_harmonics()
    cfg = MatchingConfig(mounting=mounting)
    # The ratios a gliding track and a flat one allow (doppler.track_ratios on real tracks).
    t = [0.05 * i for i in range(40)]
    ratios_flat = track_ratios(t, [2000.0] * 40, V, 7.5, 5.86, 0.1, 2.0, (1.0,))
    ratios_glide = track_ratios(t, [2000.0 * (1 - 0.002 * i) for i in range(40)], V, 7.5, 5.86, 0.1, 2.0,
                                (0.0, 0.5, 1.0))
    assert ratios_flat is not None and ratios_glide is not None and ratios_flat != ratios_glide
    mach = V / SPEED_OF_SOUND_M_S if mounting == 'wayside' else 0.0
    fs = frequencies(tones, 300, 7)
    n_matched = n_harmonic = 0
    for i, f in enumerate(fs):
        heard = (f / 2.0, f / 3.0 * 1.004, 1234.0) if i % 3 else ()
        level = None if i % 5 == 0 else 80.0 + i % 11
        for speed in (0.0, V):
            m_mach = mach if speed > 0.0 else 0.0
            for ratios in (None, ratios_flat, ratios_glide):
                got = match_frequency(f, level, tones, speed, cfg, heard, ratios)
                want = plain_match(f, level, tones, cfg, m_mach, heard, ratios if m_mach > 0.0 else None)
                assert got == want, (f, speed, ratios)
                n_matched += got is not None
                n_harmonic += got is not None and (got.harmonic > 1 or got.tone.harmonic_of_hz is not None)
        assert match_source(f, level, tones, cfg, heard) == plain_match(f, level, tones, cfg, 0.0, heard)
    # The comparison covers matches, harmonics among them, and refusals.
    assert 0 < n_matched < 6 * len(fs) and n_harmonic > 0


def test_prepared_candidates_follow_new_tones_and_tolerance(metro_tones):
    cfg = MatchingConfig()
    f = metro_tones[0].frequency_hz * 1.03
    first = match_frequency(f, None, metro_tones, 0.0, cfg)
    assert first is None   # 3 % off, beyond the 2 % tolerance
    wide = MatchingConfig(relative_uncertainty=0.04)
    assert match_frequency(f, None, metro_tones, 0.0, wide) == plain_match(f, None, metro_tones, wide, 0.0)
    moved = tuple(replace(t, frequency_hz=t.frequency_hz * 1.03) for t in metro_tones)
    m = match_frequency(f, None, moved, 0.0, cfg)
    assert m == plain_match(f, None, moved, cfg, 0.0) and m is not None
    # A list of tones (which may change in place) is matched as given.
    tones = list(metro_tones)
    assert match_frequency(f, None, tones, 0.0, cfg) is None
    tones[0] = moved[0]
    assert match_frequency(f, None, tones, 0.0, cfg) == plain_match(f, None, tones, cfg, 0.0)


def test_a_prepared_set_matches_as_its_tones_and_follows_the_tolerance(metro_tones):
    cfg = MatchingConfig()
    prepared = PredictedSet(metro_tones, cfg)
    for f in frequencies(metro_tones, 200, 11):
        for speed in (0.0, V):
            assert match_frequency(f, 85.0, prepared, speed, cfg) == match_frequency(f, 85.0, metro_tones, speed, cfg)
        assert match_source(f, 85.0, prepared, cfg) == plain_match(f, 85.0, metro_tones, cfg, 0.0)
    # Built for 2 %, asked for 4 %: the candidates of the 4 % tolerance (3 % off a tone without an
    # uncertainty of its own matches only then).
    tones = listed_harmonics()
    prepared = PredictedSet(tones, cfg)
    f = 3010.0 * 1.03
    wide = MatchingConfig(relative_uncertainty=0.04)
    assert match_source(f, None, prepared, cfg) is None
    m = match_source(f, None, prepared, wide)
    assert m == plain_match(f, None, tones, wide, 0.0) and m is not None and m.tone.label == 'c'
    assert match_source(f, None, PredictedSet((), cfg), cfg) is None
