"""Seeded synthetic microphone signals for tests, benchmarks and bag generation.

Every function is pure: the output depends only on the arguments; random
signals take a :class:`numpy.random.Generator` (or an integer seed) and draw
from it. Pressures are in Pa, times in s, frequencies in Hz, levels in
dB re 20 uPa (unweighted) unless stated.

Signal models:

- Stationary tones, harmonic series, chirps: sines with a phase integrated
  from the instantaneous frequency, raised-cosine switched on and off.
- Doppler pass-by (:func:`doppler_passby`): a point source moving at speed V
  along a straight line at closest distance d from the microphone, with the
  exact retarded-time model: the sound received at time t was emitted at
  tau solving ``t = tau + r(tau) / c``; pressure ``A d / r(tau) sin(2 pi f0
  tau)`` (spherical 1/r spreading, amplitude A at the closest distance). The
  received frequency is ``f0 / (1 - M cos theta)``, M = V/c, theta between
  the velocity and the source-to-microphone direction at emission; it tends
  to ``f0 / (1 -/+ M)`` far before/after the pass.
- Rolling noise (:func:`rolling_noise`): Gaussian noise whose power spectral
  density falls as 1/f (flat one-third-octave levels, like rolling noise
  between 250 Hz and 1 kHz) and rolls off by a further f^-3 above a corner
  (about -9 dB per octave in band level, as the measured decay of rolling
  noise above 2 kHz), with a high-pass at 50 Hz.
- Flanging (:func:`flanging_noise`): band-passed Gaussian noise (default
  3-9 kHz) with an amplitude modulation, the broadband high-frequency
  "flanging noise" of Thompson et al. 2016 (review, section 1).
- Rail joints (:func:`rail_joint_impacts`): exponentially decaying broadband
  bursts, one per wheel passing the joint, low-passed by the contact filter.
- Warning bell (:func:`warning_bell`): inharmonic partials struck repeatedly,
  each strike decaying exponentially: a tonal distractor that is not squeal.

SNR: :func:`scale_to_snr` scales a noise realisation so that a tone's mean
square over the noise's mean square within a stated band (by default the
critical band around the tone, ECMA-74 Annex D) equals the requested ratio.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from squeal_ros.acoustics import P_REF_PA, SPEED_OF_SOUND_M_S
from squeal_ros.detection.tonal import critical_band_edges_hz
from squeal_ros.validation import ParameterError, check_int, check_real

__all__ = [
    'amplitude_from_level', 'band_power_pa2', 'chirp', 'doppler_passby',
    'flanging_noise', 'harmonic_tone', 'passby_emission_time', 'passby_received_frequency',
    'rail_joint_impacts', 'rng_from', 'rolling_noise', 'scale_to_snr', 'tone', 'warning_bell',
]


def rng_from(seed: int | np.random.Generator) -> np.random.Generator:
    """A Generator from an integer seed, or the Generator itself."""
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(check_int('seed', seed, 0))


def amplitude_from_level(level_db: float) -> float:
    """Peak amplitude, Pa, of a sine of sound pressure level ``level_db`` dB re 20 uPa."""
    return float(np.sqrt(2.0) * P_REF_PA * 10.0 ** (check_real('level_db', level_db) / 20.0))


def _n_samples(duration_s: float, sample_rate_hz: float) -> int:
    check_real('duration_s', duration_s, 0.0, 3600.0, lo_open=True, unit='s')
    check_real('sample_rate_hz', sample_rate_hz, 1000.0, 384000.0, unit='Hz')
    return int(round(duration_s * sample_rate_hz))


def _gate(t: NDArray[np.float64], start_s: float, end_s: float | None, ramp_s: float) -> NDArray[np.float64]:
    """Raised-cosine on/off envelope: 0 before start, 1 inside, 0 after end."""
    check_real('ramp_s', ramp_s, 0.0, unit='s')
    end = np.inf if end_s is None else end_s
    if end <= start_s:
        raise ParameterError('end_s', end_s, f'greater than start_s = {start_s:g} s')
    if ramp_s == 0.0:
        return ((t >= start_s) & (t < end)).astype(float)
    on = np.clip((t - start_s) / ramp_s + 0.5, 0.0, 1.0)
    off = np.clip((end - t) / ramp_s + 0.5, 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * on)) * 0.5 * (1.0 - np.cos(np.pi * off))


def _phase_from_frequency(freq_hz: NDArray[np.float64], sample_rate_hz: float, phase_rad: float) -> NDArray[np.float64]:
    """Phase of a sine with instantaneous frequency ``freq_hz`` (trapezoidal integral)."""
    inc = np.empty_like(freq_hz)
    inc[0] = 0.0
    inc[1:] = 0.5 * (freq_hz[1:] + freq_hz[:-1]) / sample_rate_hz
    return phase_rad + 2.0 * np.pi * np.cumsum(inc)


def tone(duration_s: float, sample_rate_hz: float, frequency_hz: float, level_db: float,
         start_s: float = 0.0, end_s: float | None = None, ramp_s: float = 0.002,
         phase_rad: float = 0.0) -> NDArray[np.float64]:
    """Stationary sine of ``level_db`` dB re 20 uPa, on between ``start_s`` and ``end_s``.

    The raised-cosine ramps of ``ramp_s`` are centred on the switching times,
    so the half-amplitude points are exactly ``start_s`` and ``end_s``.
    """
    n = _n_samples(duration_s, sample_rate_hz)
    f = check_real('frequency_hz', frequency_hz, 0.0, sample_rate_hz / 2.0, lo_open=True, hi_open=True, unit='Hz')
    t = np.arange(n) / sample_rate_hz
    return amplitude_from_level(level_db) * _gate(t, start_s, end_s, ramp_s) * np.sin(2.0 * np.pi * f * t + phase_rad)


def harmonic_tone(duration_s: float, sample_rate_hz: float, fundamental_hz: float, level_db: float,
                  relative_levels_db: Sequence[float] = (0.0, -6.0, -12.0), start_s: float = 0.0,
                  end_s: float | None = None, ramp_s: float = 0.002) -> NDArray[np.float64]:
    """Harmonic series: partial k (1-based) at k f0 and ``level_db + relative_levels_db[k-1]``.

    Partials above Nyquist are left out.
    """
    n = _n_samples(duration_s, sample_rate_hz)
    t = np.arange(n) / sample_rate_hz
    gate = _gate(t, start_s, end_s, ramp_s)
    out = np.zeros(n)
    for k, rel in enumerate(relative_levels_db, start=1):
        fk = k * fundamental_hz
        if fk < sample_rate_hz / 2.0:
            out += amplitude_from_level(level_db + rel) * np.sin(2.0 * np.pi * fk * t + 0.7 * k)
    return out * gate


def chirp(duration_s: float, sample_rate_hz: float, f_start_hz: float, f_end_hz: float, level_db: float,
          start_s: float = 0.0, end_s: float | None = None, ramp_s: float = 0.002) -> NDArray[np.float64]:
    """Linear chirp from ``f_start_hz`` at ``start_s`` to ``f_end_hz`` at ``end_s`` (or the end).

    The instantaneous frequency is ``f_start + (f_end - f_start) (t - start) /
    (end - start)`` while the chirp is on.
    """
    n = _n_samples(duration_s, sample_rate_hz)
    t = np.arange(n) / sample_rate_hz
    end = duration_s if end_s is None else end_s
    frac = np.clip((t - start_s) / (end - start_s), 0.0, 1.0)
    freq = f_start_hz + (f_end_hz - f_start_hz) * frac
    return amplitude_from_level(level_db) * _gate(t, start_s, end_s, ramp_s) * np.sin(
        _phase_from_frequency(freq, sample_rate_hz, 0.0))


def passby_emission_time(t_s: ArrayLike, speed_m_s: float, closest_distance_m: float,
                         closest_time_s: float, speed_of_sound_m_s: float = SPEED_OF_SOUND_M_S) -> NDArray[np.float64]:
    """Emission time tau, s, of the sound received at ``t_s`` from a moving source.

    The source is at ``x = V (tau - t0)`` on a line at distance d from the
    microphone (t0 = ``closest_time_s``, the time of closest approach of the
    source). With u = tau - t0 and T = t - t0, ``c (T - u) = sqrt(V^2 u^2 + d^2)``
    has the retarded root ``u = (c^2 T - sqrt(c^2 V^2 T^2 + d^2 (c^2 - V^2))) /
    (c^2 - V^2)`` (subsonic source).
    """
    c = float(speed_of_sound_m_s)
    v = check_real('speed_m_s', speed_m_s, 0.0, c, hi_open=True, unit='m/s')
    d = check_real('closest_distance_m', closest_distance_m, 0.0, lo_open=True, unit='m')
    big_t = np.asarray(t_s, dtype=float) - closest_time_s
    u = (c * c * big_t - np.sqrt(c * c * v * v * big_t * big_t + d * d * (c * c - v * v))) / (c * c - v * v)
    return u + closest_time_s


def passby_received_frequency(t_s: ArrayLike, frequency_hz: float, speed_m_s: float, closest_distance_m: float,
                              closest_time_s: float,
                              speed_of_sound_m_s: float = SPEED_OF_SOUND_M_S) -> NDArray[np.float64]:
    """Instantaneous received frequency, Hz, of a pass-by: ``f0 dtau/dt``.

    From ``t = tau + r(tau)/c``: ``dt/dtau = 1 + V^2 u / (c r)`` = 1 - M cos(theta),
    so f = f0 / (1 - M cos theta) with cos theta = -V u / r (positive while
    the source approaches).
    """
    c = float(speed_of_sound_m_s)
    tau = passby_emission_time(t_s, speed_m_s, closest_distance_m, closest_time_s, c)
    u = tau - closest_time_s
    r = np.sqrt((speed_m_s * u) ** 2 + closest_distance_m**2)
    return frequency_hz / (1.0 + speed_m_s * speed_m_s * u / (c * r))


def doppler_passby(duration_s: float, sample_rate_hz: float, frequency_hz: float, level_db: float,
                   speed_m_s: float, closest_distance_m: float, closest_time_s: float,
                   harmonic_levels_db: Sequence[float] = (),
                   speed_of_sound_m_s: float = SPEED_OF_SOUND_M_S) -> NDArray[np.float64]:
    """Tone of a moving source as received by a wayside microphone (retarded time).

    Args:
        level_db: level at the microphone when the sound emitted at the closest
            distance arrives, dB re 20 uPa; the amplitude scales as d / r(tau).
        harmonic_levels_db: levels of partials 2, 3, ... relative to the
            fundamental, dB (each partial k at k f0, same geometry).
    """
    n = _n_samples(duration_s, sample_rate_hz)
    t = np.arange(n) / sample_rate_hz
    tau = passby_emission_time(t, speed_m_s, closest_distance_m, closest_time_s, speed_of_sound_m_s)
    r = np.sqrt((speed_m_s * (tau - closest_time_s)) ** 2 + closest_distance_m**2)
    spread = closest_distance_m / r
    out = amplitude_from_level(level_db) * np.sin(2.0 * np.pi * frequency_hz * tau)
    for k, rel in enumerate(harmonic_levels_db, start=2):
        out += amplitude_from_level(level_db + rel) * np.sin(2.0 * np.pi * k * frequency_hz * tau + 0.7 * k)
    return out * spread


def _shaped_noise(n: int, sample_rate_hz: float, psd_shape, rng: np.random.Generator) -> NDArray[np.float64]:
    """Gaussian noise with power spectral density proportional to ``psd_shape(f)``, unit variance."""
    white = rng.standard_normal(n)
    spec = np.fft.rfft(white)
    f = np.fft.rfftfreq(n, 1.0 / sample_rate_hz)
    spec *= np.sqrt(psd_shape(f))
    x = np.fft.irfft(spec, n)
    rms = np.sqrt(np.mean(x * x))
    return x / rms if rms > 0 else x


def rolling_noise(duration_s: float, sample_rate_hz: float, level_db: float, seed: int | np.random.Generator,
                  corner_hz: float = 1500.0, highpass_hz: float = 50.0) -> NDArray[np.float64]:
    """Broadband rolling-noise-like Gaussian noise of overall level ``level_db`` (unweighted).

    PSD ~ (1/f) / (1 + (f/corner)^3) times a second-order high-pass
    (f/hp)^4 / (1 + (f/hp)^4).
    """
    n = _n_samples(duration_s, sample_rate_hz)
    rng = rng_from(seed)
    fc = check_real('corner_hz', corner_hz, 10.0, unit='Hz')
    hp = check_real('highpass_hz', highpass_hz, 1.0, unit='Hz')

    def shape(f: NDArray[np.float64]) -> NDArray[np.float64]:
        g = np.maximum(f, 1e-3)
        q = (g / hp) ** 4
        return (1.0 / g) / (1.0 + (g / fc) ** 3) * q / (1.0 + q)

    rms = amplitude_from_level(level_db) / np.sqrt(2.0)
    return rms * _shaped_noise(n, sample_rate_hz, shape, rng)


def flanging_noise(duration_s: float, sample_rate_hz: float, level_db: float, seed: int | np.random.Generator,
                   band_hz: tuple[float, float] = (3000.0, 9000.0), modulation_hz: float = 3.0,
                   modulation_depth: float = 0.6, start_s: float = 0.0, end_s: float | None = None,
                   ramp_s: float = 0.02) -> NDArray[np.float64]:
    """Band-passed Gaussian noise with sinusoidal amplitude modulation.

    ``level_db`` is the level of the unmodulated noise, dB re 20 uPa; the
    envelope is ``(1 + m sin(2 pi f_m t)) / sqrt(1 + m^2/2)`` so the mean
    square stays that of ``level_db``. Band edges have 200 Hz raised-cosine
    skirts so that no band edge looks like a tone.
    """
    n = _n_samples(duration_s, sample_rate_hz)
    rng = rng_from(seed)
    lo, hi = band_hz
    check_real('band_hz[0]', lo, 0.0, lo_open=True, unit='Hz')
    check_real('band_hz[1]', hi, lo, sample_rate_hz / 2.0, lo_open=True, unit='Hz')
    m = check_real('modulation_depth', modulation_depth, 0.0, 1.0)
    skirt = 200.0

    def shape(f: NDArray[np.float64]) -> NDArray[np.float64]:
        up = np.clip((f - lo) / skirt + 0.5, 0.0, 1.0)
        down = np.clip((hi - f) / skirt + 0.5, 0.0, 1.0)
        return (0.5 - 0.5 * np.cos(np.pi * up)) * (0.5 - 0.5 * np.cos(np.pi * down))

    t = np.arange(n) / sample_rate_hz
    env = (1.0 + m * np.sin(2.0 * np.pi * modulation_hz * t)) / np.sqrt(1.0 + m * m / 2.0)
    rms = amplitude_from_level(level_db) / np.sqrt(2.0)
    return rms * env * _gate(t, start_s, end_s, ramp_s) * _shaped_noise(n, sample_rate_hz, shape, rng)


def rail_joint_impacts(duration_s: float, sample_rate_hz: float, times_s: Sequence[float], peak_level_db: float,
                       seed: int | np.random.Generator, decay_s: float = 0.004,
                       corner_hz: float | None = 2000.0) -> NDArray[np.float64]:
    """Impulsive rail-joint noise: at each time a Gaussian burst decaying as exp(-t/decay).

    ``peak_level_db`` is the level of the burst's initial mean square
    (before the low-pass), dB re 20 uPa. The bursts are broadband without
    tones; ``corner_hz`` applies a second-order Butterworth low-pass, the
    contact filter that attenuates the impact force at wavelengths shorter
    than the contact patch (impact noise is mainly below 2 kHz); ``None``
    keeps them white.
    """
    n = _n_samples(duration_s, sample_rate_hz)
    rng = rng_from(seed)
    tau = check_real('decay_s', decay_s, 1e-4, 0.1, unit='s')
    length = int(8.0 * tau * sample_rate_hz)
    env = np.exp(-np.arange(length) / (tau * sample_rate_hz))
    rms = amplitude_from_level(peak_level_db) / np.sqrt(2.0)
    out = np.zeros(n)
    for t0 in times_s:
        i0 = int(round(t0 * sample_rate_hz))
        if i0 >= n or i0 < 0:
            continue
        m = min(length, n - i0)
        out[i0:i0 + m] += rms * env[:m] * rng.standard_normal(m)
    if corner_hz is not None:
        fc = check_real('corner_hz', corner_hz, 10.0, sample_rate_hz / 2.0, hi_open=True, unit='Hz')
        from scipy.signal import butter, sosfilt  # where used: scipy.signal is slow to import
        out = sosfilt(butter(2, fc, fs=sample_rate_hz, output='sos'), out)
    return out


def warning_bell(duration_s: float, sample_rate_hz: float, level_db: float,
                 partials_hz: Sequence[float] = (1520.0, 2470.0, 3190.0, 4060.0),
                 partial_levels_db: Sequence[float] = (0.0, -3.0, -6.0, -9.0), strike_interval_s: float = 0.5,
                 decay_s: float = 0.35, start_s: float = 0.0, end_s: float | None = None) -> NDArray[np.float64]:
    """Level-crossing bell: inharmonic partials (1.5-4 kHz) struck every ``strike_interval_s``.

    Each strike starts every partial at ``level_db + partial_levels_db[i]``
    (dB re 20 uPa at the strike) with an exponential decay of time constant
    ``decay_s``; strikes add to the ringing of the previous ones. The partial
    ratios 1 : 1.63 : 2.10 : 2.67 are inharmonic, as for a struck bell.
    """
    n = _n_samples(duration_s, sample_rate_hz)
    if len(partial_levels_db) != len(partials_hz):
        raise ParameterError('partial_levels_db', list(partial_levels_db),
                             f'one level per partial ({len(partials_hz)})')
    dt = check_real('strike_interval_s', strike_interval_s, 0.01, unit='s')
    tau = check_real('decay_s', decay_s, 0.001, unit='s')
    t = np.arange(n) / sample_rate_hz
    end = duration_s if end_s is None else end_s
    strikes = np.arange(start_s, end, dt)
    env = np.zeros(n)
    for ts in strikes:
        on = t >= ts
        env[on] += np.exp(-(t[on] - ts) / tau)
    out = np.zeros(n)
    for f, rel in zip(partials_hz, partial_levels_db):
        out += amplitude_from_level(level_db + rel) * np.sin(2.0 * np.pi * f * t)
    return out * env


def band_power_pa2(x: ArrayLike, sample_rate_hz: float, f_lo_hz: float, f_hi_hz: float) -> float:
    """Mean square of ``x`` within [f_lo, f_hi], Pa^2 (Parseval over the FFT of the whole signal)."""
    s = np.asarray(x, dtype=float)
    n = s.size
    spec = np.fft.rfft(s)
    f = np.fft.rfftfreq(n, 1.0 / sample_rate_hz)
    p = np.abs(spec) ** 2 * 2.0 / (n * n)
    p[0] /= 2.0
    if n % 2 == 0:
        p[-1] /= 2.0
    sel = (f >= f_lo_hz) & (f <= f_hi_hz)
    return float(np.sum(p[sel]))


def scale_to_snr(noise: ArrayLike, sample_rate_hz: float, tone_power_pa2: float, snr_db: float,
                 band_hz: tuple[float, float] | None = None,
                 tone_frequency_hz: float | None = None) -> NDArray[np.float64]:
    """Scale ``noise`` so that tone mean square / noise mean square in a band = 10^(snr/10).

    Args:
        tone_power_pa2: mean square of the tone, Pa^2 (A^2/2 for amplitude A).
        band_hz: the band in which the noise power is counted; default the
            critical band around ``tone_frequency_hz`` (:func:`critical_band_edges_hz`).
    """
    if band_hz is None:
        if tone_frequency_hz is None:
            raise ParameterError('tone_frequency_hz', None, 'a frequency when band_hz is not given')
        lo, hi = critical_band_edges_hz(tone_frequency_hz)
        band_hz = (float(lo), float(hi))
    x = np.asarray(noise, dtype=float)
    pn = band_power_pa2(x, sample_rate_hz, band_hz[0], band_hz[1])
    if pn <= 0.0:
        raise ParameterError('noise', 'no power in band', f'noise with power in {band_hz} Hz')
    target = tone_power_pa2 / 10.0 ** (check_real('snr_db', snr_db) / 10.0)
    return x * np.sqrt(target / pn)
