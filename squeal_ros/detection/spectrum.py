"""Streaming calibrated narrowband and one-third-octave spectra.

A :class:`StreamingSpectrum` cuts a pressure stream (Pa) into overlapping
windowed frames of ``nfft`` samples every ``hop`` samples and returns, per
frame, the one-sided power spectrum in Pa^2 per bin, the one-third-octave band
levels and the A-weighted level. Frames start at fixed stream sample indices
(``k * hop``), so the frames do not depend on how the stream is cut into
blocks.

Calibration (the "PSD times bin width" scaling): with window ``w`` of length
``N`` and DFT ``X``, the power of bin k is ``2 |X_k|^2 / (N sum w^2)`` (no
factor 2 at 0 Hz and Nyquist). Then white noise of variance s^2 gives
``sum_k P_k = s^2`` (Parseval) and a sine of amplitude A gives
``sum over its main lobe = A^2 / 2``; the single bin at the peak of an
on-bin sine reads ``A^2 / (2 ENBW)``, with ENBW the equivalent noise
bandwidth of the window in bins (1.5 for Hann).

One-third-octave bands (IEC 61260-1 exact base-10 mid-band frequencies) are
sums of the bin powers with fractional weights: bin k stands for the interval
``[(k - 1/2) df, (k + 1/2) df]`` and contributes the fraction of that interval
inside the band. Limitation: a band narrower than a few bins (bandwidth
0.23 f_m, so below about ``4 df / 0.23``, i.e. about 50 Hz for df = 2.93 Hz)
cannot resolve a tone that sits near its edge: the window's main lobe
(4 bins wide for Hann) spreads the tone over the neighbouring band.
Broadband levels stay right on average. :attr:`StreamingSpectrum.band_resolved`
marks the bands at least four bins wide.

No ROS imports.
"""
from __future__ import annotations

import math
import operator
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache, partial
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.acoustics import (
    DB_P_REF,
    a_weighting_db,
    third_octave_centres_hz,
    third_octave_edges_hz,
)
from squeal_ros.validation import ParameterError, check_choice, check_int, check_real, check_sample_rate


@lru_cache(maxsize=1)
def rfft_rows() -> Callable[[NDArray[np.floating]], NDArray[np.complexfloating]]:
    """``scipy.fft.rfft(x, axis=1)`` of a 2-D aligned native float array, imported at first use
    (scipy.fft costs about 0.25 s at start-up).

    The transform is pocketfft's r2c called as scipy.fft.rfft calls it with its default backend
    and one worker (``r2c(x, (1,), True, 0, None, 1)``: forward, no normalisation): the same
    kernel on the same array, so the same bits (tested), without the 2-4 us per call of the
    backend dispatch and the argument checks (3 to 7 % of a 100 ms block's FFT). scipy is pinned
    in requirements.txt; should its private module move, or the call fail or differ from
    scipy.fft.rfft on a probe (both precisions), scipy.fft.rfft is used.
    """
    from scipy import fft
    try:
        from scipy.fft._pocketfft.pypocketfft import r2c
        for dtype in (np.float32, np.float64):
            probe = np.arange(16, dtype=dtype).reshape(2, 8) ** 2
            if r2c(probe, (1,), True, 0, None, 1).tobytes() != fft.rfft(probe, axis=1).tobytes():
                raise ValueError('pocketfft r2c differs from scipy.fft.rfft')
    except (ImportError, AttributeError, TypeError, ValueError):
        return partial(fft.rfft, axis=1)

    def rows(x: NDArray[np.floating]) -> NDArray[np.complexfloating]:
        return r2c(x, (1,), True, 0, None, 1)   # positional: keywords cost the binding 0.5 us
    return rows


#: Coefficients a_k of the cosine-sum windows w = sum_k a_k cos(k x), x from -pi to pi, exactly
#: those of scipy.signal.windows (hann, hamming: general_hamming with alpha 0.5 and 0.54).
_COSINE_SUMS = {
    'hann': (0.5, 1.0 - 0.5),
    'hamming': (0.54, 1.0 - 0.54),
    'blackman': (0.42, 0.50, 0.08),
    'blackmanharris': (0.35875, 0.48829, 0.14128, 0.01168),
    'flattop': (0.21557895, 0.41663158, 0.277263158, 0.083578947, 0.006947368),
}
#: Windows accepted by :class:`SpectrumConfig` (scipy.signal.get_window names).
WINDOWS = tuple(_COSINE_SUMS)


def get_window(window: str, n: int, fftbins: bool = True) -> NDArray[np.float64]:
    """``scipy.signal.get_window(window, n, fftbins=fftbins)`` for the :data:`WINDOWS`.

    The cosine sums computed as scipy computes them (same coefficients, same grid, same order of
    the sums: the same values bit for bit, tested), without importing scipy.signal (0.4 to 0.7 s
    at start-up). ``fftbins`` gives the periodic window (the symmetric one of n + 1 points
    without its last point), else the symmetric one.
    """
    coefficients = _COSINE_SUMS[check_choice('window', window, WINDOWS)]
    n = check_int('window length', operator.index(n), 1, None)
    if n == 1:
        return np.ones(1)
    m = n + 1 if fftbins else n
    x = np.linspace(-np.pi, np.pi, m, dtype=np.float64)
    w = np.zeros(m, dtype=np.float64)
    for k, a_k in enumerate(coefficients):
        w += np.float64(a_k) * np.cos(k * x)
    return w[:-1] if fftbins else w


# Frames transformed per rfft call: bounds the temporary memory for huge
# blocks (64 x 16384 float64 = 8 MB) while keeping the batch large.
_MAX_CHUNK_SAMPLES = 1 << 20

# Rows of float32 that pocketfft transforms together in one SIMD vector: 128-bit vectors (SSE2,
# the x86-64 baseline scipy's wheels are built for, and NEON) hold four.
_SIMD_ROWS = 4

# Fine grid of the window kernel for peak-power correction, points per bin.
_KERNEL_OVERSAMPLING = 64


def _fast_length_at_least(n: int) -> int:
    """The smallest 2^a 3^b 5^c 7^d >= n: an FFT length pocketfft transforms about as fast as a power of two."""
    best = 1 << max(0, (n - 1).bit_length())
    p7 = 1
    while p7 < best:
        p5 = p7
        while p5 < best:
            p3 = p5
            while p3 < best:
                m = p3
                while m < n:
                    m *= 2
                best = min(best, m)
                p3 *= 3
            p5 *= 5
        p7 *= 7
    return best


@dataclass(frozen=True)
class SpectrumConfig:
    """Parameters of the streaming spectrum.

    Attributes:
        sample_rate_hz: sample rate of the pressure stream, Hz, 8000..96000.
        resolution_hz: upper bound of the bin spacing, Hz, (0, 6]; the FFT
            length is the smallest 2^a 3^b 5^c 7^d >= sample_rate_hz /
            resolution_hz (lengths pocketfft transforms about as fast as a
            power of two) and equals the window length (no zero padding).
            The default, 48000 / 8192 = 5.86 Hz, gives frames of 0.171 s at
            every sample rate from 8 to 96 kHz (5.83-5.86 Hz bins): a squeal
            with its frequency and amplitude modulation is resolved alike
            whatever the recorder's rate (a power of two would make the
            frames 0.17-0.26 s long depending on the rate).
        hop_s: time between frame starts, s, (0, 0.05]; rounded to whole samples.
        f_min_hz: lowest bin frequency kept in :attr:`Frame.power_pa2`, Hz.
        f_max_hz: end of the analysis band, Hz; bins and bands above the
            Nyquist frequency are dropped.
        window: analysis window, one of :data:`WINDOWS` (periodic form).
        precision: 'single' (float32 FFT: half the cost; rounding floor about
            120 dB below the frame level) or 'double' (float64 throughout).
            Outputs are float64 either way.
    """

    sample_rate_hz: float
    resolution_hz: float = 48000.0 / 8192
    hop_s: float = 0.05
    f_min_hz: float = 20.0
    f_max_hz: float = 10000.0
    window: str = 'hann'
    precision: str = 'single'

    def __post_init__(self) -> None:
        fs = check_sample_rate(self.sample_rate_hz, 'spectrum.sample_rate_hz')
        check_real('spectrum.resolution_hz', self.resolution_hz, 0.0, 6.0, lo_open=True, unit='Hz')
        check_real('spectrum.hop_s', self.hop_s, 0.0, 0.05, lo_open=True, unit='s')
        f_lo = check_real('spectrum.f_min_hz', self.f_min_hz, 0.0, fs / 2.0, hi_open=True, unit='Hz')
        check_real('spectrum.f_max_hz', self.f_max_hz, f_lo, None, lo_open=True, unit='Hz')
        check_choice('spectrum.window', self.window, WINDOWS)
        check_choice('spectrum.precision', self.precision, ('single', 'double'))

    @property
    def nfft(self) -> int:
        """FFT and window length, samples."""
        return _fast_length_at_least(math.ceil(self.sample_rate_hz / self.resolution_hz - 1e-9))

    @property
    def hop_samples(self) -> int:
        """Hop between frame starts, whole samples (at least 1)."""
        return max(1, round(self.hop_s * self.sample_rate_hz))


@dataclass(frozen=True)
class Frame:
    """One analysed frame.

    Attributes:
        index: frame number in the stream, 0, 1, ... (keeps counting across
            :meth:`StreamingSpectrum.reset` with a ``start_sample``).
        time_s: time of the frame centre, s from the first sample of the stream.
        power_pa2: mean-square pressure per bin, Pa^2 (read-only), at
            :attr:`StreamingSpectrum.frequencies_hz`; float32 for the
            ``'single'`` precision (the FFT's), float64 for ``'double'``.
        band_levels_db: one-third-octave band levels, dB re 20 uPa,
            unweighted, at :attr:`StreamingSpectrum.band_centres_hz`.
        la_db: A-weighted level of the frame (IEC 61672-1 weighting applied
            to every bin from 0 Hz to Nyquist), dB re 20 uPa.
    """

    index: int
    time_s: float
    power_pa2: NDArray[np.floating]
    band_levels_db: NDArray[np.float64]
    la_db: float


@dataclass(frozen=True)
class FrameBatch:
    """Consecutive analysed frames as arrays (row j is frame ``first_index + j``).

    Attributes:
        first_index: stream frame number of the first row.
        times_s: frame centres, s from the first sample of the stream, (n_frames,).
        power_pa2: (n_frames, n_bins) mean-square pressure per bin, Pa^2 (read-only;
            precision as :attr:`Frame.power_pa2`).
        band_levels_db: (n_frames, n_bands) one-third-octave levels, dB re 20 uPa, unweighted (read-only).
        la_db: (n_frames,) A-weighted frame levels, dB re 20 uPa.
    """

    first_index: int
    times_s: NDArray[np.float64]
    power_pa2: NDArray[np.floating]
    band_levels_db: NDArray[np.float64]
    la_db: NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.times_s.size)

    def frames(self) -> list[Frame]:
        """The rows as :class:`Frame` objects (views of the batch's arrays)."""
        times, la = self.times_s.tolist(), self.la_db.tolist()
        return [Frame(self.first_index + j, times[j], self.power_pa2[j], self.band_levels_db[j], la[j])
                for j in range(len(times))]


@lru_cache(maxsize=16)
def _window_kernel(window: str) -> NDArray[np.float64]:
    """|W(d)| / |W(0)| of the periodic window for d = 0..2 bins, fine grid.

    Computed once per window by a zero-padded FFT of a 4096-point window;
    the kernel in bins hardly depends on N for N >= 1024.
    """
    n = 4096
    w = get_window(window, n, fftbins=True)
    spec = np.abs(np.fft.rfft(w, n * _KERNEL_OVERSAMPLING)[: 2 * _KERNEL_OVERSAMPLING + 1])
    out = spec / spec[0]
    out.flags.writeable = False
    return out


@lru_cache(maxsize=16)
def window_enbw_bins(window: str, n: int = 4096) -> float:
    """Equivalent noise bandwidth of a periodic window, bins: N sum w^2 / (sum w)^2."""
    w = get_window(check_choice('window', window, WINDOWS), n, fftbins=True)
    return float(n * np.sum(w * w) / np.sum(w) ** 2)


def interpolate_peak(
    power_pa2: ArrayLike,
    k: ArrayLike,
    bin_spacing_hz: float = 1.0,
    first_bin_hz: float = 0.0,
    window: str = 'hann',
) -> tuple[NDArray[np.float64] | float, NDArray[np.float64] | float]:
    """Frequency and power of a sine from the bins around a local maximum.

    Hann: Grandke's two-bin estimate, exact for one sine: with
    r = |X_{k+-1}| / |X_k| of the larger neighbour, the offset is
    d = +-(2 r - 1) / (r + 1) bins. Other windows: parabola through the
    log-power of bins k-1, k, k+1. Power: the peak bin divided by the
    window kernel at the offset, times the ENBW, so that a sine of
    amplitude A gives A^2 / 2 whatever its position between bins.

    Args:
        power_pa2: bin powers, Pa^2 (1-D, calibrated as in :class:`Frame`).
        k: index or array of indices of local maxima into ``power_pa2``.
        bin_spacing_hz: bin spacing, Hz.
        first_bin_hz: frequency of ``power_pa2[0]``, Hz.
        window: the window the spectrum was computed with.

    Returns:
        (frequency in Hz, sine mean-square pressure in Pa^2), scalars for a
        scalar ``k`` or arrays shaped like ``k``. At the array ends the
        missing neighbour is taken as zero power.
    """
    p = np.asarray(power_pa2, dtype=float)
    kk = np.asarray(k)
    scalar = kk.ndim == 0
    kk = np.atleast_1d(kk).astype(np.intp)
    n = p.shape[-1]
    if p.ndim != 1 or np.any((kk < 0) | (kk >= n)):
        raise ParameterError('interpolate_peak.k', k.tolist() if isinstance(k, np.ndarray) else k,
                             f'indices in [0, {n - 1}] of a 1-D power array')
    tiny = np.finfo(float).tiny
    pc = np.maximum(p[kk], tiny)
    pl = np.where(kk > 0, p[np.maximum(kk - 1, 0)], 0.0)
    pr = np.where(kk < n - 1, p[np.minimum(kk + 1, n - 1)], 0.0)
    if window == 'hann':
        right = pr >= pl
        r = np.sqrt(np.where(right, pr, pl) / pc)
        d = np.clip((2.0 * r - 1.0) / (r + 1.0), 0.0, 1.0)
        d = np.where(right, d, -d)
    else:
        check_choice('interpolate_peak.window', window, WINDOWS)
        ll, lc, lr = np.log(np.maximum(pl, tiny)), np.log(pc), np.log(np.maximum(pr, tiny))
        den = ll - 2.0 * lc + lr
        with np.errstate(divide='ignore', invalid='ignore'):
            d = np.where(den < 0.0, 0.5 * (ll - lr) / den, 0.0)
        d = np.clip(d, -1.0, 1.0)
    kernel = _window_kernel(window)
    grid = np.arange(kernel.size) / _KERNEL_OVERSAMPLING
    gain = np.interp(np.abs(d), grid, kernel)
    tone = pc * window_enbw_bins(window) / (gain * gain)
    freq = first_bin_hz + (kk + d) * bin_spacing_hz
    if scalar:
        return float(freq[0]), float(tone[0])
    return freq.reshape(np.shape(k)), tone.reshape(np.shape(k))


class _BandSummer:
    """One-third-octave band powers from bin powers with fractional edge bins.

    In the coordinate u = f / df + 1/2 bin k spans [k, k + 1]. With the
    cumulative power C(u) = sum_{k < floor(u)} P_k + frac(u) P_floor(u), the
    band [u_j, u_j+1] holds C(u_j+1) - C(u_j): one ``add.reduceat`` over the
    whole bins plus two fractional corrections per band, O(bins) per frame.
    Contiguous bands share their edges (f_m 10^(1/20) = f_m+1 10^(-1/20)).

    The last band may be measured over part of its width only (a band that Nyquist cuts):
    ``last_band_scale`` = its full width / the measured width then gives its power at the measured
    part's mean power density: exact for white noise (measured within 0.05 dB at 8 and 16 kHz),
    0.25 dB high for pink noise, whose density falls over the band (at 8 and 16 kHz, where half
    the band is measured). An anti-aliasing filter that attenuates below Nyquist lowers it: 1.65 dB
    for white noise brought from 48 kHz to 8 or 16 kHz by scipy's resample_poly (its Kaiser
    filter is -6 dB at Nyquist). The tone test beside the Annex K rule (a tone's own bins hold
    half its band's power) keeps broadband noise out of the rule all the same.
    """

    def __init__(self, edges_hz: NDArray[np.float64], df: float, last_band_scale: float = 1.0) -> None:
        u = edges_hz / df + 0.5
        self.floor = np.floor(u).astype(np.intp)
        self.frac = u - self.floor
        self.stop = int(self.floor[-1]) + 1
        # reduceat returns p[i] (not 0) for an empty segment i == i+1
        self.empty = self.floor[1:] == self.floor[:-1]
        self._any_empty = bool(self.empty.any())
        self.last_band_scale = float(last_band_scale)

    def __call__(self, power: NDArray) -> NDArray[np.float64]:
        """Band powers (n_frames, n_bands) from bin powers (n_frames, n_bins)."""
        p = power[:, : self.stop]
        whole = np.add.reduceat(p, self.floor, axis=1)[:, :-1]
        if self._any_empty:
            whole[:, self.empty] = 0.0
        edge = p.take(self.floor, axis=1) * self.frac   # p[:, floor], the same values sooner
        out = whole + edge[:, 1:]   # float64 (edge is), in place below
        out -= edge[:, :-1]
        if self.last_band_scale != 1.0:
            out[:, -1] *= self.last_band_scale
        return out


class StreamingSpectrum:
    """Calibrated narrowband spectra, band levels and LA of a pressure stream.

    Attributes:
        config: the :class:`SpectrumConfig`.
        nfft: FFT and window length, samples.
        hop: hop between frames, samples.
        frequencies_hz: bin frequencies of :attr:`Frame.power_pa2`, Hz
            (bins from f_min to min(f_max, Nyquist)).
        band_centres_hz: exact IEC 61260-1 mid-band frequencies of
            :attr:`Frame.band_levels_db`, Hz: the bands with centres in
            f_min..f_max plus one neighbour band on each side (so that every
            band of the analysis range has both neighbours for the ISO 1996-2
            Annex K test), keeping only bands whose upper edge is at most
            the Nyquist frequency, and the first band that Nyquist cuts when
            the range needs it (see :attr:`band_partial`).
        band_edges_hz: (lower, upper) band-edge frequencies, Hz.
        band_resolved: per band, True where the band is at least four bins
            wide (see the module notes on narrow low-frequency bands).
        band_partial: per band, True for a band that Nyquist cuts: its level
            is that of the part below Nyquist at the part's mean power density
            (8 kHz: the 4 kHz band, 49 % measured; 11.025 kHz: 5 kHz, 90 %; 16 kHz: 8 kHz, 50 %;
            22.05 kHz: 10 kHz, 91 %; none at 32768 Hz and above).
        bin_spacing_hz: sample_rate / nfft, Hz.
        window_enbw_bins: equivalent noise bandwidth of the window, bins.
        frame_duration_s: nfft / sample_rate, s.
    """

    def __init__(self, config: SpectrumConfig) -> None:
        if not isinstance(config, SpectrumConfig):
            raise ParameterError('config', type(config).__name__, 'a SpectrumConfig')
        self.config = config
        fs = float(config.sample_rate_hz)
        self.sample_rate_hz = fs
        self.nfft = n = config.nfft
        self.hop = config.hop_samples
        self.bin_spacing_hz = df = fs / n
        self.frame_duration_s = n / fs
        self._dtype: type[np.floating[Any]] = np.float32 if config.precision == 'single' else np.float64
        window = get_window(config.window, n, fftbins=True)
        sum_w2 = float(np.sum(window**2))
        self.window_enbw_bins = float(n * sum_w2 / np.sum(window) ** 2)

        # The scale folds into the window: P_k = 2 |DFT(w x)_k|^2 / (N sum w^2).
        # Using w' = w sqrt(2 / (N sum w^2)) gives P_k = |DFT(w' x)_k|^2 at once;
        # 0 Hz and Nyquist (no negative-frequency twin) are halved afterwards.
        self._window = (window * math.sqrt(2.0 / (n * sum_w2))).astype(self._dtype)
        n_bins = n // 2 + 1
        f_all = np.arange(n_bins) * df
        nyquist = fs / 2.0
        f_hi = min(config.f_max_hz, nyquist)
        keep = np.flatnonzero((f_all >= config.f_min_hz) & (f_all <= f_hi))
        inner = third_octave_centres_hz(config.f_min_hz, f_hi)
        if keep.size < 3 or inner.size == 0:
            raise ParameterError('spectrum.f_max_hz', config.f_max_hz,
                                 f'a band from f_min_hz = {config.f_min_hz:g} Hz holding at least 3 bins '
                                 f'of {df:g} Hz and one one-third-octave centre, below Nyquist {nyquist:g} Hz')
        self._k0, self._k1 = int(keep[0]), int(keep[-1]) + 1
        self.frequencies_hz = f_all[self._k0:self._k1]
        self.frequencies_hz.flags.writeable = False

        g = 10.0 ** 0.1
        centres = np.concatenate(([inner[0] / g], inner, [inner[-1] * g]))
        lo, hi = third_octave_edges_hz(centres)
        ok = hi <= nyquist
        # The first band that Nyquist cuts, when it is one the analysis range needs (the upper
        # neighbour of a band with a centre in range, or such a band itself): its level from the
        # part below Nyquist at that part's mean power density (see _BandSummer). Without it the
        # top bands of the range have no upper neighbour and the Annex K rule cannot judge them:
        # at 8 kHz the 3150 Hz band, where a squeal cluster of sidebands fails the TNR rule but
        # stands 10-30 dB out of its band's neighbours.
        cut = int(np.count_nonzero(ok))
        top = cut < centres.size and nyquist - df / 2.0 - lo[cut] >= 4.0 * df   # 4 bins: as band_resolved
        if top:
            ok[cut] = True
        self.band_centres_hz = centres[ok]
        lo_b, hi_b = lo[ok], hi[ok]
        self.band_edges_hz = (lo_b, hi_b)
        #: per band, True where Nyquist cuts it and its power is extrapolated from the part below
        self.band_partial = hi_b > nyquist
        self.band_resolved = (hi_b - lo_b) >= 4.0 * df
        for arr in (self.band_centres_hz, self.band_resolved, self.band_partial, *self.band_edges_hz):
            arr.flags.writeable = False
        # Measured part of a cut band: up to the lower edge of the Nyquist bin, whose interval has no
        # upper half in a one-sided spectrum.
        edges = np.append(lo_b, min(hi_b[-1], nyquist - df / 2.0))
        self._bands = _BandSummer(edges, df, (hi_b[-1] - lo_b[-1]) / (edges[-1] - lo_b[-1]) if top else 1.0)
        with np.errstate(under='ignore'):
            a_lin = 10.0 ** (a_weighting_db(f_all) / 10.0)  # 0 at 0 Hz
        self._a_w: NDArray[Any] = a_lin.astype(self._dtype)
        self._chunk = max(1, _MAX_CHUNK_SAMPLES // n)
        self._base_size = 2 * n + self.hop
        self._buf = np.zeros(self._base_size, dtype=self._dtype)
        self._padded = np.zeros((0, n), dtype=self._dtype)   # see _analyse
        self._padded_used = 0   # its rows from this one on are zero
        self.reset()

    # --- stream state -----------------------------------------------------
    def reset(self, start_sample: int | None = None) -> None:
        """Drop buffered samples.

        Args:
            start_sample: ``None`` restores the initial state (frame index 0,
                next sample is stream sample 0). An integer keeps the frame
                index counting and makes the next pushed sample stream sample
                ``start_sample``, so frame times stay on the stream clock
                after a dropout.
        """
        self._fill = 0
        if start_sample is None:
            self._buf_start = 0
            self._index = 0
        else:
            self._buf_start = check_int('start_sample', start_sample, 0)

    @property
    def next_sample(self) -> int:
        """Stream index of the next sample :meth:`push` expects."""
        return self._buf_start + self._fill

    # --- processing -------------------------------------------------------
    def push(self, pressure_pa: ArrayLike, start_sample: int | None = None) -> list[Frame]:
        """Append a block of pressure samples and return the frames it completes.

        As :meth:`push_batch`, the frames one by one.
        """
        return self.push_batch(pressure_pa, start_sample).frames()

    def push_batch(self, pressure_pa: ArrayLike, start_sample: int | None = None) -> FrameBatch:
        """Append a block of pressure samples and return the frames it completes, as arrays.

        Args:
            pressure_pa: 1-D finite samples, Pa (any length, also 0).
            start_sample: stream index of the block's first sample; when it
                differs from :attr:`next_sample` the buffer is dropped and
                frames restart at ``start_sample`` (as :meth:`reset`).

        Returns:
            The completed frames in stream order (possibly none); the same
            frames for any cutting of the stream into blocks.

        Raises:
            ParameterError: samples not 1-D or not finite.
        """
        x = np.asarray(pressure_pa, dtype=np.float64)
        if x.ndim != 1:
            raise ParameterError('pressure_pa.shape', x.shape, 'a 1-D array')
        if not np.isfinite(x).all():
            raise ParameterError('pressure_pa', 'non-finite samples', 'finite values (condition the input first)')
        if start_sample is not None and start_sample != self.next_sample:
            self.reset(start_sample)
        need = self._fill + x.size
        if need > self._buf.size:
            grown = np.empty(max(need, 2 * self._buf.size), dtype=self._dtype)
            grown[: self._fill] = self._buf[: self._fill]
            self._buf = grown
        self._buf[self._fill:need] = x
        self._fill = need
        n_frames = 0 if need < self.nfft else (need - self.nfft) // self.hop + 1
        if n_frames == 0:
            return FrameBatch(self._index, np.zeros(0), np.zeros((0, self.frequencies_hz.size), self._dtype),
                              np.zeros((0, self.band_centres_hz.size)), np.zeros(0))
        frames = self._analyse(self._buf[:need], n_frames)
        used = n_frames * self.hop
        rest = need - used
        self._buf[:rest] = self._buf[used:need]  # overlapping move: numpy copies safely
        self._buf_start += used
        self._fill = rest
        if self._buf.size > 8 * self._base_size and rest <= self._base_size:
            self._buf = np.concatenate((self._buf[:rest], np.zeros(self._base_size - rest, self._dtype)))
        return frames

    def _analyse(self, data: NDArray[np.floating], n_frames: int) -> FrameBatch:
        # 2-D strided frame view (as sliding_window_view(data, nfft)[::hop],
        # built directly: the helper costs more than the FFT for small pushes).
        step = data.strides[0]
        view = np.ndarray((n_frames, self.nfft), data.dtype, data, 0, (self.hop * step, step))
        kept = np.empty((n_frames, self._k1 - self._k0), self._dtype)
        n_bands = self.band_centres_hz.size
        levels = np.empty(n_frames * (n_bands + 1))   # the band powers, then the LA powers
        bands = levels[:n_frames * n_bands].reshape(n_frames, n_bands)
        la = levels[n_frames * n_bands:]
        for c0 in range(0, n_frames, self._chunk):
            c1 = min(n_frames, c0 + self._chunk)
            m = c1 - c0
            if self._dtype is np.float32 and m % _SIMD_ROWS >= 2:
                # Zero rows up to a multiple of the SIMD width: pocketfft transforms that many rows
                # at once, so the two or three rows of a short block cost less as four (the same
                # bits per row: each lane does a row's scalar arithmetic).
                rows = m + _SIMD_ROWS - m % _SIMD_ROWS
                if self._padded.shape[0] < rows:
                    self._padded = np.zeros((rows, self.nfft), self._dtype)   # kept: no page faults per call
                    self._padded_used = 0
                windowed = self._padded[:rows]
                np.multiply(view[c0:c1], self._window, out=windowed[:m])
                if self._padded_used > m:
                    windowed[m:self._padded_used] = 0.0   # rows beyond stay zero from the start
                self._padded_used = m
                spec = rfft_rows()(windowed)[:m]
            else:
                spec = rfft_rows()(view[c0:c1] * self._window)
            power = np.abs(spec)
            power *= power
            power[:, ::power.shape[1] - 1] *= 0.5   # 0 Hz and Nyquist (n // 2 + 1 >= 2 bins)
            # einsum's row-wise sum of products, not BLAS gemv/gemm: the same bits whatever the
            # batch size (a test holds it to that), accumulated in the spectrum's precision.
            la[c0:c1] = np.einsum('ij,j->i', power, self._a_w)
            bands[c0:c1] = self._bands(power)
            kept[c0:c1] = power[:, self._k0:self._k1]
        # 10 lg(P) - 10 lg(p_ref^2) of the band powers and the LA powers side by side in one
        # array, in place (the same operations on each value as on two arrays).
        with np.errstate(divide='ignore'):
            np.log10(levels, out=levels)
        levels *= 10.0
        levels -= DB_P_REF
        kept.flags.writeable = False
        bands.flags.writeable = False
        # Integer sample indices of the frame starts (exact), plus half a frame, over the rate: as
        # Python numbers (exact integers, then the float64 addition and division numpy would do).
        start, hop, half, fs = self._buf_start, self.hop, self.nfft / 2.0, self.sample_rate_hz
        times = np.array([(start + hop * j + half) / fs for j in range(n_frames)], dtype=np.float64)
        batch = FrameBatch(self._index, times, kept, bands, la)
        self._index += n_frames
        return batch

    def interpolate_peak(self, power_pa2: ArrayLike, k: ArrayLike
                         ) -> tuple[NDArray[np.float64] | float, NDArray[np.float64] | float]:
        """:func:`interpolate_peak` on a :attr:`Frame.power_pa2` of this spectrum.

        Returns (frequency in Hz, sine mean-square pressure in Pa^2).
        """
        return interpolate_peak(power_pa2, k, self.bin_spacing_hz, float(self.frequencies_hz[0]),
                                self.config.window)
