"""Synthetic signals against closed forms (levels, Doppler kinematics, spectra)."""
import numpy as np
import pytest
from scipy.signal import hilbert

from squeal_ros.acoustics import P_REF_PA, SPEED_OF_SOUND_M_S
from squeal_ros.detection import synthetic as syn
from squeal_ros.validation import ParameterError

FS = 48000.0


def level_db(x):
    return 10.0 * np.log10(np.mean(np.square(x)) / P_REF_PA**2)


def inst_frequency(x, fs):
    phase = np.unwrap(np.angle(hilbert(x)))
    return np.gradient(phase) * fs / (2.0 * np.pi)


def test_tone_level_and_switching_times():
    x = syn.tone(2.0, FS, 1000.0, 94.0)
    # 94 dB re 20 uPa is 1.0024 Pa rms
    assert np.sqrt(np.mean(x * x)) == pytest.approx(1.00237, rel=1e-4)
    g = syn.tone(1.0, FS, 3000.0, 80.0, start_s=0.3, end_s=0.6, ramp_s=0.01)
    env = np.abs(hilbert(g)) / syn.amplitude_from_level(80.0)
    t = np.arange(g.size) / FS
    # half-amplitude points sit on the requested switching times
    assert np.interp(0.5, env[(t > 0.28) & (t < 0.32)], t[(t > 0.28) & (t < 0.32)]) == pytest.approx(0.3, abs=5e-4)
    assert np.max(np.abs(g[t < 0.29])) == 0.0 and np.max(np.abs(g[t > 0.61])) == 0.0


def test_chirp_instantaneous_frequency_is_linear():
    x = syn.chirp(2.0, FS, 1000.0, 1600.0, 80.0, start_s=0.5, end_s=1.5)
    t = np.arange(x.size) / FS
    f = inst_frequency(x, FS)
    sel = (t > 0.6) & (t < 1.4)
    expected = 1000.0 + 600.0 * (t[sel] - 0.5)
    assert np.max(np.abs(f[sel] - expected)) < 1.0


def test_harmonic_tone_partial_levels():
    x = syn.harmonic_tone(2.0, FS, 700.0, 80.0, (0.0, -6.0, -12.0))
    for k, rel in ((1, 0.0), (2, -6.0), (3, -12.0)):
        p = syn.band_power_pa2(x, FS, k * 700.0 - 5.0, k * 700.0 + 5.0)
        assert 10.0 * np.log10(p / P_REF_PA**2) == pytest.approx(80.0 + rel, abs=0.01)


def test_passby_emission_time_solves_the_retarded_time_equation():
    t = np.linspace(-3.0, 5.0, 101)
    v, d, t0 = 25.0, 7.5, 1.0
    tau = syn.passby_emission_time(t, v, d, t0)
    r = np.hypot(v * (tau - t0), d)
    np.testing.assert_allclose(tau + r / SPEED_OF_SOUND_M_S, t, atol=1e-12)
    assert np.all(tau < t)


def test_passby_received_frequency_limits_and_derivative():
    v, d, t0, f0 = 30.0, 5.0, 0.0, 2000.0
    m = v / SPEED_OF_SOUND_M_S
    far = syn.passby_received_frequency(np.array([-200.0, 200.0]), f0, v, d, t0)
    np.testing.assert_allclose(far, [f0 / (1 - m), f0 / (1 + m)], rtol=1e-5)
    # sound emitted at closest approach (u = 0) arrives at t0 + d/c unshifted
    assert syn.passby_received_frequency(t0 + d / SPEED_OF_SOUND_M_S, f0, v, d, t0) == pytest.approx(f0, rel=1e-12)
    # f = f0 dtau/dt, against a numerical derivative
    t = np.linspace(-1.0, 1.0, 2001)
    tau = syn.passby_emission_time(t, v, d, t0)
    num = f0 * np.gradient(tau, t)
    np.testing.assert_allclose(syn.passby_received_frequency(t, f0, v, d, t0)[1:-1], num[1:-1], rtol=2e-4)


def test_doppler_passby_signal_follows_the_kinematics():
    v, d, t0, f0 = 20.0, 7.5, 1.5, 1500.0
    x = syn.doppler_passby(3.0, FS, f0, 80.0, v, d, t0)
    t = np.arange(x.size) / FS
    f = inst_frequency(x, FS)
    sel = (t > 0.3) & (t < 2.7)
    expected = syn.passby_received_frequency(t[sel], f0, v, d, t0)
    assert np.max(np.abs(f[sel] - expected)) < 0.5
    env = np.abs(hilbert(x))
    # amplitude d / r(tau): full amplitude when the closest-approach sound arrives
    i = int(round((t0 + d / SPEED_OF_SOUND_M_S) * FS))
    assert env[i] == pytest.approx(syn.amplitude_from_level(80.0), rel=2e-3)


def test_rolling_noise_level_spectrum_and_seed():
    x = syn.rolling_noise(10.0, FS, 85.0, 3)
    assert level_db(x) == pytest.approx(85.0, abs=1e-9)
    np.testing.assert_array_equal(x, syn.rolling_noise(10.0, FS, 85.0, 3))
    assert not np.allclose(x, syn.rolling_noise(10.0, FS, 85.0, 4))
    # PSD ~ (1/f) / (1 + (f/1500)^3): about equal power in the octaves 250-500 and 500-1000 Hz
    f = np.linspace(250.0, 1000.0, 7501)
    shape = 1 / f / (1 + (f / 1500.0) ** 3)
    expected = 10 * np.log10(np.trapezoid(shape[f <= 500], f[f <= 500]) / np.trapezoid(shape[f >= 500], f[f >= 500]))
    b1 = syn.band_power_pa2(x, FS, 250.0, 500.0)
    b2 = syn.band_power_pa2(x, FS, 500.0, 1000.0)
    assert 10 * np.log10(b1 / b2) == pytest.approx(expected, abs=0.3)
    # above the corner an extra f^-3: octave 4-8 kHz vs 2-4 kHz about -9 dB
    hi = 10 * np.log10(syn.band_power_pa2(x, FS, 4000.0, 8000.0) / syn.band_power_pa2(x, FS, 2000.0, 4000.0))
    f = np.linspace(2000.0, 8000.0, 6001)
    shape = 1 / f / (1 + (f / 1500.0) ** 3)
    upper, lower = f >= 4000, f <= 4000
    expected = 10 * np.log10(np.trapezoid(shape[upper], f[upper]) / np.trapezoid(shape[lower], f[lower]))
    assert hi == pytest.approx(expected, abs=0.3)


def test_flanging_noise_band_and_level():
    x = syn.flanging_noise(8.0, FS, 80.0, 5)
    total = np.mean(x * x)
    assert syn.band_power_pa2(x, FS, 2800.0, 9200.0) / total > 0.995
    assert level_db(x) == pytest.approx(80.0, abs=0.3)
    env = np.abs(hilbert(x))
    # the 3 Hz amplitude modulation shows in the envelope spectrum
    spec = np.abs(np.fft.rfft(env - env.mean()))
    freqs = np.fft.rfftfreq(env.size, 1 / FS)
    assert abs(freqs[np.argmax(spec[freqs < 50])] - 3.0) < 0.2


def test_rail_joints_are_short_broadband_bursts():
    times = np.arange(0.1, 9.9, 0.25)
    x = syn.rail_joint_impacts(10.0, FS, times, 100.0, 7, decay_s=0.004, corner_hz=None)
    t = np.arange(x.size) / FS
    inside = np.zeros(x.size, bool)
    for t0 in times:
        inside |= (t >= t0) & (t < t0 + 0.032)
    assert np.all(x[~inside] == 0.0)
    # white bursts: equal power per Hz at 1-2 kHz and 4-8 kHz within the scatter
    d1 = syn.band_power_pa2(x, FS, 1000.0, 2000.0) / 1000.0
    d2 = syn.band_power_pa2(x, FS, 4000.0, 8000.0) / 4000.0
    assert abs(10 * np.log10(d1 / d2)) < 1.0
    # the contact filter: 2nd-order Butterworth low-pass at 2 kHz by the bilinear transform,
    # |H|^2 = 1 / (1 + (tan(pi f/fs) / tan(pi fc/fs))^4)
    y = syn.rail_joint_impacts(10.0, FS, times, 100.0, 7, decay_s=0.004, corner_hz=2000.0)
    e1 = syn.band_power_pa2(y, FS, 7000.0, 7100.0) / syn.band_power_pa2(x, FS, 7000.0, 7100.0)
    warped = np.tan(np.pi * 7050.0 / FS) / np.tan(np.pi * 2000.0 / FS)
    assert 10 * np.log10(e1) == pytest.approx(-10 * np.log10(1 + warped**4), abs=0.3)


def test_bell_partials_and_strikes():
    x = syn.warning_bell(3.0, FS, 80.0, strike_interval_s=0.5)
    spec = np.abs(np.fft.rfft(x))
    freqs = np.fft.rfftfreq(x.size, 1 / FS)
    top = freqs[np.argsort(spec)[-200:]]
    for fp in (1520.0, 2470.0, 3190.0, 4060.0):
        assert np.min(np.abs(top - fp)) < 2.0
    env = np.abs(hilbert(x))
    t = np.arange(x.size) / FS
    # a strike every 0.5 s: the envelope rises right after each strike time
    for ts in (0.5, 1.0, 1.5, 2.0):
        before = env[(t > ts - 0.02) & (t < ts - 0.005)].mean()
        after = env[(t > ts + 0.005) & (t < ts + 0.02)].mean()
        assert after > 1.5 * before


def test_scale_to_snr_sets_the_critical_band_ratio():
    n = syn.rolling_noise(4.0, FS, 70.0, 11)
    tone_power = syn.amplitude_from_level(80.0) ** 2 / 2
    scaled = syn.scale_to_snr(n, FS, tone_power, 12.0, tone_frequency_hz=2000.0)
    from squeal_ros.detection.tonal import critical_band_edges_hz
    lo, hi = critical_band_edges_hz(2000.0)
    ratio = tone_power / syn.band_power_pa2(scaled, FS, float(lo), float(hi))
    assert 10 * np.log10(ratio) == pytest.approx(12.0, abs=1e-9)
    with pytest.raises(ParameterError, match='tone_frequency_hz'):
        syn.scale_to_snr(n, FS, tone_power, 12.0)


def test_bad_arguments_name_the_field():
    with pytest.raises(ParameterError, match='duration_s'):
        syn.tone(-1.0, FS, 1000.0, 80.0)
    with pytest.raises(ParameterError, match='speed_m_s'):
        syn.passby_emission_time(0.0, 400.0, 5.0, 0.0)
    with pytest.raises(ParameterError, match='end_s'):
        syn.tone(1.0, FS, 1000.0, 80.0, start_s=0.5, end_s=0.2)
