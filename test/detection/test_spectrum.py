"""Tests of squeal_ros.detection.spectrum against closed forms and independent sums."""
from __future__ import annotations

import math

import numpy as np
import pytest

from squeal_ros.acoustics import P_REF_PA, a_weighting_db, third_octave_edges_hz
from squeal_ros.detection.spectrum import (
    WINDOWS,
    SpectrumConfig,
    StreamingSpectrum,
    get_window,
    interpolate_peak,
    window_enbw_bins,
)
from squeal_ros.validation import ParameterError

FS = 48000.0
#: 94 dB re 20 uPa as rms pressure, Pa (the calibrator level).
P94 = P_REF_PA * 10.0 ** (94.0 / 20.0)


def level_db(ms_pa2):
    return 10.0 * np.log10(ms_pa2 / P_REF_PA**2)


def tone(f_hz, rms_pa, seconds, fs=FS, phase=0.3):
    t = np.arange(int(seconds * fs)) / fs
    return np.sqrt(2.0) * rms_pa * np.sin(2.0 * np.pi * f_hz * t + phase)


@pytest.mark.parametrize('precision', ['single', 'double'])
@pytest.mark.parametrize('fs', [8000.0, 48000.0, 96000.0])
def test_94_db_tone_reads_94_db(fs, precision):
    """A 94 dB 1 kHz tone: narrowband lobe sum, 1 kHz band, overall and LA all 94.0 +- 0.1 dB."""
    spec = StreamingSpectrum(SpectrumConfig(fs, precision=precision))
    frames = spec.push(tone(1000.0, P94, 0.6, fs))
    assert frames
    k1k = int(np.argmin(np.abs(spec.band_centres_hz - 1000.0)))
    for fr in frames:
        p = fr.power_pa2
        k = int(np.argmax(p))
        assert abs(spec.frequencies_hz[k] - 1000.0) <= spec.bin_spacing_hz
        assert level_db(p[k - 4:k + 5].sum()) == pytest.approx(94.0, abs=0.1)
        assert level_db(p.sum()) == pytest.approx(94.0, abs=0.1)
        assert fr.band_levels_db[k1k] == pytest.approx(94.0, abs=0.1)
        assert fr.la_db == pytest.approx(94.0, abs=0.1)  # A(1 kHz) = 0 dB
        # the neighbouring bands hold only leakage
        assert fr.band_levels_db[k1k - 1] < 94.0 - 40.0
        assert fr.band_levels_db[k1k + 1] < 94.0 - 40.0
        _, peak = spec.interpolate_peak(p, k)
        assert level_db(peak) == pytest.approx(94.0, abs=0.01)


def test_la_of_low_tone_follows_a_weighting():
    """LA of a 94 dB 100 Hz tone = 94 + A(100 Hz) = 94 - 19.1 dB (IEC 61672-1 Table 3)."""
    spec = StreamingSpectrum(SpectrumConfig(FS))
    fr = spec.push(tone(100.0, P94, 0.5))[0]
    assert fr.la_db == pytest.approx(94.0 - 19.1, abs=0.1)
    assert fr.la_db == pytest.approx(94.0 + float(a_weighting_db(100.0)), abs=0.02)


def test_white_noise_parseval_and_band_slope():
    """White noise of variance s^2: bins sum to s^2 (1 %); bands rise 1 dB per band, at s^2 B / (fs/2)."""
    sigma = 0.3
    x = np.random.default_rng(7).normal(0.0, sigma, int(40 * FS))
    spec = StreamingSpectrum(SpectrumConfig(FS, f_min_hz=0.0, f_max_hz=FS / 2, precision='double'))
    frames = spec.push(x)
    total = np.array([fr.power_pa2.sum() for fr in frames])
    assert spec.frequencies_hz.size == spec.nfft // 2 + 1
    assert total.mean() == pytest.approx(sigma**2, rel=0.01)

    spec = StreamingSpectrum(SpectrumConfig(FS))
    frames = spec.push(x)
    band_ms = np.mean([10.0 ** (fr.band_levels_db / 10.0) for fr in frames], axis=0) * P_REF_PA**2
    lo, hi = spec.band_edges_hz
    sel = spec.band_centres_hz >= 240.0
    expected = sigma**2 * (hi - lo) / (FS / 2.0)
    measured_db = level_db(band_ms[sel])
    np.testing.assert_allclose(measured_db, level_db(expected[sel]), atol=0.3)
    slope = np.polyfit(np.arange(sel.sum()), measured_db, 1)[0]
    assert slope == pytest.approx(1.0, abs=0.02)  # 10 lg(10^(1/10)) dB per band


def test_band_sum_matches_explicit_overlap_weights():
    """Band powers equal an explicit per-bin overlap integral of the same spectrum."""
    x = np.random.default_rng(3).normal(0.0, 1.0, 20000)
    cfg = SpectrumConfig(FS, f_min_hz=0.0, f_max_hz=FS / 2, precision='double')
    spec = StreamingSpectrum(cfg)
    fr = spec.push(x)[0]
    df = spec.bin_spacing_hz
    lo, hi = spec.band_edges_hz
    # The band that Nyquist cuts (the 25 kHz band at 48 kHz) is measured up to the Nyquist bin's
    # lower edge and scaled to its full width.
    assert spec.band_partial.tolist() == [False] * (lo.size - 1) + [True]
    top = FS / 2 - df / 2
    expected = []
    for a, b in zip(lo, hi):
        total = 0.0
        for k in range(int(a / df) - 1, int(min(b, top) / df) + 2):
            overlap = min(b, top, (k + 0.5) * df) - max(a, (k - 0.5) * df)
            if overlap > 0.0:
                total += fr.power_pa2[k] * overlap / df
        expected.append(total * (b - a) / (min(b, top) - a))
    np.testing.assert_allclose(10.0 ** (fr.band_levels_db / 10.0) * P_REF_PA**2, expected, rtol=1e-9)


@pytest.mark.parametrize('fs, cut_band_hz', [(8000.0, 3981.07), (16000.0, 7943.28), (22050.0, 10000.0),
                                              (32768.0, None), (44100.0, None), (96000.0, None)])
def test_band_cut_by_nyquist_reads_the_level_of_white_noise(fs, cut_band_hz):
    # White noise of variance s^2 has s^2 / (fs / 2) per Hz: a band of width B holds s^2 B / (fs / 2),
    # a band cut by Nyquist too, from the part below Nyquist at that part's density. Only the first
    # band beyond Nyquist that the analysis range needs is kept (as the upper neighbour of the last
    # band with a centre in range), none where every needed band fits below Nyquist.
    sigma = 0.2
    x = np.random.default_rng(5).normal(0.0, sigma, int(30 * fs))
    spec = StreamingSpectrum(SpectrumConfig(fs, precision='double'))
    lo, hi = spec.band_edges_hz
    if cut_band_hz is None:
        assert not spec.band_partial.any() and hi[-1] <= fs / 2
        return
    assert spec.band_partial.tolist() == [False] * (lo.size - 1) + [True]
    assert spec.band_centres_hz[-1] == pytest.approx(cut_band_hz, abs=0.01) and lo[-1] < fs / 2 < hi[-1]
    batch = spec.push_batch(x)
    band_ms = np.mean(10.0 ** (batch.band_levels_db / 10.0), axis=0) * P_REF_PA**2
    expected = sigma**2 * (hi - lo) / (fs / 2.0)
    np.testing.assert_allclose(level_db(band_ms[-3:]), level_db(expected[-3:]), atol=0.15)


def test_band_set_and_neighbours():
    spec = StreamingSpectrum(SpectrumConfig(FS))
    assert spec.band_centres_hz[0] == pytest.approx(15.849, abs=1e-3)  # neighbour below 20 Hz
    assert spec.band_centres_hz[-1] == pytest.approx(12589.25, abs=0.01)  # neighbour above 10 kHz
    assert spec.band_centres_hz.size == 30  # 16 Hz .. 12.5 kHz
    ratios = spec.band_centres_hz[1:] / spec.band_centres_hz[:-1]
    np.testing.assert_allclose(ratios, 10.0 ** 0.1, rtol=1e-12)
    lo, hi = third_octave_edges_hz(spec.band_centres_hz)
    np.testing.assert_allclose(spec.band_edges_hz[0], lo)
    np.testing.assert_allclose(hi[:-1], lo[1:], rtol=1e-12)  # contiguous bands
    # resolved: bandwidth 0.2316 f_m >= 4 bins of 5.86 Hz -> f_m >= 101 Hz
    assert spec.band_centres_hz[spec.band_resolved][0] == pytest.approx(125.89, abs=0.01)
    low = StreamingSpectrum(SpectrumConfig(8000.0))
    # up to the 3150 Hz band, and the 4 kHz band above it (cut by Nyquist: its part below)
    assert low.band_edges_hz[1][-2] <= 4000.0 < low.band_edges_hz[1][-1]
    assert low.band_centres_hz[-2] == pytest.approx(3162.28, abs=0.01)
    assert low.band_partial.tolist() == [False] * (low.band_centres_hz.size - 1) + [True]
    assert low.frequencies_hz[-1] <= 4000.0


@pytest.mark.parametrize('window,tol_bins,tol_db', [
    # Hann: Grandke's formula is exact for one sine; log-parabola biases measured 2026-12
    # (max 0.016 / 0.007 / 0.003 / 0.14 bin): flat-top trades frequency for amplitude accuracy.
    ('hann', 0.002, 0.01), ('hamming', 0.02, 0.1), ('blackman', 0.01, 0.03),
    ('blackmanharris', 0.005, 0.01), ('flattop', 0.15, 0.01)])
def test_tone_between_bins(window, tol_bins, tol_db):
    """Interpolated frequency within a small fraction of a bin, power = P^2/2 at any offset."""
    cfg = SpectrumConfig(FS, window=window, precision='double')
    spec = StreamingSpectrum(cfg)
    df = spec.bin_spacing_hz
    for delta in (0.0, 0.1, 0.25, 0.37, 0.5, 0.73, 0.9):
        f = (400 + delta) * df
        spec.reset()
        fr = spec.push(tone(f, 0.5, spec.frame_duration_s + 0.01))[0]
        k = int(np.argmax(fr.power_pa2))
        freq, power = spec.interpolate_peak(fr.power_pa2, k)
        assert abs(freq - f) < tol_bins * df, (window, delta)
        assert level_db(power) == pytest.approx(level_db(0.25), abs=tol_db), (window, delta)


def test_interpolate_peak_vectorised_and_edges():
    spec = StreamingSpectrum(SpectrumConfig(FS, precision='double'))
    df = spec.bin_spacing_hz
    f1, f2 = 1000.3, 3210.8
    x = tone(f1, 0.2, 0.2) + tone(f2, 0.05, 0.2, phase=1.0)
    fr = spec.push(x)[0]
    ks = np.array([int(np.argmin(np.abs(spec.frequencies_hz - f))) for f in (f1, f2)])
    ks = np.array([k - 1 + int(np.argmax(fr.power_pa2[k - 1:k + 2])) for k in ks])
    freq, power = spec.interpolate_peak(fr.power_pa2, ks)
    assert freq.shape == (2,)
    np.testing.assert_allclose(freq, [f1, f2], atol=0.01 * df)
    np.testing.assert_allclose(level_db(power), level_db(np.array([0.04, 0.0025])), atol=0.02)
    # bin at the array end: the missing neighbour counts as zero power
    f_end, p_end = interpolate_peak(np.array([1.0, 0.25]), 0, bin_spacing_hz=2.0)
    assert f_end == pytest.approx(0.0)  # r = 0.5: the Hann on-bin ratio
    assert p_end == pytest.approx(1.5)  # ENBW of Hann
    with pytest.raises(ParameterError):
        interpolate_peak(np.ones(5), 7)


def test_window_enbw():
    """ENBW in bins vs Harris (1978), Proc. IEEE 66(1), Table 1."""
    assert window_enbw_bins('hann') == pytest.approx(1.50, abs=1e-9)
    assert window_enbw_bins('hamming') == pytest.approx(1.36, abs=0.01)
    assert window_enbw_bins('blackman') == pytest.approx(1.73, abs=0.01)
    assert window_enbw_bins('blackmanharris') == pytest.approx(2.00, abs=0.01)
    assert StreamingSpectrum(SpectrumConfig(FS)).window_enbw_bins == pytest.approx(1.5)


def _frames_equal(a, b):
    assert len(a) == len(b)
    for fa, fb in zip(a, b):
        assert (fa.index, fa.time_s) == (fb.index, fb.time_s)
        np.testing.assert_allclose(fa.power_pa2, fb.power_pa2, rtol=1e-12, atol=0.0)
        np.testing.assert_allclose(fa.band_levels_db, fb.band_levels_db, rtol=1e-12, atol=0.0)
        assert fa.la_db == pytest.approx(fb.la_db, rel=1e-12)


@pytest.mark.parametrize('precision', ['single', 'double'])
def test_block_size_independence(precision):
    """The same stream cut into random blocks (1 sample to 96,000) gives the same frames."""
    rng = np.random.default_rng(11)
    x = rng.normal(0.0, 0.1, int(3.3 * FS)) + tone(2345.6, 0.3, 3.3)
    cfg = SpectrumConfig(FS, precision=precision)
    whole = StreamingSpectrum(cfg).push(x)
    spec = StreamingSpectrum(cfg)
    cut, pos = [], 0
    sizes = list(rng.integers(1, 12, 40)) + list(rng.integers(256, 96000, 30))
    rng.shuffle(sizes)
    for size in sizes:
        cut += spec.push(x[pos:pos + size])
        pos += size
        if pos >= x.size:
            break
    cut += spec.push(x[pos:])
    _frames_equal(whole, cut)
    if precision == 'double':  # float64 rfft rows do not depend on the batch
        assert all(np.array_equal(a.power_pa2, b.power_pa2) for a, b in zip(whole, cut))


def test_frame_count_and_times():
    cfg = SpectrumConfig(FS)
    spec = StreamingSpectrum(cfg)
    n_samples = 30000
    frames = spec.push(np.zeros(n_samples))
    n, hop = spec.nfft, spec.hop
    assert (n, hop) == (8192, 2400)
    assert len(frames) == (n_samples - n) // hop + 1
    for fr in frames:
        assert fr.time_s == pytest.approx((fr.index * hop + n / 2) / FS, abs=1e-12)
        assert np.all(fr.power_pa2 == 0.0) and fr.la_db == -np.inf
    assert spec.next_sample == n_samples
    assert spec.push(np.zeros(0)) == []


def test_restart_after_gap_keeps_stream_clock():
    spec = StreamingSpectrum(SpectrumConfig(FS))
    first = spec.push(np.zeros(9000))
    assert [f.index for f in first] == [0]
    # a gap: the block starts at sample 100000, frames realign there
    after = spec.push(tone(500.0, 0.1, 0.3), start_sample=100000)
    assert after[0].index == 1
    assert after[0].time_s == pytest.approx((100000 + spec.nfft / 2) / FS)
    ref = StreamingSpectrum(SpectrumConfig(FS)).push(tone(500.0, 0.1, 0.3))
    np.testing.assert_allclose(after[0].power_pa2, ref[0].power_pa2, rtol=1e-12)
    # a contiguous start_sample is no restart
    nxt = spec.next_sample
    assert spec.push(np.zeros(10), start_sample=nxt) == [] and spec.next_sample == nxt + 10
    spec.reset()
    assert spec.next_sample == 0 and spec.push(np.zeros(spec.nfft))[0].index == 0


@pytest.mark.parametrize('kwargs,field', [
    (dict(sample_rate_hz=7000.0), 'spectrum.sample_rate_hz'),
    (dict(sample_rate_hz=FS, resolution_hz=6.5), 'spectrum.resolution_hz'),
    (dict(sample_rate_hz=FS, hop_s=0.06), 'spectrum.hop_s'),
    (dict(sample_rate_hz=FS, f_min_hz=500.0, f_max_hz=400.0), 'spectrum.f_max_hz'),
    (dict(sample_rate_hz=FS, window='kaiser'), 'spectrum.window'),
    (dict(sample_rate_hz=FS, precision='half'), 'spectrum.precision'),
])
def test_config_errors_name_the_field(kwargs, field):
    with pytest.raises(ParameterError) as err:
        SpectrumConfig(**kwargs)
    assert err.value.field == field


def test_push_refuses_bad_arrays():
    spec = StreamingSpectrum(SpectrumConfig(FS))
    with pytest.raises(ParameterError):
        spec.push(np.zeros((10, 2)))
    with pytest.raises(ParameterError):
        spec.push(np.array([0.0, np.nan]))
    assert spec.next_sample == 0


def test_resolution_rule():
    """nfft = the smallest 2^a 3^b 5^c 7^d >= fs / resolution: bins never coarser than asked, frames alike."""
    for fs, res, nfft in ((48000.0, 6.0, 8000), (48000.0, 3.0, 16000), (44100.0, 6.0, 7350),
                          (8000.0, 6.0, 1344), (96000.0, 6.0, 16000), (48000.0, 48000.0 / 8192, 8192)):
        spec = StreamingSpectrum(SpectrumConfig(fs, resolution_hz=res))
        assert spec.nfft == nfft
        assert spec.bin_spacing_hz <= res
        # no smaller length with only the factors 2, 3, 5, 7 would do
        smooth = [n for n in range(int(math.ceil(fs / res - 1e-9)), nfft)
                  if _seven_smooth(n)]
        assert smooth == []
    # the default: 0.171 s frames (5.83-5.86 Hz bins) at every sample rate from 8 to 96 kHz
    for fs in (8000.0, 11025.0, 16000.0, 22050.0, 32768.0, 44100.0, 48000.0, 96000.0):
        spec = StreamingSpectrum(SpectrumConfig(fs))
        assert 5.83 <= spec.bin_spacing_hz <= 48000.0 / 8192 and 0.1706 <= spec.nfft / fs <= 0.1716


def _seven_smooth(n: int) -> bool:
    for p in (2, 3, 5, 7):
        while n % p == 0:
            n //= p
    return n == 1


def test_huge_block_then_tiny_blocks():
    """A 30 s block (memory bounded by chunking) followed by single samples: same frames as one push."""
    x = np.random.default_rng(5).normal(0.0, 0.05, int(30 * FS) + 2500)
    cfg = SpectrumConfig(FS)
    whole = StreamingSpectrum(cfg).push(x)
    spec = StreamingSpectrum(cfg)
    cut = spec.push(x[:int(30 * FS)])
    for i in range(int(30 * FS), x.size):
        cut += spec.push(x[i:i + 1])
    _frames_equal(whole, cut)
    assert spec._buf.size <= 8 * (2 * spec.nfft + spec.hop)  # the big buffer was released


def test_empty_analysis_range_is_refused():
    with pytest.raises(ParameterError) as err:
        StreamingSpectrum(SpectrumConfig(FS, f_min_hz=1100.0, f_max_hz=1200.0))
    assert err.value.field == 'spectrum.f_max_hz'


def test_push_batch_rows_are_the_frames_of_push():
    # The detector takes the frames as arrays: row j of push_batch must be, bit for bit, the
    # j-th Frame that push returns, also across the chunked FFT of a huge block and small blocks.
    fs = 48000.0
    cfg = SpectrumConfig(sample_rate_hz=fs)
    x = np.random.default_rng(3).normal(0.0, 0.2, int(12.3 * fs))
    frames = StreamingSpectrum(cfg).push(x)
    batch = StreamingSpectrum(cfg).push_batch(x)
    assert len(frames) == len(batch) == (x.size - cfg.nfft) // cfg.hop_samples + 1
    sp = StreamingSpectrum(cfg)
    assert sp._chunk < len(frames)  # the huge block really takes several FFT chunks
    pieces = [sp.push_batch(x[i:i + 3001]) for i in range(0, x.size, 3001)]
    assert [p.first_index for p in pieces if len(p)] == np.cumsum([0] + [len(p) for p in pieces if len(p)])[:-1].tolist()
    for b in (batch, pieces):
        power = np.vstack([p.power_pa2 for p in b]) if isinstance(b, list) else b.power_pa2
        bands = np.vstack([p.band_levels_db for p in b]) if isinstance(b, list) else b.band_levels_db
        times = np.concatenate([p.times_s for p in b]) if isinstance(b, list) else b.times_s
        la = np.concatenate([p.la_db for p in b]) if isinstance(b, list) else b.la_db
        assert np.array_equal(power, np.array([f.power_pa2 for f in frames]))
        assert np.array_equal(bands, np.array([f.band_levels_db for f in frames]))
        assert times.tolist() == [f.time_s for f in frames]
        assert la.tolist() == [f.la_db for f in frames]
    assert [f.index for f in frames] == list(range(len(frames)))
    # frame centres: (k hop + nfft / 2) / fs
    assert batch.times_s[7] == (7 * cfg.hop_samples + cfg.nfft / 2.0) / fs
    assert not batch.power_pa2.flags.writeable and not batch.band_levels_db.flags.writeable


@pytest.mark.parametrize('window', WINDOWS)
@pytest.mark.parametrize('n', [1, 2, 3, 8, 255, 1024, 4096, 8193, 16384])
@pytest.mark.parametrize('fftbins', [True, False])
def test_windows_equal_scipy_get_window(window, n, fftbins):
    """Periodic and symmetric cosine sums, scipy's coefficients (same values bit for bit here;
    1e-14 allows for another platform's cosine)."""
    from scipy.signal import get_window as scipy_get_window

    w = get_window(window, n, fftbins=fftbins)
    ref = scipy_get_window(window, n, fftbins=fftbins)
    assert w.shape == ref.shape and w.dtype == np.float64
    np.testing.assert_allclose(w, ref, rtol=0.0, atol=1e-14)


def test_window_names_and_lengths_are_checked():
    with pytest.raises(ParameterError, match='window'):
        get_window('kaiser', 64)
    with pytest.raises(ParameterError, match='window length'):
        get_window('hann', 0)
    assert get_window('hann', np.int64(4)).tolist() == [0.0, 0.5, 1.0, 0.5]


@pytest.mark.parametrize('dtype', [np.float32, np.float64])
@pytest.mark.parametrize('rows', [1, 2, 4, 5, 20])
def test_row_transform_is_scipy_rfft_bit_for_bit(dtype, rows):
    from scipy import fft

    from squeal_ros.detection.spectrum import rfft_rows
    x = np.random.default_rng(rows).standard_normal((rows, 8192)).astype(dtype)
    ours, scipys = rfft_rows()(x), fft.rfft(x, axis=1)
    assert ours.dtype == scipys.dtype
    assert ours.tobytes() == scipys.tobytes()
    y = x[:, :6000]   # a fast length other than a power of two, strided rows
    assert rfft_rows()(y).tobytes() == fft.rfft(y, axis=1).tobytes()


def test_rfft_rows_falls_back_to_scipy_when_the_private_kernel_changes(monkeypatch):
    # A scipy whose private r2c takes other arguments, gives other bits or is gone must not break
    # the detector: rfft_rows then is scipy.fft.rfft itself. (scipy's own rfft keeps its reference
    # to the real module: only the import that rfft_rows makes sees the stand-in.)
    import sys
    import types

    from scipy import fft

    from squeal_ros.detection import spectrum

    def changed(x, axes, forward, inorm, out=None, workers=1, extra=None):
        raise TypeError('r2c() got an unexpected signature')

    def other_bits(x, *args):
        return np.zeros((x.shape[0], x.shape[1] // 2 + 1), np.complex64)

    x = np.random.default_rng(2).standard_normal((3, 64)).astype(np.float32)
    name = 'scipy.fft._pocketfft.pypocketfft'
    for stand_in in (changed, other_bits, None):
        module = types.ModuleType(name)
        if stand_in is not None:
            module.r2c = stand_in   # type: ignore[attr-defined]
        monkeypatch.setitem(sys.modules, name, module)
        spectrum.rfft_rows.cache_clear()
        try:
            rows = spectrum.rfft_rows()
            assert rows.func is fft.rfft and rows(x).tobytes() == fft.rfft(x, axis=1).tobytes()
        finally:
            spectrum.rfft_rows.cache_clear()
    monkeypatch.undo()
    assert not hasattr(spectrum.rfft_rows(), 'func')   # the real kernel again
