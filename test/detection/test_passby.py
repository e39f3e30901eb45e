"""Pass-by levels against independent computations (IEC 61672-1 definitions, Parseval)."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from squeal_ros.acoustics import P_REF_PA, a_weighting_db, c_weighting_db, third_octave_edges_hz
from squeal_ros.detection import synthetic as syn
from squeal_ros.detection.passby import (
    PassByMeter,
    dominant_tones,
    format_summary,
    summarise,
    summary_csv_rows,
    union_duration_s,
)
from squeal_ros.validation import ParameterError

FS = 48000.0


def meter_of(x, fs=FS, block=4800):
    m = PassByMeter(fs)
    for i in range(0, x.size, block):
        m.push(x[i:i + block])
    m.finish()
    return m


def sine(f, amp, dur, fs=FS, ramp=0.05):
    t = np.arange(int(dur * fs)) / fs
    g = np.clip(np.minimum(t, dur - t) / ramp, 0, 1)
    return amp * np.sin(2 * np.pi * f * t) * (0.5 - 0.5 * np.cos(np.pi * g))


@pytest.mark.parametrize('f', [125.0, 1000.0, 4000.0])
def test_laeq_and_lcpeak_of_steady_sines(f):
    amp = 0.5  # Pa
    x = np.zeros(int(4 * FS))
    x[int(FS):int(3 * FS)] = sine(f, amp, 2.0)
    lv = meter_of(x).levels(1.2, 2.8)   # inside the steady part, away from the ramps
    expected = 20 * math.log10(amp / math.sqrt(2) / P_REF_PA) + float(a_weighting_db(f))
    assert lv['laeq_db'] == pytest.approx(expected, abs=0.03)
    # LCpeak is the sampled peak: between the true peak and cos(pi f / fs) of it (samples straddling the crest)
    true_peak = 20 * math.log10(amp / P_REF_PA) + float(c_weighting_db(f))
    assert true_peak + 20 * math.log10(math.cos(math.pi * f / FS)) - 0.02 <= lv['lcpeak_db'] <= true_peak + 0.02
    # LAFmax of a steady tone is its LAeq (ripple of the 125 ms average of sin^2: < 0.01 dB)
    assert lv['lafmax_db'] == pytest.approx(expected, abs=0.05)


def test_lafmax_of_a_tone_burst_follows_the_exponential():
    """A 1 kHz burst of 0.2 s: LAF peaks at P^2/2 (1 - exp(-T/tau)), tau = 0.125 s (IEC 61672-1)."""
    amp, dur = 1.0, 0.2
    x = np.zeros(int(2 * FS))
    x[int(0.5 * FS):int(0.5 * FS) + int(dur * FS)] = amp * np.sin(2 * np.pi * 1000 * np.arange(int(dur * FS)) / FS)
    lv = meter_of(x).levels()
    expected = 20 * math.log10(amp / math.sqrt(2) / P_REF_PA) + 10 * math.log10(1 - math.exp(-dur / 0.125))
    assert lv['lafmax_db'] == pytest.approx(expected, abs=0.05)
    assert expected < 94.0 - 1.0  # the burst is shorter than the exponential settles: LAFmax below its level


def test_lcpeak_of_a_single_pulse_is_its_c_weighted_peak():
    """Z peak independent check: a 4 kHz 5-cycle sine burst's C-weighted peak from an FFT-domain filter."""
    n = int(FS)
    x = np.zeros(n)
    k = np.arange(int(5 * FS / 4000))
    x[20000:20000 + k.size] = 2.0 * np.sin(2 * np.pi * 4000 * k / FS) * np.hanning(k.size)
    spec = np.fft.rfft(x)
    f = np.fft.rfftfreq(n, 1 / FS)
    with np.errstate(divide='ignore'):
        g = 10 ** (c_weighting_db(f) / 20)
    g[0] = 0.0
    y = np.fft.irfft(spec * g, n)  # zero-phase C weighting: |peak| differs only by the filter's phase
    lv = meter_of(x).levels()
    assert lv['lcpeak_db'] == pytest.approx(20 * math.log10(np.max(np.abs(y)) / P_REF_PA), abs=0.5)


def test_band_leq_of_a_sine_falls_in_its_band():
    m = meter_of(sine(1000.0, 1.0, 3.0))
    lv = m.levels()
    bands = np.array([-np.inf if v is None else v for v in lv['bands_leq_db']])
    k = m.band_of(1000.0)
    assert m.band_nominal_hz[k] == 1000.0 and int(np.argmax(bands)) == k
    total = 10 * math.log10(np.mean(sine(1000.0, 1.0, 3.0) ** 2) / P_REF_PA**2)
    assert bands[k] == pytest.approx(total, abs=0.05)
    assert bands[k - 1] < total - 20 and bands[k + 1] < total - 20


def test_pink_noise_gives_equal_band_levels_and_bands_add_to_the_energy():
    fs, dur = 32768.0, 30.0
    rng = np.random.default_rng(7)
    n = int(fs * dur)
    spec = np.fft.rfft(rng.standard_normal(n))
    f = np.fft.rfftfreq(n, 1 / fs)
    spec[1:] /= np.sqrt(f[1:])   # PSD ~ 1/f: equal energy per constant-percentage band
    spec[0] = 0.0
    x = np.fft.irfft(spec, n)
    x *= 0.2 / np.std(x)
    m = meter_of(x, fs)
    lv = m.levels()
    bands = np.array(lv['bands_leq_db'], float)
    assert np.ptp(bands) < 0.8   # BT >= 23 Hz x 30 s: 0.2 dB scatter per band
    # Independent: the periodogram of the whole record summed inside the exact IEC 61260-1 edges.
    lo, hi = third_octave_edges_hz(m.band_centres_hz)
    p = np.abs(np.fft.rfft(x)) ** 2 * 2 / n**2
    ref = [10 * math.log10(p[(f >= a) & (f < b)].sum() / P_REF_PA**2) for a, b in zip(lo, hi)]
    assert np.max(np.abs(bands - ref)) < 0.15


def test_white_noise_bands_rise_one_third_octave_and_energy_is_conserved():
    """White noise: band level rises 10 lg(2^(1/3)) = 1.0 dB per band; Parseval over all frames."""
    rng = np.random.default_rng(3)
    x = rng.standard_normal(int(20 * FS)) * 0.1
    m = meter_of(x, block=7777)
    bands = np.array(m.levels()['bands_leq_db'], float)
    slope = np.polyfit(np.arange(bands.size), bands, 1)[0]
    assert slope == pytest.approx(1.0, abs=0.05)
    # energy of all frames and all bins (not just the bands) equals the record's: check via the 100 Hz..10 kHz
    # band sum against the exact band energy of the periodogram
    f = np.fft.rfftfreq(x.size, 1 / FS)
    p = np.abs(np.fft.rfft(x)) ** 2 * 2 / x.size**2
    lo, hi = third_octave_edges_hz(m.band_centres_hz)
    band_total = p[(f >= lo[0]) & (f < hi[-1])].sum()
    ours = np.sum(10 ** (bands / 10)) * P_REF_PA**2
    assert 10 * math.log10(ours / band_total) == pytest.approx(0.0, abs=0.05)


def test_results_do_not_depend_on_block_size_and_history_bounds_memory():
    x = syn.rolling_noise(6.0, FS, 75.0, 1) + syn.tone(6.0, FS, 2000.0, 80.0, start_s=2.0, end_s=4.0)
    a, b = meter_of(x, block=4800), meter_of(x, block=1001)
    for lv_a, lv_b in ((a.levels(), b.levels()), (a.levels(2.0, 4.0), b.levels(2.0, 4.0))):
        for key in ('laeq_db', 'lafmax_db', 'lcpeak_db'):
            assert lv_a[key] == pytest.approx(lv_b[key], abs=1e-9)
        assert np.allclose(lv_a['bands_leq_db'], lv_b['bands_leq_db'], atol=1e-9)
    m = PassByMeter(8000.0, history_s=2.0)
    for _ in range(300):   # 300 s: 30,000 slots and 2,343 frames if all were kept
        m.push(np.ones(8000) * 0.01)
    assert m._slots.shape[1] <= 1024 and m._frames.shape[0] <= 1024
    assert m.levels(298.0)['laeq_db'] is not None
    with pytest.raises(ParameterError, match='end_s'):
        m.levels(10.0, 20.0)


def test_bands_above_nyquist_are_not_reported():
    m = meter_of(np.random.default_rng(1).standard_normal(16000) * 0.1, fs=16000.0)
    d = dict(zip(m.band_nominal_hz, m.levels()['bands_leq_db']))
    assert d[6300.0] is not None and d[8000.0] is None and d[10000.0] is None


def ev(a, b, kind='squeal', f=2000.0, level=80.0):
    return SimpleNamespace(start_s=a, end_s=b, kind=kind, frequency_hz=f, level_db=level)


def test_durations_shares_tones_and_event_levels():
    assert union_duration_s([(0, 2), (1, 3), (5, 6), (8, 20)], 0, 10) == pytest.approx(6.0)
    x = syn.rolling_noise(10.0, FS, 60.0, 2) + syn.tone(10.0, FS, 2000.0, 85.0, start_s=2.0, end_s=6.0)
    m = meter_of(x)
    events = [ev(2.0, 4.0, f=1995.0), ev(3.9, 6.0, f=2010.0, level=85.0), ev(7.0, 7.5, 'flanging', 5000.0, 60.0),
              ev(8.0, 8.5, f=800.0, level=60.0)]
    s = summarise(m, events, 'dB re 20 uPa')
    assert s.squeal_duration_s == pytest.approx(4.5) and s.squeal_share == pytest.approx(0.45)
    assert s.flanging_duration_s == pytest.approx(0.5)
    assert len(s.tones) == 2 and s.tones[0]['n_events'] == 2 and s.tones[0]['duration_s'] == pytest.approx(4.0)
    assert s.tones[0]['frequency_hz'] == pytest.approx((1995 * 2 + 2010 * 2.1) / 4.1)
    e0 = s.events[0]
    assert e0['band_hz'] == 2000.0
    tone_db = 85.0 + float(a_weighting_db(2000.0))
    assert e0['lafmax_db'] == pytest.approx(tone_db, abs=0.3)
    assert e0['band_leq_db'] == pytest.approx(85.0, abs=0.3)
    # per train: an interval of the stream
    t = summarise(m, events, 'dB re 20 uPa', label='train 1', start_s=1.0, end_s=5.0)
    assert t.squeal_duration_s == pytest.approx(3.0) and t.squeal_share == pytest.approx(0.75)
    d = s.to_dict()
    assert d['level_reference'] == 'dB re 20 uPa' and d['third_octave_leq_db']['2000'] == pytest.approx(
        85.0 + 10 * math.log10(0.4), abs=0.3)   # the tone is on for 4 s of 10
    rows = summary_csv_rows([s, t])
    assert rows[0][:3] == ['label', 'level_reference', 'start_s'] and rows[0][-1] == 'Leq_10000Hz'
    assert len(rows) == 3 and rows[2][0] == 'train 1'
    text = format_summary(s)
    assert 'dB re 20 uPa' in text and 'LAFmax' in text and '2000' in text
    assert dominant_tones(events, 0.0, 10.0, n=1)[0]['level_db'] == 85.0


@pytest.mark.parametrize('fs', [8000.0, 16000.0, 32768.0, 44100.0, 48000.0, 96000.0])
def test_meter_a_weighting_follows_iec_61672(fs):
    """The meter's A weighting (C cascade + a_from_c_sos from 32 kHz up) against a_weighting_db."""
    from scipy import signal

    from squeal_ros.detection.levels import a_weighting_filter
    from squeal_ros.detection.passby import SHARED_CASCADE_MIN_FS_HZ, a_from_c_sos
    sos = (np.vstack((a_weighting_filter(fs, 'C'), a_from_c_sos(fs))) if fs >= SHARED_CASCADE_MIN_FS_HZ
           else a_weighting_filter(fs, 'A'))
    f = np.geomspace(10.0, fs / 3.0, 300)
    _, h = signal.sosfreqz(sos, worN=f, fs=fs)
    assert np.max(np.abs(20 * np.log10(np.abs(h)) - a_weighting_db(f))) < 0.02
    # and the meter reads a 1 kHz / 4 kHz tone's LAeq as 20 lg(p_rms / 20 uPa) + A(f)
    for f0 in (1000.0, min(4000.0, fs / 3)):
        lv = meter_of(sine(f0, 0.2, 2.0, fs), fs).levels(0.3, 1.7)
        assert lv['laeq_db'] == pytest.approx(20 * math.log10(0.2 / math.sqrt(2) / P_REF_PA)
                                              + float(a_weighting_db(f0)), abs=0.03)


def test_interval_levels_equal_a_direct_computation_over_the_whole_store():
    """Sliced interval queries against the same sums over every slot and frame (written out here)."""
    x = syn.rolling_noise(12.0, FS, 70.0, 8) + syn.tone(12.0, FS, 1000.0, 80.0, start_s=3.0, end_s=7.0)
    m = meter_of(x, block=3000)
    for a, b in ((0.0, None), (2.995, 7.013), (5.0, 5.004), (11.9, 12.0)):
        lv = m.levels(a, b)
        lo, hi = round(a * FS), (m._n if b is None else round(b * FS))
        j = np.arange(m._n_slots + 1)
        s_lo = j * m.slot_samples
        s_hi = np.minimum(s_lo + m.slot_samples, m._n)
        ov = np.clip(np.minimum(s_hi, hi) - np.maximum(s_lo, lo), 0, None)
        store = np.hstack((m._slots[:, :m._n_slots], np.array(m._part)[:, None]))
        e = np.sum(store[0] * ov / np.maximum(s_hi - s_lo, 1)) / (hi - lo)
        assert lv['laeq_db'] == pytest.approx(10 * math.log10(e / P_REF_PA**2), abs=1e-9)
        assert lv['lafmax_db'] == pytest.approx(10 * math.log10(store[1, ov > 0].max() / P_REF_PA**2), abs=1e-9)
        # frames: fraction of each window's energy inside the interval, over all frames
        s_j = (np.arange(m._n_frames) - 1) * m.hop
        cum = m._window_cum
        inside = cum[np.clip(hi - s_j, 0, m.nfft)] - cum[np.clip(lo - s_j, 0, m.nfft)]
        whole = cum[np.clip(m._n - s_j, 0, m.nfft)] - cum[np.clip(-s_j, 0, m.nfft)]
        bands = (inside / whole) @ m._frames[:m._n_frames] / (hi - lo)
        assert np.allclose(lv['bands_leq_db'], 10 * np.log10(bands / P_REF_PA**2), atol=1e-9)


@pytest.mark.parametrize('fs', [8000.0, 16000.0, 32768.0, 48000.0, 96000.0])
def test_band_sums_equal_the_fractional_bin_weights(fs):
    """The meter's cumulative band sums against the dense product with band_weights (bin k stands
    for [f - df/2, f + df/2]; each band takes the fraction inside its IEC 61260-1 edges)."""
    from squeal_ros.detection.passby import band_weights
    m = PassByMeter(fs)
    df = fs / m.nfft
    k = np.arange(m._bins.start, m._bins.stop)
    lo, hi = third_octave_edges_hz(m.band_centres_hz)
    weights = band_weights(k * df, df, lo, hi) * m._bin_scale[:, None]
    power = np.random.default_rng(1).random((3, k.size))
    scaled = power * m._bin_scale
    below = np.concatenate((np.zeros((3, 1)), np.cumsum(scaled, axis=1)), axis=1)[:, m._edge_floor]
    ours = np.diff(below + m._edge_frac * scaled[:, m._edge_floor], axis=1)
    ref = power @ weights
    assert np.allclose(ours[:, m.band_valid], ref[:, m.band_valid], rtol=1e-12)


def _reference_levels(x, fs, ends_every=1):
    """Sample-by-sample LAF, LAeq and LCpeak through the separate A and C cascades of levels
    (sosfilt, F recursion per sample): independent of the meter's shared recursion and sub-blocks.
    LAF max over every ``ends_every``-th sample (the last of each group) and the remaining ones."""
    from scipy import signal

    from squeal_ros.detection.levels import a_weighting_filter
    pa = signal.sosfilt(a_weighting_filter(fs, 'A'), x)
    pc = signal.sosfilt(a_weighting_filter(fs, 'C'), x)
    a = math.exp(-1.0 / (fs * 0.125))
    y = signal.lfilter([1.0 - a], [1.0, -a], pa * pa)
    whole = x.size // ends_every * ends_every
    y = np.concatenate((y[ends_every - 1:whole:ends_every], y[whole:]))
    db = lambda v: 10 * math.log10(v / P_REF_PA**2)
    return db(np.max(y)), db(np.mean(pa * pa)), db(np.max(np.abs(pc)) ** 2)


@pytest.mark.parametrize('fs', [8000.0, 44100.0, 48000.0, 96000.0])
def test_lafmax_of_burst_and_impulse_within_the_sub_block_bound(fs):
    """LAFmax from the sub-block ends against the per-sample reference: never high, at most
    lafmax_bound_db = 10 lg(e) (L - 1) / (fs tau) low; an impulse (its F peak a sample after it,
    then decaying) reads low by about that bound where the impulse is early in its sub-block."""
    m0 = PassByMeter(fs)
    bound = m0.lafmax_bound_db
    assert bound == pytest.approx(10 * math.log10(math.e) * (m0.sub_samples - 1) / (fs * 0.125))
    assert bound < 0.018 and m0.slot_samples % m0.sub_samples == 0
    n = int(2 * fs)
    burst = np.zeros(n)
    k = np.arange(int(0.05 * fs))
    burst[int(0.5 * fs):int(0.5 * fs) + k.size] = np.sin(2 * np.pi * 1000 * k / fs)
    for pos in (int(0.7 * fs) // m0.sub_samples * m0.sub_samples, int(0.7 * fs) + 5):
        impulse = np.zeros(n)
        impulse[pos] = 20.0
        for x in (burst, impulse):
            ref_max, ref_eq, ref_peak = _reference_levels(x, fs)
            lv = meter_of(x, fs).levels()
            assert ref_max - bound - 1e-9 <= lv['lafmax_db'] <= ref_max + 1e-9
            assert lv['laeq_db'] == pytest.approx(ref_eq, abs=1e-9)
            assert lv['lcpeak_db'] == pytest.approx(ref_peak, abs=1e-9)
            # the closed form at the sub-block ends equals the per-sample recursion there
            L = m0.sub_samples
            ends = _reference_levels(x, fs, ends_every=L)[0]
            assert lv['lafmax_db'] == pytest.approx(ends, abs=1e-9)
            assert ref_max - ends <= bound + 1e-9


def test_meter_levels_equal_the_separate_cascades_for_noise():
    """Rolling noise with a tone and a DC offset: the meter's LAeq, LCpeak (shared recursion + FIRs)
    equal the separate A and C cascades to 1e-9 dB, LAFmax within the sub-block bound."""
    x = syn.rolling_noise(5.0, FS, 80.0, 4) + syn.tone(5.0, FS, 3150.0, 85.0, start_s=1.0, end_s=3.0) + 0.3
    ref_max, ref_eq, ref_peak = _reference_levels(x, FS)
    m = meter_of(x, block=7001)
    lv = m.levels()
    assert lv['laeq_db'] == pytest.approx(ref_eq, abs=1e-9)
    assert lv['lcpeak_db'] == pytest.approx(ref_peak, abs=1e-9)
    assert ref_max - m.lafmax_bound_db - 1e-9 <= lv['lafmax_db'] <= ref_max + 1e-9


def test_tiny_pushes_and_queries_between_them_change_nothing():
    """Blocks of 1..25 samples with queries in between (each query processes the pending samples:
    sub-blocks and FIR histories split anywhere) give the levels of one whole push."""
    rng = np.random.default_rng(5)
    x = syn.rolling_noise(3.0, FS, 75.0, 6) + syn.tone(3.0, FS, 800.0, 80.0, start_s=1.0, end_s=2.0)
    whole = PassByMeter(FS)
    whole.push(x)
    cut = PassByMeter(FS)
    pos, queries = 0, 0
    early = []
    while pos < x.size:
        size = int(rng.choice([1, 2, 3, 5, 23, 24, 25, 479, 4801, 30000]))
        cut.push(x[pos:pos + size])
        pos += size
        if rng.random() < 0.3 and pos > FS:
            queries += 1
            so_far = PassByMeter(FS)
            so_far.push(x[:pos])
            a, b = so_far.levels(0.5), cut.levels(0.5)
            for key in ('laeq_db', 'lafmax_db', 'lcpeak_db'):
                assert a[key] == pytest.approx(b[key], abs=1e-9)
            # Bands up to 0.2 s before the stream end: its frames are whole (0.17 s long), and every
            # whole frame counts before finish() too (none waits for a batch of four).
            early.append((pos / FS - 0.2, cut.levels(0.5, pos / FS - 0.2)['bands_leq_db']))
    assert queries > 5
    whole.finish()
    for t1, bands in early:
        assert np.allclose(whole.levels(0.5, t1)['bands_leq_db'], bands, atol=1e-9)
    cut.finish()
    for t0, t1 in ((0.0, None), (0.995, 2.0131), (1.5, 1.5004)):
        a, b = whole.levels(t0, t1), cut.levels(t0, t1)
        for key in ('laeq_db', 'lafmax_db', 'lcpeak_db'):
            assert a[key] == pytest.approx(b[key], abs=1e-9)
        assert np.allclose(a['bands_leq_db'], b['bands_leq_db'], atol=1e-9)


@pytest.mark.parametrize('f,cycles,sign,reference_db', [(31.5, 1.0, 1.0, 2.5), (500.0, 1.0, 1.0, 3.5),
                                                        (8000.0, 1.0, 1.0, 3.4), (500.0, 0.5, 1.0, 2.4),
                                                        (500.0, 0.5, -1.0, 2.4)])
def test_lcpeak_of_iec_61672_tone_bursts(f, cycles, sign, reference_db):
    """IEC 61672-1 Table 5: LCpeak - LC of one cycle (31.5 Hz, 500 Hz, 8 kHz) and of a positive or
    negative half cycle (500 Hz) of a sine, LC the C level of the steady sine. The minimum-phase
    cascade gives the analogue C's peaks to 0.1 dB (class 1 allows +-1 dB and more); the sampled
    peak is the crest here (a cycle that starts at a sample)."""
    n = int(round(cycles * FS / f))
    x = np.zeros(int(FS))
    x[10000:10001 + n] = sign * np.sin(2 * np.pi * f * np.arange(n + 1) / FS)
    lc = 20 * math.log10(1.0 / math.sqrt(2) / P_REF_PA) + float(c_weighting_db(f))
    assert meter_of(x).levels()['lcpeak_db'] - lc == pytest.approx(reference_db, abs=0.1)


@pytest.mark.parametrize('bad', [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize('where', [0, 2400, 47999, 95999])
@pytest.mark.parametrize('block', [96000, 48000, 4800])
def test_non_finite_samples_are_refused_and_change_nothing(bad, where, block):
    """A NaN or inf anywhere in a block raises, whether the block is filtered at once (its check is
    the recursion's state) or gathered first, and the meter goes on as if the block had not come."""
    x = syn.rolling_noise(4.0, FS, 75.0, 3)
    ref = meter_of(x, block=48000)
    m = PassByMeter(FS)
    m.push(x[:48000])
    y = x[48000:48000 + block].copy()
    y[where % block] = bad
    with pytest.raises(ParameterError, match='non-finite'):
        m.push(y)
    for i in range(48000, x.size, 48000):
        m.push(x[i:i + 48000])
    m.finish()
    assert m.levels() == ref.levels()


def test_huge_finite_samples_are_taken():
    """Samples whose sum overflows are finite all the same: taken on both paths (levels beyond the
    float range are the input's business)."""
    for block in (48000, 4800):
        m = PassByMeter(FS)
        with np.errstate(all='ignore'):
            m.push(np.full(block, 1e305))
            m.push(np.full(block, -1e305))
        assert m.duration_s == 2 * block / FS


@pytest.mark.parametrize('block', [48000, 4800])
def test_skipped_time_keeps_the_clock_and_is_left_out_of_the_averages(block):
    """A refused second of stream (skip) keeps every later sample at its stream time and counts in
    no average. A 1 kHz sine (A-weighting 0 dB there, IEC 61672-1) of amplitude 1 Pa in 0-1 s and
    2-3 s around a skipped 1-2 s: LAeq over 0-3 s is that of the sine, 10 lg(0.5 / p0^2) = 90.97 dB
    re 20 uPa (the skipped second would lower it by 10 lg(3 / 2) = 1.76 dB as silence); its LAFmax
    within 0.1 dB of that (F-weighted steady sine); the band Leq of the 1 kHz band likewise; the
    second sine's levels, queried at 2-3 s, are those of a meter that saw the same samples there
    (zeros before) within 0.01 dB; and the skipped second alone has no levels."""
    fs = FS
    t = np.arange(int(fs)) / fs
    tone = np.sin(2 * np.pi * 1000.0 * t)
    m = PassByMeter(fs)
    for x in (tone, None, tone):
        for i in range(0, int(fs), block):
            if x is None:
                m.skip(block)
            else:
                m.push(x[i:i + block])
    m.finish()
    assert m.duration_s == pytest.approx(3.0)
    expected = 10.0 * np.log10(0.5 / (20e-6) ** 2)
    whole = m.levels()
    assert whole['laeq_db'] == pytest.approx(expected, abs=0.05)
    assert whole['lafmax_db'] == pytest.approx(expected, abs=0.1)
    k = list(m.band_nominal_hz).index(1000.0)
    assert whole['bands_leq_db'][k] == pytest.approx(expected, abs=0.1)
    gap = m.levels(1.0, 2.0)
    assert gap['laeq_db'] is None and gap['lafmax_db'] is None and gap['lcpeak_db'] is None
    ref = meter_of(np.concatenate((tone, np.zeros(int(fs)), tone)), fs, block)
    for key in ('laeq_db', 'lafmax_db', 'lcpeak_db'):
        assert m.levels(2.0, 3.0)[key] == pytest.approx(ref.levels(2.0, 3.0)[key], abs=0.01)
    with pytest.raises(ParameterError, match='n_samples'):
        m.skip(-1)
