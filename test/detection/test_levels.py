"""Tests of squeal_ros.detection.levels against IEC 61672-1 and closed-form responses."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from squeal_ros.acoustics import P_REF_PA, a_weighting_db, c_weighting_db, third_octave_centres_hz
from squeal_ros.detection.levels import (
    LevelHistory,
    TimeWeightedLevel,
    WeightingFilter,
    a_weighting_filter,
    laeq,
    lafmax,
)
from squeal_ros.validation import ParameterError

FS = 48000.0

# IEC 61672-1:2013, Table 3: nominal A- and C-weightings (dB, rounded to 0.1 dB)
# at the one-third-octave frequencies 10 Hz .. 20 kHz (nominal labels; the
# standard evaluates them at the exact base-10 frequencies 1000 * 10^(x/10)).
IEC_TABLE_3 = [
    # nominal Hz, A dB, C dB
    (10, -70.4, -14.3), (12.5, -63.4, -11.2), (16, -56.7, -8.5), (20, -50.5, -6.2),
    (25, -44.7, -4.4), (31.5, -39.4, -3.0), (40, -34.6, -2.0), (50, -30.2, -1.3),
    (63, -26.2, -0.8), (80, -22.5, -0.5), (100, -19.1, -0.3), (125, -16.1, -0.2),
    (160, -13.4, -0.1), (200, -10.9, 0.0), (250, -8.6, 0.0), (315, -6.6, 0.0),
    (400, -4.8, 0.0), (500, -3.2, 0.0), (630, -1.9, 0.0), (800, -0.8, 0.0),
    (1000, 0.0, 0.0), (1250, 0.6, 0.0), (1600, 1.0, -0.1), (2000, 1.2, -0.2),
    (2500, 1.3, -0.3), (3150, 1.2, -0.5), (4000, 1.0, -0.8), (5000, 0.5, -1.3),
    (6300, -0.1, -2.0), (8000, -1.1, -3.0), (10000, -2.5, -4.4), (12500, -4.3, -6.2),
    (16000, -6.6, -8.5), (20000, -9.3, -11.2),
]
EXACT_HZ = third_octave_centres_hz(10.0, 20000.0)
TABLE_A = np.array([row[1] for row in IEC_TABLE_3])
TABLE_C = np.array([row[2] for row in IEC_TABLE_3])


def test_table_frequencies_are_the_exact_centres():
    assert EXACT_HZ.size == len(IEC_TABLE_3)
    np.testing.assert_allclose(EXACT_HZ, [row[0] for row in IEC_TABLE_3], rtol=0.03)


def test_analytic_weightings_match_iec_table_3():
    np.testing.assert_allclose(a_weighting_db(EXACT_HZ), TABLE_A, atol=0.1)
    np.testing.assert_allclose(c_weighting_db(EXACT_HZ), TABLE_C, atol=0.1)


def _response_db(sos, f, fs):
    _, h = signal.sosfreqz(sos, worN=f, fs=fs)
    return 20.0 * np.log10(np.abs(h))


@pytest.mark.parametrize('fs', [8000.0, 16000.0, 44100.0, 48000.0, 96000.0])
def test_digital_a_weighting_follows_annex_e_up_to_fs_over_3(fs):
    """Bilinear + equaliser within 0.03 dB of IEC 61672-1 eq. E.6 from 10 Hz to min(fs/3, 20 kHz)."""
    f = np.geomspace(10.0, min(fs / 3.0, 20000.0), 400)
    np.testing.assert_allclose(_response_db(a_weighting_filter(fs), f, fs), a_weighting_db(f), atol=0.03)
    np.testing.assert_allclose(_response_db(a_weighting_filter(fs, 'C'), f, fs), c_weighting_db(f), atol=0.03)


def test_digital_a_weighting_against_table_3_at_48k():
    sel = EXACT_HZ <= FS / 3.0
    got = _response_db(a_weighting_filter(FS), EXACT_HZ[sel], FS)
    np.testing.assert_allclose(got, TABLE_A[sel], atol=0.1)


def test_plain_bilinear_would_droop():
    """The equaliser matters: the bare bilinear design loses > 1 dB at 10 kHz (48 kHz)."""
    w = [2.0 * math.pi * f for f in (20.598997, 107.65265, 737.86223, 12194.217)]
    z, p, k = signal.bilinear_zpk([0.0] * 4, [-w[0], -w[0], -w[1], -w[2], -w[3], -w[3]], 1.0, FS)
    _, h = signal.freqz_zpk(z, p, k, worN=[1000.0, 10000.0], fs=FS)
    droop = 20.0 * math.log10(abs(h[1]) / abs(h[0])) - float(a_weighting_db(10000.0))
    assert droop < -1.0
    got = _response_db(a_weighting_filter(FS), np.array([10000.0]), FS)[0]
    assert got == pytest.approx(float(a_weighting_db(10000.0)), abs=0.03)


def tone(f_hz, level_db, seconds, fs=FS):
    amp = math.sqrt(2.0) * P_REF_PA * 10.0 ** (level_db / 20.0)
    return amp * np.sin(2.0 * np.pi * f_hz * np.arange(int(seconds * fs)) / fs)


@pytest.mark.parametrize('f_hz,table_a', [(100.0, -19.1), (1000.0, 0.0), (4000.0, 1.0), (8000.0, -1.1)])
def test_laeq_of_steady_tone_is_its_a_weighted_level(f_hz, table_a):
    f_exact = float(EXACT_HZ[np.argmin(np.abs(EXACT_HZ - f_hz))])
    value = laeq(tone(f_exact, 80.0, 2.0), FS)
    assert value == pytest.approx(80.0 + float(a_weighting_db(f_exact)), abs=0.02)
    assert value == pytest.approx(80.0 + table_a, abs=0.1)
    assert laeq(tone(f_exact, 80.0, 2.0), FS, 'Z') == pytest.approx(80.0, abs=0.01)


@pytest.mark.parametrize('duration_s', [0.01, 0.05, 0.125, 0.3, 1.0])
def test_lafmax_of_tone_burst_follows_exponential_rise(duration_s):
    """LAFmax of a 94 dB 1 kHz burst of duration T = 94 + 10 lg(1 - e^{-T/0.125}) (IEC 61672-1 eq. 2)."""
    x = np.concatenate((np.zeros(4800), tone(1000.0, 94.0, duration_s), np.zeros(24000)))
    expected = 94.0 + 10.0 * math.log10(1.0 - math.exp(-duration_s / 0.125))
    assert lafmax(x, FS) == pytest.approx(expected, abs=0.1)


def test_fast_decay_rate_and_slow_weighting():
    """After the burst L falls at 10 lg(e) / tau = 34.7 dB/s (F); S burst of 0.5 s: 10 lg(1 - e^-0.5)."""
    meter = TimeWeightedLevel(FS)
    levels = meter.push(np.concatenate((tone(1000.0, 90.0, 1.0), np.zeros(int(0.2 * FS)))))
    end = int(FS)
    drop = levels[end + int(0.1 * FS)] - levels[end]
    assert drop == pytest.approx(-10.0 * math.log10(math.e) * 0.1 / 0.125, abs=0.05)
    assert meter.max_db == pytest.approx(90.0, abs=0.02)
    slow = lafmax(np.concatenate((tone(1000.0, 90.0, 0.5), np.zeros(48000))), FS, time_weighting='S')
    assert slow == pytest.approx(90.0 + 10.0 * math.log10(1.0 - math.exp(-0.5)), abs=0.1)


def _random_cuts(x, rng):
    pos = 0
    while pos < x.size:
        size = int(rng.choice([1, 7, 256, 480, 4801, 96000]))
        yield x[pos:pos + size]
        pos += size


def test_block_size_independence_of_levels():
    rng = np.random.default_rng(8)
    x = rng.normal(0.0, 0.2, int(3 * FS)) * np.repeat(rng.uniform(0.1, 2.0, 30), int(0.1 * FS))
    whole = TimeWeightedLevel(FS).push(x)
    meter = TimeWeightedLevel(FS)
    parts = np.concatenate([meter.push(b) for b in _random_cuts(x, rng)])
    np.testing.assert_allclose(parts, whole, rtol=0, atol=1e-9)
    hist_a, hist_b = LevelHistory(FS), LevelHistory(FS)
    hist_a.push(x)
    for b in _random_cuts(x, rng):
        hist_b.push(b)
    for t0, t1 in ((0.0, 3.0), (0.37, 1.52), (2.0, 2.5)):
        sa, sb = hist_a.summary(t0, t1), hist_b.summary(t0, t1)
        assert sa.leq_db == pytest.approx(sb.leq_db, abs=1e-9)
        assert sa.lmax_db == pytest.approx(sb.lmax_db, abs=1e-9)


def test_level_history_matches_direct_computation():
    """Slot-aligned intervals: LAeq and LAFmax equal the per-sample computation exactly."""
    rng = np.random.default_rng(3)
    x = np.concatenate([tone(f, lv, 0.4) for f, lv in ((500.0, 70.0), (2000.0, 85.0), (1000.0, 60.0))])
    x += rng.normal(0.0, 1e-3, x.size)
    hist = LevelHistory(FS)
    for b in _random_cuts(x, rng):
        hist.push(b)
    weighted = WeightingFilter(FS).push(x)
    laf = TimeWeightedLevel(FS).push(x)
    for t0, t1 in ((0.0, 1.2), (0.4, 0.8), (0.5, 1.0), (0.81, 1.19)):
        i0, i1 = round(t0 * FS), round(t1 * FS)
        s = hist.summary(t0, t1)
        direct = 10.0 * math.log10(np.mean(weighted[i0:i1] ** 2) / P_REF_PA**2)
        assert s.leq_db == pytest.approx(direct, abs=1e-9)
        assert s.lmax_db == pytest.approx(float(np.max(laf[i0:i1])), abs=1e-9)
    # the 85 dB 2 kHz segment: LAeq = 85 + A(2 kHz) = 86.2 dB, LAFmax close to it
    s = hist.summary(0.5, 0.8)
    assert s.leq_db == pytest.approx(85.0 + float(a_weighting_db(2000.0)), abs=0.05)
    # an end inside a slot is prorated: between the two neighbouring slot-aligned values
    mid = hist.summary(0.4, 0.805).leq_db
    lo, hi = sorted((hist.summary(0.4, 0.80).leq_db, hist.summary(0.4, 0.81).leq_db))
    assert lo - 1e-9 <= mid <= hi + 1e-9
    assert hist.duration_s == pytest.approx(1.2)


def test_level_history_drops_old_slots():
    hist = LevelHistory(FS, slot_s=0.01, history_s=1.0)
    x = tone(1000.0, 70.0, 3.5)
    for b in np.array_split(x, 35):
        hist.push(b)
    s = hist.summary(3.0, 3.5)
    assert s.leq_db == pytest.approx(70.0, abs=0.05)
    assert s.start_s >= 3.0 - 1e-12
    with pytest.raises(ParameterError):
        hist.summary(0.0, 0.5)  # older than the kept history
    with pytest.raises(ParameterError):
        hist.summary(2.0, 1.0)


def test_bad_arguments():
    with pytest.raises(ParameterError):
        laeq(np.zeros(0), FS)
    with pytest.raises(ParameterError):
        lafmax(np.zeros(0), FS)
    with pytest.raises(ParameterError):
        a_weighting_filter(FS, 'B')
    with pytest.raises(ParameterError):
        TimeWeightedLevel(FS, time_weighting='I')
    with pytest.raises(ParameterError):
        WeightingFilter(FS).push(np.array([np.nan]))
    with pytest.raises(ParameterError):
        a_weighting_filter(200000.0)
    assert TimeWeightedLevel(FS).push(np.zeros(0)).size == 0


# IEC 61672-1:2013 Table 3, class-1 acceptance limits (dB, +upper / -lower) at the nominal
# frequencies above 4 kHz, where the bilinear transform's warping matters (None: no lower limit).
CLASS_1_HIGH = {5000: (2.1, 2.1), 6300: (2.1, 2.6), 8000: (2.1, 3.1), 10000: (2.6, 3.6),
                12500: (3.0, 6.0), 16000: (3.5, 17.0), 20000: (4.0, None)}
RATES_HZ = [8000.0, 11025.0, 16000.0, 22050.0, 24000.0, 25904.0, 26000.0, 27500.0, 31500.0, 32000.0,
            38500.0, 41250.0, 43250.0, 44100.0, 48000.0, 64000.0, 88200.0, 96000.0]


@pytest.mark.parametrize('fs', RATES_HZ)
def test_weightings_follow_annex_e_to_046_fs_at_every_rate(fs):
    """The fitted cascades within the module's stated accuracy from 10 Hz to 0.46 fs (rates where a
    free fit of the f4 square would put a pole by Nyquist included), all poles inside the unit circle."""
    from squeal_ros.detection.levels import fit_top_hz
    f = np.geomspace(10.0, fit_top_hz(fs), 1500)
    assert np.max(np.abs(_response_db(a_weighting_filter(fs), f, fs) - a_weighting_db(f))) < 0.015
    assert np.max(np.abs(_response_db(a_weighting_filter(fs, 'C'), f, fs) - c_weighting_db(f))) < 0.006
    for w in ('A', 'C'):
        sos = a_weighting_filter(fs, w)
        assert np.all(sos[:, 3] == 1.0)
        for row in sos:
            assert np.all(np.abs(np.roots(row[3:])) < 1.0)
    n_lp = 2 if fs >= 29750.0 else 3   # the free fit of the f4 square from about 30 kHz (module notes)
    assert a_weighting_filter(fs).shape == (3 + n_lp, 6) and a_weighting_filter(fs, 'C').shape == (1 + n_lp, 6)


@pytest.mark.parametrize('fs', [29750.0, 32000.0, 32768.0, 44100.0, 48000.0, 88200.0, 96000.0])
def test_free_f4_fit_where_taken_is_more_accurate_than_the_square(fs):
    """Where the design takes the two-section free fit of the f4 square, the A and C cascades are
    within 0.001 dB of Annex E from 10 Hz to 0.46 fs, and no larger than with the squared fit."""
    from squeal_ros.detection import levels
    d = levels.weighting_design(fs)
    assert d.lp.shape == (2, 6)
    f = (np.arange(1000) + 0.5) * (levels.fit_top_hz(fs) / 1000.0)
    b, a = levels._magnitude_fit(1.0 / (1.0 + (f / levels._F4) ** 2), 2.0 * np.pi * f / fs, levels._LP_DEGREE)
    square = levels._assemble(fs, d.hp, levels._zpk_to_sos(np.tile(np.roots(b), 2), np.tile(np.roots(a), 2),
                                                           b[0] ** 2), d.r_num, d.r_den)
    got, old = levels._design_errors_db(d), levels._design_errors_db(square)
    assert max(got) < 0.001 and got[0] <= old[0] and got[1] <= old[1]


@pytest.mark.parametrize('fs', [44100.0, 48000.0])
def test_weightings_against_table_3_up_to_20_khz(fs):
    """A and C at the Table 3 frequencies up to 20 kHz: the table's values to their rounding
    (0.05 dB) plus 0.002 dB, far inside the class-1 limits."""
    got_a = _response_db(a_weighting_filter(fs), EXACT_HZ, fs)
    got_c = _response_db(a_weighting_filter(fs, 'C'), EXACT_HZ, fs)
    np.testing.assert_allclose(got_a, TABLE_A, atol=0.052)
    np.testing.assert_allclose(got_c, TABLE_C, atol=0.052)
    np.testing.assert_allclose(got_a, a_weighting_db(EXACT_HZ), atol=0.002)
    np.testing.assert_allclose(got_c, c_weighting_db(EXACT_HZ), atol=0.002)


def test_plain_bilinear_c_is_inside_class_1_but_uses_most_of_it():
    """Why C has a fitted f4 part: the bare bilinear C at 48 kHz, band by band above 4 kHz (the
    figures of the module notes), inside the class-1 limits but 2.7 dB low at 12.5 kHz."""
    w1, w4 = (2.0 * math.pi * f for f in (20.598997, 12194.217))
    z, p, k = signal.bilinear_zpk([0.0, 0.0], [-w1, -w1, -w4, -w4], 1.0, FS)
    nominal = np.array(sorted(CLASS_1_HIGH))
    exact = EXACT_HZ[[int(np.argmin(np.abs(EXACT_HZ - f))) for f in nominal]]
    _, h = signal.freqz_zpk(z, p, k, worN=np.concatenate(([1000.0], exact)), fs=FS)
    db = 20.0 * np.log10(np.abs(h[1:]) / abs(h[0])) + float(c_weighting_db(1000.0))
    err = db - c_weighting_db(exact)
    np.testing.assert_allclose(err[nominal >= 8000], [-0.53, -1.22, -2.74, -6.22, -15.67], atol=0.01)
    for f, e in zip(nominal, err):
        up, down = CLASS_1_HIGH[int(f)]
        assert e <= up and (down is None or e >= -down)
    fitted = _response_db(a_weighting_filter(FS, 'C'), exact, FS) - c_weighting_db(exact)
    assert np.max(np.abs(fitted)) < 0.002


def _random_tiled_roots(rng, degree):
    """Roots of a random real polynomial of the degree, inside the unit circle, each twice."""
    roots = []
    while len(roots) < degree:
        if degree - len(roots) >= 2 and rng.random() < 0.6:
            r, t = rng.uniform(0.05, 0.999), rng.uniform(0.01, np.pi - 0.01)
            roots += [r * np.exp(1j * t), r * np.exp(-1j * t)]
        else:
            roots.append(rng.uniform(-0.999, 0.999))
    return np.tile(np.roots(np.poly(roots)), 2)


def test_sections_pair_as_scipy_zpk2sos():
    """The design's own pairing against scipy.signal.zpk2sos ('nearest'): on the low-pass of every
    design rate and on random squared polynomials (real roots, conjugate pairs, both)."""
    from squeal_ros.detection import levels

    rng = np.random.default_rng(11)
    for fs in [8000.0, 11025.0, 16000.0, 22050.0, 32000.0, 44100.0, 48000.0, 88200.0, 96000.0]:
        lp = levels.weighting_design(fs).lp
        f = (np.arange(1000) + 0.5) * (levels.fit_top_hz(fs) / 1000.0)
        target = 1.0 / (1.0 + (f / levels._F4) ** 2)
        if lp.shape[0] == 3:   # the square of the fit of one pole
            b, a = levels._magnitude_fit(target, 2.0 * np.pi * f / fs, levels._LP_DEGREE)
            z, p, k = np.tile(np.roots(b), 2), np.tile(np.roots(a), 2), b[0] ** 2
        else:                  # the free fit of the square
            b, a = levels._magnitude_fit(target**2, 2.0 * np.pi * f / fs, 2 * levels._LP_FREE_HALF_DEGREE)
            z, p, k = np.roots(b), np.roots(a), b[0]
        ref = signal.zpk2sos(z, p, k)
        np.testing.assert_allclose(lp, ref, rtol=1e-14, atol=1e-15)
    for degree in (1, 2, 3, 4, 5):
        for _ in range(20):
            z, p = _random_tiled_roots(rng, degree), _random_tiled_roots(rng, degree)
            k = rng.uniform(0.1, 2.0)
            np.testing.assert_allclose(levels._zpk_to_sos(z, p, k), signal.zpk2sos(z, p, k), rtol=1e-14, atol=1e-15)
