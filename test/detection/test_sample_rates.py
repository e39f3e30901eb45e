"""The detector gives the same squeal events whatever the recorder's sample rate.

The analysis is defined in seconds and hertz (frames of 0.171 s, hop 50 ms, critical bands, gates
in Hz): only the rounding of the FFT length to a fast size (0.1707-0.1715 s, bins 5.83-5.86 Hz) and
of the hop to whole samples (32768 Hz: 1638 samples, 49.99 ms) differ between rates. A squeal that
glides, is amplitude-modulated and drops out briefly is generated at each rate from the same
analytic expression (not resampled), in rolling noise scaled to the same SNR in the tone's critical
band, and must give one event at every rate, with edges within one hop of each other and of the
switching times, and a tracked frequency within 0.1 % of the true instantaneous frequency (0.2 % for
the frequency of the loudest frame, which may overlap a switching).
"""
import numpy as np
import pytest

from squeal_ros.detection import synthetic as syn
from squeal_ros.detection.detector import Detector, DetectorConfig
from squeal_ros.detection.flanging import FlangingConfig

RATES = (16000.0, 32768.0, 44100.0, 48000.0, 96000.0)
F0 = 2400.0          # Hz at switch-on
GLIDE = 0.008        # relative frequency change per second (+2 % over the squeal)
AM_HZ, AM_DEPTH = 5.0, 0.6
ON_S, OFF_S = 1.0, 3.5
DROPOUT_S = (2.2, 2.35)   # a short dropout inside the squeal: one episode
DURATION_S = 4.5
SNR_DB = 25.0
HOP_S = 0.05


def true_frequency_hz(t):
    """Instantaneous frequency of the synthetic squeal, Hz (a linear glide)."""
    return F0 * (1.0 + GLIDE * (np.asarray(t, dtype=float) - ON_S))


def squeal_signal(fs: float, seed: int) -> np.ndarray:
    """The glide with amplitude modulation and a dropout, Pa, in rolling noise, sampled at ``fs``."""
    t = np.arange(int(round(DURATION_S * fs))) / fs
    # phase: the integral of true_frequency_hz, exact at every rate
    phase = 2.0 * np.pi * F0 * ((t - ON_S) + 0.5 * GLIDE * (t - ON_S) ** 2)
    ramp = 0.002

    def on(a: float, b: float) -> np.ndarray:
        up = np.clip((t - a) / ramp + 0.5, 0.0, 1.0)
        down = np.clip((b - t) / ramp + 0.5, 0.0, 1.0)
        return (0.5 - 0.5 * np.cos(np.pi * up)) * (0.5 - 0.5 * np.cos(np.pi * down))

    gate = on(ON_S, DROPOUT_S[0]) + on(DROPOUT_S[1], OFF_S)
    envelope = (1.0 + AM_DEPTH * np.sin(2.0 * np.pi * AM_HZ * t)) / np.sqrt(1.0 + AM_DEPTH**2 / 2.0)
    amplitude = syn.amplitude_from_level(80.0)
    tone = amplitude * gate * envelope * np.sin(phase)
    noise = syn.rolling_noise(DURATION_S, fs, 60.0, seed)
    noise = syn.scale_to_snr(noise, fs, amplitude**2 / 2.0, SNR_DB, tone_frequency_hz=F0)
    return tone + noise


def squeal_events(fs: float, seed: int):
    det = Detector(DetectorConfig(sample_rate_hz=fs))
    x = squeal_signal(fs, seed)
    block = int(fs / 10)      # 100 ms blocks, as a node receives them
    events = []
    for i in range(0, x.size, block):
        events += det.push(x[i:i + block]).events
    events += det.finish().events
    return [e for e in events if e.kind == 'squeal'], det


def steady(times) -> np.ndarray:
    """Frames whose window (0.171 s) lies wholly inside the tone: no switching inside it."""
    switches = np.array([ON_S, *DROPOUT_S, OFF_S])
    return np.min(np.abs(np.asarray(times)[:, None] - switches[None, :]), axis=1) > 0.09


@pytest.mark.parametrize('seed', [0, 1])
def test_same_squeal_event_at_every_sample_rate(seed):
    found = {}
    for fs in RATES:
        events, det = squeal_events(fs, seed)
        assert len(events) == 1, (fs, [e.to_dict() for e in events])
        e = events[0]
        found[fs] = e
        # the hop is 50 ms to the sample (49.99 ms at 32768 Hz)
        assert abs(det.hop_s - HOP_S) <= 0.5 / fs
        assert e.start_s == pytest.approx(ON_S, abs=HOP_S) and e.end_s == pytest.approx(OFF_S, abs=HOP_S), fs
        times, freqs = (np.asarray(v) for v in e.history[:2])
        inside = steady(times)
        assert inside.sum() >= 35, fs
        # Two-bin interpolation of a gliding, modulated tone 25 dB over its critical-band noise:
        # within 0.1 % (1.0 Hz, 0.17 bin; a bin spacing taken from another rate would be 0.14-0.5 % off).
        rel = np.abs(freqs[inside] / true_frequency_hz(times[inside]) - 1.0)
        assert rel.max() <= 0.001, (fs, float(rel.max()))
        # The event's frequency is its loudest frame's: within 0.2 % of the glide at that frame
        # (frames that overlap a switching see part of the tone only).
        at = times[np.argmin(np.abs(freqs - e.frequency_hz))]
        assert e.frequency_hz == pytest.approx(float(true_frequency_hz(at)), rel=0.002), (fs, at)
    ref = found[48000.0]
    t_ref, f_ref = (np.asarray(v) for v in ref.history[:2])
    common = steady(t_ref)
    for fs, e in found.items():
        assert abs(e.start_s - ref.start_s) <= HOP_S and abs(e.end_s - ref.end_s) <= HOP_S, (fs, e, ref)
        t, f = (np.asarray(v) for v in e.history[:2])
        other = np.interp(t_ref[common], t, f)
        assert np.abs(other / f_ref[common] - 1.0).max() <= 0.002, fs


@pytest.mark.parametrize('fs', [8000.0, 16000.0, 48000.0])
def test_squeal_with_sidebands_below_nyquist_is_one_event_at_every_rate(fs):
    # A 3.3 kHz squeal that starts pure and then is amplitude-modulated 100 % at 30 Hz: its sidebands
    # at +-30 Hz (a quarter of the carrier's power each) lie in its critical band, so the TNR
    # rule (carrier over the rest of the band: 3 dB < 8 dB) fails and only the one-third-octave rule
    # (the 3150 Hz band stands out of its neighbours) keeps the track. At 8 kHz that band's upper
    # neighbour, the 4 kHz band, is half above Nyquist: read from its part below, the rule works as at
    # 48 kHz (without it the event ended where the modulation began, at 1.5 s).
    f0, on_s, am_s, off_s, dur_s = 3300.0, 1.0, 1.5, 3.0, 4.0
    t = np.arange(int(dur_s * fs)) / fs
    depth = np.where(t >= am_s, 1.0, 0.0)
    amplitude = syn.amplitude_from_level(80.0)
    gate = ((t >= on_s) & (t < off_s)).astype(float)
    tone = amplitude * gate * (1.0 + depth * np.sin(2.0 * np.pi * 30.0 * t)) * np.sin(2.0 * np.pi * f0 * t)
    noise = syn.scale_to_snr(syn.rolling_noise(dur_s, fs, 60.0, 0), fs, amplitude**2 / 2.0, 25.0,
                             tone_frequency_hz=f0)
    det = Detector(DetectorConfig(sample_rate_hz=fs))
    x = tone + noise
    block = int(fs / 10)
    events = []
    for i in range(0, x.size, block):
        events += det.push(x[i:i + block]).events
    events += det.finish().events
    squeal = [e for e in events if e.kind == 'squeal']
    assert len(squeal) == 1, (fs, [e.to_dict() for e in events])
    e = squeal[0]
    assert e.start_s == pytest.approx(on_s, abs=HOP_S) and e.end_s == pytest.approx(off_s, abs=HOP_S), fs
    assert e.frequency_hz == pytest.approx(f0, rel=0.002)


@pytest.mark.parametrize('fs,judged', [(8000.0, False), (9000.0, True), (11025.0, True), (16000.0, True),
                                       (32768.0, True), (48000.0, True), (96000.0, True)])
def test_flanging_is_judged_only_where_its_band_is_held(fs, judged):
    """Flanging's band is 3-10 kHz; a converter passes up to 0.45 fs. At 8 kHz that is 3.6 kHz, one
    500 Hz floor sub-band above the 3 kHz split, and the rule (its slope needs two) cannot judge:
    the detector says so (``flanging_judged`` False, with the reason) instead of reporting 0 s of
    flanging. From 9 kHz on (4.05 kHz) two sub-bands are held and flanging is judged; the same
    flanging noise of 8 s, judged, is found at 11.025 kHz and not at 8 kHz."""
    det = Detector(DetectorConfig(sample_rate_hz=fs))
    assert det.flanging_judged is judged
    reason = det.flanging_analyzer.not_judged_reason
    assert (reason is None) is judged
    if not judged:
        assert '3-3.6 kHz of its 3-10 kHz band' in reason and 'at least 9 kHz' in reason
    assert Detector(DetectorConfig(sample_rate_hz=fs, flanging=FlangingConfig(enabled=False))).flanging_judged is False
    if fs in (8000.0, 11025.0):
        # the flange's noise in 3-9 kHz, as much of it as the rate holds
        x = syn.rolling_noise(10.0, fs, 70.0, 4) + syn.flanging_noise(10.0, fs, 84.0, 5, band_hz=(3000.0, 0.49 * fs),
                                                                      start_s=1.0, end_s=9.0)
        events = []
        for i in range(0, x.size, int(fs)):
            events += det.push(x[i:i + int(fs)]).events
        events += det.finish().events
        flanging = sum(e.end_s - e.start_s for e in events if e.kind == 'flanging')
        assert (flanging > 4.0) is judged, flanging
