"""Tonal rules: ECMA-418-1 TNR, ISO 1996-2 Annex K, gates, against closed forms."""
import numpy as np
import pytest

from squeal_ros.acoustics import P_REF_PA
from squeal_ros.detection import synthetic as syn
from squeal_ros.detection.spectrum import SpectrumConfig, StreamingSpectrum
from squeal_ros.detection.tonal import (
    TonalAnalyzer,
    TonalConfig,
    critical_band_edges_hz,
    critical_bandwidth_hz,
    third_octave_criterion_db,
    third_octave_excess_db,
    tnr_criterion_db,
    tone_to_noise_ratio,
)
from squeal_ros.validation import ParameterError

FS = 48000.0


def test_critical_bandwidth_and_edges():
    # Zwicker-Terhardt: 25 + 75 (1 + 1.4 f_kHz^2)^0.69
    assert critical_bandwidth_hz(1000.0) == pytest.approx(25 + 75 * 2.4**0.69, rel=1e-12)
    assert float(critical_bandwidth_hz(1000.0)) == pytest.approx(162.2, abs=0.1)
    assert float(critical_bandwidth_hz(100.0)) == pytest.approx(100.7, abs=0.1)  # about 100 Hz at low f
    f = np.array([500.0, 1000.0, 4000.0, 9000.0])
    lo, hi = critical_band_edges_hz(f)
    np.testing.assert_allclose(lo * hi, f * f, rtol=1e-12)  # geometric centre
    np.testing.assert_allclose(hi - lo, critical_bandwidth_hz(f), rtol=1e-12)


def test_tnr_criterion_ecma_418_1():
    np.testing.assert_allclose(tnr_criterion_db([1000.0, 2500.0, 10000.0]), 8.0)
    assert float(tnr_criterion_db(500.0)) == pytest.approx(8.0 + 8.33 * np.log10(2.0), abs=1e-12)
    assert float(tnr_criterion_db(100.0)) == pytest.approx(16.33, abs=1e-12)
    assert float(tnr_criterion_db(999.999)) == pytest.approx(8.0, abs=1e-4)  # continuous at 1 kHz


def test_annex_k_criterion_and_excess():
    centres = 1000.0 * 10.0 ** (np.array([-16, -9, -5, -4, -3, 10, 11]) / 10.0)  # 25, 125.9, 316, 398, 501, 10k, 12.6k
    crit = third_octave_criterion_db(centres)
    np.testing.assert_array_equal(crit[:6], [15.0, 15.0, 8.0, 8.0, 5.0, 5.0])
    assert np.isnan(crit[6])
    lv = np.array([[60.0, 62.0, 75.0, 66.0, 64.0], [60.0, 60.0, 60.0, 60.0, 60.0]])
    ex = third_octave_excess_db(lv)
    np.testing.assert_allclose(ex[0, 1:-1], [62 - 75, 75 - 66, 66 - 75])
    assert np.isnan(ex[0, 0]) and np.isnan(ex[0, -1])
    np.testing.assert_allclose(ex[1, 1:-1], 0.0)


def test_tnr_of_an_exact_spectrum():
    # flat noise of N0 per bin plus a tone of power W spread over the Hann main lobe
    df = 2.0
    f = np.arange(0, 12000, df)
    n0 = 1e-6
    p = np.full(f.size, n0)
    k = int(3000 / df)
    w_tone = 4e-4
    lobe = np.array([0.0, 0.25, 1.0, 0.25, 0.0]) / 1.5
    p[k - 2:k + 3] += w_tone * lobe
    tnr, tone, noise = tone_to_noise_ratio(p, f, [k])
    # W_n = N0 * critical bandwidth in bins; W_t = the tone alone (its bins' noise removed)
    assert noise[0] == pytest.approx(n0 * critical_bandwidth_hz(3000.0) / df, rel=1e-9)
    assert tone[0] == pytest.approx(w_tone, rel=1e-9)
    assert tnr[0] == pytest.approx(10 * np.log10(w_tone / noise[0]), abs=1e-9)
    with pytest.raises(ParameterError, match='peak_bins'):
        tone_to_noise_ratio(p, f, [1])


def spectra(x, **kw):
    sp = StreamingSpectrum(SpectrumConfig(FS, **kw))
    frames = sp.push(x)
    return sp, np.vstack([fr.power_pa2 for fr in frames]), np.vstack([fr.band_levels_db for fr in frames])


def test_tone_in_white_noise_frequency_level_and_tnr():
    rng = np.random.default_rng(1)
    f0 = 2345.6
    x = syn.tone(4.0, FS, f0, 80.0)
    sigma = 0.05  # white noise, PSD = sigma^2 / (FS/2) per Hz
    x = x + sigma * rng.standard_normal(x.size)
    sp, p, b = spectra(x)
    an = TonalAnalyzer(TonalConfig(), sp.frequencies_hz, sp.band_centres_hz)
    c = an.analyse(p, b)
    assert len(c) == p.shape[0]  # one tone per frame, nothing else
    assert np.max(np.abs(c.frequency_hz - f0)) < 0.1 * sp.bin_spacing_hz
    assert np.mean(c.level_db) == pytest.approx(80.0, abs=0.2)
    expected_tnr = 10 * np.log10(syn.amplitude_from_level(80.0) ** 2 / 2
                                 / (sigma**2 / (FS / 2) * float(critical_bandwidth_hz(f0))))
    assert np.mean(c.tnr_db) == pytest.approx(expected_tnr, abs=0.5)
    np.testing.assert_allclose(c.tnr_criterion_db, 8.0)



def test_a_nan_bin_beside_a_peak_makes_no_candidate():
    # A NaN bin after a peak (the bin a local maximum must not fall short of) leaves that peak's
    # tone and band sums NaN: no candidate there, the other frames and tones as without it.
    rng = np.random.default_rng(3)
    x = syn.tone(2.0, FS, 2345.6, 80.0) + syn.tone(2.0, FS, 5678.9, 78.0) + 0.05 * rng.standard_normal(int(2.0 * FS))
    sp, p, b = spectra(x)
    an = TonalAnalyzer(TonalConfig(), sp.frequencies_hz, sp.band_centres_hz)
    clean = an.analyse(p, b)
    assert len(clean) == 2 * p.shape[0]
    k = int(np.argmax(p[3] * (sp.frequencies_hz < 4000.0)))   # the 2345.6 Hz peak of frame 3
    q = p.copy()
    q[3, k + 1] = np.nan
    c = an.analyse(q, b)
    lost = (clean.row == 3) & (clean.frequency_hz < 4000.0)
    assert lost.sum() == 1
    for name in ('row', 'frequency_hz', 'level_db', 'tnr_db', 'band_excess_db'):
        np.testing.assert_array_equal(getattr(c, name), getattr(clean, name)[~lost])


def test_rules_switch_and_combine():
    # tones of several prominences in rolling noise: 'any' is the union, 'all' the intersection
    x = syn.rolling_noise(4.0, FS, 80.0, 2)
    for f0, lv in ((700.0, 74.0), (1500.0, 70.0), (3100.0, 68.0), (6000.0, 58.0), (7300.0, 60.0)):
        x = x + syn.tone(4.0, FS, f0, lv)
    sp, p, b = spectra(x)

    def found(**kw):
        c = TonalAnalyzer(TonalConfig(**kw), sp.frequencies_hz, sp.band_centres_hz).analyse(p, b)
        return {(int(r), round(float(f))) for r, f in zip(c.row, c.frequency_hz)}, c

    tnr_only, c_tnr = found(use_third_octave=False)
    band_only, c_band = found(use_tnr=False)
    assert tnr_only and band_only and tnr_only != band_only
    assert np.all(c_tnr.tnr_db >= c_tnr.tnr_criterion_db)
    assert np.all(c_band.band_excess_db >= c_band.band_criterion_db)
    assert found(combine='any')[0] == tnr_only | band_only
    assert found(combine='all')[0] == tnr_only & band_only
    loud, _ = found(min_level_db=72.0)
    assert loud and all(abs(f - 700) <= 1 for _, f in loud)
    with pytest.raises(ParameterError, match='use_tnr'):
        TonalConfig(use_tnr=False, use_third_octave=False)


def test_no_tones_in_noise_and_band_limits():
    rng = np.random.default_rng(5)
    x = syn.rolling_noise(20.0, FS, 85.0, rng)
    # a loud tone below 400 Hz is outside the search band
    x = x + syn.tone(20.0, FS, 300.0, 90.0)
    sp, p, b = spectra(x)
    c = TonalAnalyzer(TonalConfig(), sp.frequencies_hz, sp.band_centres_hz).analyse(p, b)
    assert len(c) == 0
    c_low = TonalAnalyzer(TonalConfig(f_min_hz=200.0), sp.frequencies_hz, sp.band_centres_hz).analyse(p, b)
    near = np.abs(c_low.frequency_hz - 300.0) < 1.0
    assert np.array_equal(np.unique(c_low.row[near]), np.arange(p.shape[0]))


def test_max_tones_per_frame_keeps_the_loudest():
    x = sum(syn.tone(2.0, FS, 1000.0 + 500.0 * i, 60.0 + i) for i in range(8))
    x = x + syn.rolling_noise(2.0, FS, 60.0, 9)
    sp, p, b = spectra(x)
    c = TonalAnalyzer(TonalConfig(max_tones_per_frame=3), sp.frequencies_hz, sp.band_centres_hz).analyse(p, b)
    assert len(c) == 3 * p.shape[0]
    assert set(np.round(c.frequency_hz, -1)) == {3500.0, 4000.0, 4500.0}
    assert np.all(np.diff(c.row) >= 0)
    assert c.level_db.max() < 10 * np.log10(syn.amplitude_from_level(67.5) ** 2 / 2 / P_REF_PA**2)


def wandering_tone(duration_s, fs, centre_hz, deviation_hz, rate_hz, level_db):
    """A tone whose frequency wanders as ``centre + deviation sin(2 pi rate t)`` (exact phase), Pa."""
    t = np.arange(int(round(duration_s * fs))) / fs
    phase = 2.0 * np.pi * centre_hz * t - deviation_hz / rate_hz * np.cos(2.0 * np.pi * rate_hz * t)
    return syn.amplitude_from_level(level_db) * np.sin(phase)


def test_band_rule_sees_a_tone_that_wanders_within_the_frame():
    # A squeal tone wandering +-40 Hz at 8 Hz around 3.3 kHz (1.2 %): over one 0.171 s frame its
    # power spreads over about 2 (40 + 8) = 96 Hz (Carson), 16 bins, so the bins 7 and 10 away from
    # its peak lie in its own skirt and the +-4 bins counted as tone miss much of it: the TNR falls
    # below 8 dB. The whole spread lies inside the 3150 Hz one-third-octave band (2818-3548 Hz),
    # 25 dB over the noise in the critical band: the band exceeds both neighbours by far more than
    # the 5 dB of Annex K, and the band rule must find the tone wherever its peak holds half of the
    # band (the rule's own condition): in 4 frames of 5. In the fifth (every 0.25 s = 2 periods of
    # the wander) the power splits between the two turning points of the sweep, 58 Hz apart, and
    # the +-4 bins around either hold just under half.
    a = syn.amplitude_from_level(80.0)
    x = wandering_tone(3.0, FS, 3300.0, 40.0, 8.0, 80.0)
    x = x + syn.scale_to_snr(syn.rolling_noise(3.0, FS, 60.0, 4), FS, a * a / 2, 25.0, tone_frequency_hz=3300.0)
    sp, p, b = spectra(x)
    band = int(np.argmin(np.abs(sp.band_centres_hz - 3162.3)))
    excess = third_octave_excess_db(b)[:, band]
    assert np.all(excess >= 5.0 + 10.0), excess.min()     # the band rule's premise, with margin
    peak = np.argmax(np.where(np.abs(sp.frequencies_hz - 3300.0) <= 60.0, p, 0.0), axis=1)
    tnr = np.array([tone_to_noise_ratio(p[i], sp.frequencies_hz, [peak[i]])[0][0] for i in range(p.shape[0])])
    assert np.median(tnr) < 8.0, tnr                       # the narrowband rule alone misses it
    c = TonalAnalyzer(TonalConfig(), sp.frequencies_hz, sp.band_centres_hz).analyse(p, b)
    near = np.abs(c.frequency_hz - 3300.0) <= 60.0
    hit = np.unique(c.row[near])
    assert hit.size >= 0.75 * p.shape[0], (hit.size, p.shape[0])
    assert np.all(c.band_excess_db[near & (c.tnr_db < c.tnr_criterion_db)] >= 5.0)
    # and with the band rule switched off, the frames the TNR misses stay empty
    c_tnr = TonalAnalyzer(TonalConfig(use_third_octave=False), sp.frequencies_hz, sp.band_centres_hz).analyse(p, b)
    assert np.all(c_tnr.tnr_db >= c_tnr.tnr_criterion_db)
    assert np.unique(c_tnr.row[np.abs(c_tnr.frequency_hz - 3300.0) <= 60.0]).size < hit.size


def test_hann_offset_of_the_candidates_is_interpolate_peaks():
    # The tonal analyser takes the peak offset from its own Grandke estimate: the same numbers as
    # interpolate_peak on the spectrum, and the true frequency of on- and off-bin sines.
    from squeal_ros.detection.tonal import _hann_offset_bins

    fs = 48000.0
    sp = StreamingSpectrum(SpectrumConfig(sample_rate_hz=fs, precision='double'))
    t = np.arange(sp.nfft) / fs
    for f0 in (1000.0 + sp.bin_spacing_hz * d for d in (0.0, 0.13, 0.5, 0.77, -0.31)):
        p = sp.push(np.sin(2 * np.pi * f0 * t))[0].power_pa2
        sp.reset()
        k = np.array([int(np.argmax(p))])
        d = _hann_offset_bins(p[k - 1], p[k], p[k + 1])
        freq, _ = sp.interpolate_peak(p, k)
        assert d[0] == pytest.approx((freq[0] - sp.frequencies_hz[0]) / sp.bin_spacing_hz - k[0], abs=1e-9)
        assert sp.frequencies_hz[k[0]] + d[0] * sp.bin_spacing_hz == pytest.approx(f0, abs=0.01 * sp.bin_spacing_hz)


def test_masking_index_of_iso_pas_20065():
    from squeal_ros.detection.tonal import masking_index_db
    # a_v = -2 - lg(1 + (f / 502)^2.5): about -2 dB at low frequencies, -6 dB at 20 kHz (ISO/PAS 20065)
    assert float(masking_index_db(50.0)) == pytest.approx(-2.0, abs=0.01)
    assert float(masking_index_db(20000.0)) == pytest.approx(-6.0, abs=0.01)
    assert float(masking_index_db(1000.0)) == pytest.approx(-2.0 - np.log10(1.0 + (1000.0 / 502.0) ** 2.5), abs=1e-12)
    assert np.all(np.diff(masking_index_db(np.geomspace(50.0, 20000.0, 50))) < 0.0)


def test_masked_noise_reads_the_noise_under_a_wandering_tone():
    from scipy.optimize import brentq

    from squeal_ros.detection.tonal import masked_noise_per_bin
    rng = np.random.default_rng(7)
    m = 2e-6
    lines = m * rng.exponential(size=(400, 90))   # Gaussian noise: exponential line powers
    got = np.array([masked_noise_per_bin(row, 45) for row in lines])
    # On pure noise the 6 dB exclusion settles where the mean of the lines under 4 r equals r
    # (mean of an exponential truncated at c: 1 - c e^-c / (1 - e^-c)): about 10 % low.
    r = brentq(lambda r: r - (1.0 - 4.0 * r * np.exp(-4.0 * r) / (1.0 - np.exp(-4.0 * r))), 0.5, 1.0)
    assert np.median(got) / m == pytest.approx(r, rel=0.03)
    assert 0.85 < r < 0.95
    # The skirt of a tone wandering over 20 of the lines, 20 dB over the noise: the plain mean is
    # 8 dB high, the masked one reads the noise of the other 70 lines (their mean scatters by
    # 0.5 dB from row to row).
    skirt = lines.copy()
    skirt[:, 35:55] += 100.0 * m
    got_skirt = np.array([masked_noise_per_bin(row, 45) for row in skirt])
    alone = np.array([masked_noise_per_bin(np.concatenate((row[:35], row[55:])), 35) for row in lines])
    assert 10 * np.log10(np.mean(skirt) / m) > 8.0
    assert np.max(np.abs(10 * np.log10(got_skirt / alone))) < 0.5
    assert abs(10 * np.log10(np.median(got_skirt) / (r * m))) < 0.2
    # fewer than 5 lines would remain on a side: the last mean is kept
    few = np.array([1.0, 1.0, 1.0, 100.0, 1.0, 1.0])
    assert masked_noise_per_bin(few, 3) == pytest.approx(np.mean(few))
    assert np.isnan(masked_noise_per_bin(np.zeros(0), 0))


def continuation_scene(f0, tnr_db, seed, fm_hz=0.0):
    """A tone at ``f0`` with tone-to-noise ratio ``tnr_db`` in its critical band of white noise (its
    frequency wandering +- fm_hz at 8 Hz), the analyser and the frames' powers."""
    rng = np.random.default_rng(seed)
    d = 2.0
    x = wandering_tone(d, FS, f0, fm_hz, 8.0, 80.0) if fm_hz else syn.tone(d, FS, f0, 80.0)
    w_t = syn.amplitude_from_level(80.0) ** 2 / 2
    psd = w_t / 10 ** (tnr_db / 10) / float(critical_bandwidth_hz(f0))   # Pa^2 per Hz
    x = x + np.sqrt(psd * FS / 2) * rng.standard_normal(x.size)
    sp, p, b = spectra(x)
    return TonalAnalyzer(TonalConfig(), sp.frequencies_hz, sp.band_centres_hz), p[2:-2], b[2:-2]


@pytest.mark.parametrize('f0', [1000.0, 3300.0])
def test_continuations_follow_an_audible_tone_below_the_criterion(f0):
    from squeal_ros.detection.tonal import masking_index_db
    a_v = float(masking_index_db(f0))
    # dL = TNR - a_v: 3 dB over the just audible tone, still 4-6 dB under the 8 dB criterion
    an, p, b = continuation_scene(f0, a_v + 3.0, 11)
    assert len(an.analyse(p, b).select(np.abs(an.analyse(p, b).frequency_hz - f0) < 30.0)) == 0
    held = [h for h in (an.continuations(row, [f0 + 7.0], [30.0])[0] for row in p) if h is not None]
    assert len(held) >= 0.8 * p.shape[0]
    f = np.array([h[0] for h in held])
    # the centroid of the lines 6 dB over the noise: within half a line (2.9 Hz), a few noise lines
    # in the run pull it
    df = float(an.df)
    assert np.max(np.abs(f - f0)) < 0.5 * df and np.sqrt(np.mean((f - f0) ** 2)) < 0.15 * df
    # W_t and W_t / W_G on average (the 33 overlapping frames scatter by about 0.7 dB): the tone's
    # 80 dB and the TNR set, 0.46 dB higher as the masked noise reads 10 % low
    power_db = 10 * np.log10(np.mean([10 ** (h[1] / 10) for h in held]))
    tnr_db = 10 * np.log10(np.mean([10 ** (h[3] / 10) for h in held]))
    assert power_db == pytest.approx(80.0, abs=1.0)
    assert tnr_db == pytest.approx(a_v + 3.0 + 0.46, abs=1.5)
    # 6 dB further down (3 dB under the just audible tone) few frames continue it: at 1 kHz the
    # critical band holds 19 noise lines besides the tone's, so a frame's masked noise scatters by
    # about 25 %; at 3.3 kHz 82 lines
    an, p, b = continuation_scene(f0, a_v - 3.0, 12)
    n_held = sum(an.continuations(row, [f0], [30.0])[0] is not None for row in p)
    assert n_held <= {1000.0: 0.25, 3300.0: 0.2}[f0] * p.shape[0]
    an, p, b = continuation_scene(f0, a_v - 6.0, 12)
    n_held = sum(an.continuations(row, [f0], [30.0])[0] is not None for row in p)
    assert n_held <= {1000.0: 0.1, 3300.0: 0.0}[f0] * p.shape[0]
    # the gate bounds the search; the gate's largest line must be a maximum of its own
    an, p, b = continuation_scene(f0, a_v + 10.0, 13)
    assert all(an.continuations(row, [f0 + 60.0], [30.0]) == [None] for row in p)
    off = TonalAnalyzer(TonalConfig(continue_audibility_db=None), an.frequencies_hz, an.band_centres_hz)
    assert all(off.continuations(row, [f0], [30.0]) == [None] for row in p)


def test_continuations_of_noise_alone_are_rare():
    rng = np.random.default_rng(5)
    x = 0.05 * rng.standard_normal(int(20 * FS))
    sp, p, b = spectra(x)
    an = TonalAnalyzer(TonalConfig(), sp.frequencies_hz, sp.band_centres_hz)
    gates = [1000.0, 2000.0, 3300.0, 6000.0]
    hits = np.array([[h is not None for h in an.continuations(row, gates, [30.0] * 4)] for row in p])
    # per line and frame 1e-3 at 1 kHz, 1e-5 at 2 kHz (with the masked noise 10 % low; see
    # TonalAnalyzer.continuations), over the gate's 11 lines
    assert hits[:, 0].mean() < 0.03 and hits[:, 1:].sum() <= 1, hits.mean(axis=0)


def test_continuation_frequency_of_a_wandering_tone_is_its_mean_frequency():
    # +-40 Hz at 8 Hz around 3.3 kHz, TNR 10 dB: within a frame the largest line lies anywhere in
    # the sweep. The first moment of a power spectrum is the mean instantaneous frequency weighted
    # by the squared window (for a constant amplitude), computed here from the sweep itself.
    rng = np.random.default_rng(17)
    x = wandering_tone(2.0, FS, 3300.0, 40.0, 8.0, 80.0)
    w_t = syn.amplitude_from_level(80.0) ** 2 / 2
    psd = w_t / 10 ** (10.0 / 10) / float(critical_bandwidth_hz(3300.0))
    x = x + np.sqrt(psd * FS / 2) * rng.standard_normal(x.size)
    sp = StreamingSpectrum(SpectrumConfig(FS))
    an = TonalAnalyzer(TonalConfig(), sp.frequencies_hz, sp.band_centres_hz)
    n = sp.nfft
    w2 = (0.5 - 0.5 * np.cos(2 * np.pi * np.arange(n) / n)) ** 2
    err, peak_err = [], []
    for fr in sp.push(x):
        t = (round(fr.time_s * FS) - n // 2 + np.arange(n)) / FS
        if t[0] < 0.0 or t[-1] > 2.0:
            continue
        mean_hz = float(np.sum(w2 * (3300.0 + 40.0 * np.sin(2 * np.pi * 8.0 * t))) / np.sum(w2))
        held = an.continuations(fr.power_pa2, [3300.0], [45.0])[0]
        assert held is not None
        err.append(held[0] - mean_hz)
        gate = np.abs(sp.frequencies_hz - 3300.0) <= 45.0
        peak_err.append(sp.frequencies_hz[np.argmax(np.where(gate, fr.power_pa2, 0.0))] - mean_hz)
    rms, peak_rms = np.sqrt(np.mean(np.square(err))), np.sqrt(np.mean(np.square(peak_err)))
    assert len(err) >= 30 and rms < 4.0 and peak_rms > 12.0, (rms, peak_rms)   # measured 2.8 and 18 Hz


def test_harmonic_comb_of_a_low_fundamental():
    from squeal_ros.detection.tonal import harmonic_comb
    rng = np.random.default_rng(4)
    # a voice at 150 Hz: harmonics 3-7 with 1 Hz estimation errors, and 3-14
    for ks in (range(3, 8), range(3, 15)):
        f = [k * 150.0 + rng.uniform(-1.0, 1.0) for k in ks]
        assert harmonic_comb(f, 400.0) == [True] * len(f)
    # a horn's lower note at 370 Hz: its harmonics 2-5 (740-1850 Hz)
    assert harmonic_comb([740.0, 1110.0, 1480.0, 1850.0], 400.0) == [True] * 4
    # a squeal at 470 Hz with its harmonics: spaced by its own frequency, in the band
    assert harmonic_comb([470.0, 940.0, 1410.0, 1880.0], 400.0) == [False] * 4
    # the tones of a real squeal (kreischen.wav): wheel modes, inharmonic
    assert harmonic_comb([1605.0, 2590.0, 3308.0, 5290.0, 6616.0], 400.0) == [False] * 5
    # three tones equally spaced high in the series (a tone with amplitude-modulation sidebands 50 Hz
    # away fits the multiples 65-67 of 50.0 Hz to 0.8 Hz; 2000/2300/2600 those of 287.5 Hz to 4 %):
    # no comb, it does not start at the fundamental's first harmonics in the band
    assert harmonic_comb([3250.0, 3300.0, 3350.0], 400.0) == [False] * 3
    assert harmonic_comb([2000.0, 2300.0, 2600.0], 400.0) == [False] * 3
    # a gap leaves runs of two: no comb of three; a squeal tone beside a comb keeps its place
    assert harmonic_comb([450.0, 600.0, 900.0, 1050.0], 400.0) == [False] * 4
    assert harmonic_comb([450.0, 600.0, 750.0, 3307.0], 400.0) == [True, True, True, False]
    # too few tones, and the tolerance (3 % of 150 Hz: 4.5 Hz)
    assert harmonic_comb([450.0, 600.0], 400.0) == [False, False]
    assert harmonic_comb([450.0, 600.0, 756.0], 400.0) == [False] * 3
    assert harmonic_comb([450.0, 600.0, 753.0], 400.0) == [True] * 3


def test_a_voice_is_no_squeal():
    # Syllables of a voice at 110-230 Hz gliding +-15 %, 24 harmonics, 80 dB, in 65 dB rolling noise:
    # its harmonics pass the tonal rules in most frames and made squeal for most of 30 s.
    from squeal_ros.detection.detector import Detector, DetectorConfig
    rng = np.random.default_rng(0)
    d = 30.0
    n = int(d * FS)
    t = np.arange(n) / FS
    x = np.zeros(n)
    s = 0.5
    while s < d - 0.5:
        dur, f0, glide = rng.uniform(0.15, 0.45), rng.uniform(110.0, 230.0), rng.uniform(-0.15, 0.15)
        m = (t >= s) & (t < s + dur)
        tt = t[m] - s
        phase = 2 * np.pi * np.cumsum(f0 * (1 + glide * tt / dur)) / FS
        x[m] += np.sin(np.pi * tt / dur) ** 2 * sum(np.sin(k * phase) / k for k in range(1, 25))
        s += dur + rng.uniform(0.02, 0.15) + (rng.uniform(0.3, 0.8) if rng.random() < 0.15 else 0.0)
    x = x * syn.amplitude_from_level(80.0) / np.sqrt(np.mean(x * x)) + syn.rolling_noise(d, FS, 65.0, 0)

    def squeal_s(config):
        det = Detector(config)
        events = det.push(x).events + det.finish().events
        return sum(e.end_s - e.start_s for e in events if e.kind == 'squeal')

    assert squeal_s(DetectorConfig(tonal=TonalConfig(comb_min_members=None))) > 15.0
    assert squeal_s(DetectorConfig()) < 1.0   # a syllable or two, 0.5 s, of 30 s


def test_comb_config_errors():
    with pytest.raises(ParameterError, match='tonal.comb_min_members'):
        TonalConfig(comb_min_members=1)
    with pytest.raises(ParameterError, match='tonal.comb_tolerance'):
        TonalConfig(comb_tolerance=0.5)
