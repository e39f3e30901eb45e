"""Tests of squeal_ros.detection.audio: calibration, DC removal, bad-input reports."""
from __future__ import annotations

import numpy as np
import pytest

from squeal_ros.acoustics import P_REF_PA
from squeal_ros.detection.audio import (
    AudioConditioner,
    AudioConfig,
    BlockReport,
    IssueKind,
    sensitivity_from_calibrator,
)
from squeal_ros.detection.spectrum import SpectrumConfig, StreamingSpectrum
from squeal_ros.validation import ParameterError

FS = 48000.0
P94 = P_REF_PA * 10.0 ** (94.0 / 20.0)  # 1.0024 Pa rms


def sine(f_hz, amplitude, n, fs=FS, phase=0.0):
    return amplitude * np.sin(2.0 * np.pi * f_hz * np.arange(n) / fs + phase)


def test_calibrator_level_is_1_0024_pa():
    assert P94 == pytest.approx(1.0024, abs=1e-4)


@pytest.mark.parametrize('true_sens,f_cal', [(1.0e-4, 1000.0), (5.3e-5, 1003.0)])
def test_sensitivity_from_int16_calibrator_recording(true_sens, f_cal):
    """94 dB tone + hum + DC + noise, quantised to int16: sensitivity recovered within 0.1 %."""
    rng = np.random.default_rng(5)
    n = int(2.0 * FS)
    pressure = (sine(f_cal, np.sqrt(2.0) * P94, n, phase=0.7)
                + sine(50.0, 0.05, n)                     # mains hum, 68 dB
                + rng.normal(0.0, 0.01, n))               # 54 dB broadband noise
    units = np.round(pressure / true_sens + 120.0)        # DC offset of the ADC
    assert np.abs(units).max() < 32767
    units = units.astype(np.int16)
    sens = sensitivity_from_calibrator(units, FS)
    assert sens == pytest.approx(true_sens, rel=1e-3)
    # the calibrated stream reads 94.0 dB in the spectrum
    cond = AudioConditioner(AudioConfig(FS, sensitivity_pa_per_unit=sens, full_scale=32767))
    p, report = cond.push(units)
    assert report.ok and not report.clipped
    spec = StreamingSpectrum(SpectrumConfig(FS))
    fr = spec.push(p)[-1]
    k = int(np.argmin(np.abs(spec.band_centres_hz - 1000.0)))
    assert fr.band_levels_db[k] == pytest.approx(94.0, abs=0.1)


def test_calibrator_without_tone_is_refused():
    noise = np.random.default_rng(1).normal(0.0, 1000.0, int(FS))
    with pytest.raises(ParameterError) as err:
        sensitivity_from_calibrator(noise, FS)
    assert err.value.field == 'samples'
    with pytest.raises(ParameterError):
        sensitivity_from_calibrator(np.zeros(100), FS)  # shorter than 0.1 s
    with pytest.raises(ParameterError):
        sensitivity_from_calibrator(np.zeros((4800, 2)), FS)


def test_float_pa_passes_with_only_the_high_pass():
    """Sensitivity 1: a 1 kHz tone keeps its level; the 2 Hz first-order high-pass costs 1e-5 dB."""
    x = sine(1000.0, np.sqrt(2.0) * P94, int(FS))
    p, report = AudioConditioner(AudioConfig(FS)).push(x)
    assert report.ok and report.issues == ()
    gain = 1.0 / np.sqrt(1.0 + (2.0 / 1000.0) ** 2)  # |H| of s / (s + wc)
    rms = np.sqrt(np.mean(p[4800:] ** 2))
    assert rms == pytest.approx(P94 * gain, rel=1e-4)


def test_int_samples_scaled_by_sensitivity():
    units = np.array([0, 1000, -2000, 3000] * 100, dtype=np.int16)
    cfg = AudioConfig(FS, sensitivity_pa_per_unit=2e-4, highpass_hz=0.0)
    p, report = AudioConditioner(cfg).push(units)
    assert p.dtype == np.float64
    np.testing.assert_array_equal(p, units.astype(float) * 2e-4)
    assert report.ok


def test_dc_offset_reported_and_removed_without_transient():
    """A 5 Pa offset is reported; output is the tone (first-order phase error 2e-3 rad)."""
    n = int(FS)
    tone = sine(1000.0, 0.2, n)
    p, report = AudioConditioner(AudioConfig(FS)).push(tone + 5.0)
    assert [i.kind for i in report.issues] == [IssueKind.DC_OFFSET]
    assert '5' in report.issues[0].message
    assert report.ok  # DC offset alone does not invalidate the block
    assert np.abs(p - tone).max() < 0.01 * 0.2
    assert abs(p[n // 2:].mean()) < 1e-4


def test_dc_offset_appearing_later_decays_with_the_filter_time_constant():
    """A step of DC decays as exp(-t / tau), tau = 1 / (2 pi 2 Hz) = 80 ms."""
    cond = AudioConditioner(AudioConfig(FS))
    cond.push(np.zeros(1000))
    p, report = cond.push(np.full(int(FS), 3.0))
    assert report.has(IssueKind.DC_OFFSET)
    tau = 1.0 / (2.0 * np.pi * 2.0)
    t = np.arange(p.size) / FS
    np.testing.assert_allclose(p[::4800], 3.0 * np.exp(-t[::4800] / tau), rtol=2e-3, atol=1e-6)


def test_block_size_independence_of_conditioning():
    rng = np.random.default_rng(2)
    x = rng.normal(0.0, 300.0, 200000).astype(np.int16) + 700
    cfg = AudioConfig(FS, sensitivity_pa_per_unit=1e-3)
    whole, _ = AudioConditioner(cfg).push(x)
    cond = AudioConditioner(cfg)
    parts, pos = [], 0
    while pos < x.size:
        size = int(rng.choice([1, 3, 256, 4800, 17001, 96000]))
        p, report = cond.push(x[pos:pos + size])
        assert report.start_sample == pos
        parts.append(p)
        pos += size
    np.testing.assert_array_equal(np.concatenate(parts), whole)


def _bad_blocks():
    nan_block = np.ones(480)
    nan_block[[3, 70]] = np.nan
    inf_block = np.ones(480)
    inf_block[5] = np.inf
    clip = np.zeros(480, dtype=np.int16)
    clip[[1, 2, 3]] = 32767
    clip[4] = -32768
    beyond = np.ones(480)
    beyond[[7, 8, 9]] = 1.1e6    # Pa: over ten atmospheres, no sound in air
    return [
        (dict(samples=nan_block), IssueKind.NON_FINITE, 2),
        (dict(samples=beyond), IssueKind.OUT_OF_RANGE, 3),
        (dict(samples=inf_block), IssueKind.NON_FINITE, 1),
        (dict(samples=clip), IssueKind.CLIPPING, 4),
        (dict(samples=np.zeros((480, 2))), IssueKind.WRONG_SHAPE, 0),
        (dict(samples=np.float64(1.0)), IssueKind.WRONG_SHAPE, 0),
        (dict(samples=np.array(['a', 'b'])), IssueKind.WRONG_SHAPE, 0),
        (dict(samples=np.ones(4, dtype=complex)), IssueKind.WRONG_SHAPE, 0),
        (dict(samples=[[1.0, 2.0], [3.0]]), IssueKind.WRONG_SHAPE, 0),
        (dict(samples=np.zeros(0)), IssueKind.EMPTY, 0),
        (dict(samples=np.ones(480), sample_rate_hz=44100.0), IssueKind.SAMPLE_RATE, 0),
        (dict(samples=np.ones(480), sample_rate_hz=float('nan')), IssueKind.SAMPLE_RATE, 0),
    ]


@pytest.mark.parametrize('bad,kind,count', _bad_blocks())
def test_each_bad_block_reported_and_next_good_block_normal(bad, kind, count):
    """Each fault gives its issue, never raises; the next good block equals the clean stream."""
    rng = np.random.default_rng(9)
    good = [rng.normal(0.0, 0.5, 4800) for _ in range(3)]
    cfg = AudioConfig(FS)
    cond = AudioConditioner(cfg)
    out0, rep0 = cond.push(good[0])
    p_bad, rep_bad = cond.push(**bad)
    kinds = [i.kind for i in rep_bad.issues]
    assert kind in kinds
    issue = next(i for i in rep_bad.issues if i.kind is kind)
    assert issue.count == count
    assert issue.message
    assert not rep_bad.ok
    if kind is IssueKind.CLIPPING:
        assert rep_bad.clipped and p_bad.size == 480  # passed on, flagged
    else:
        assert p_bad.size == 0  # refused
    out1, rep1 = cond.push(good[1])
    assert rep1.ok and rep1.issues == ()
    # refused blocks leave the filter state alone: the good blocks continue the clean stream
    ref = AudioConditioner(cfg)
    ref.push(good[0])
    if kind is IssueKind.CLIPPING:
        ref.push(bad['samples'])
    np.testing.assert_allclose(out1, ref.push(good[1])[0], rtol=0, atol=1e-12)
    assert rep_bad.refused is (kind is not IssueKind.CLIPPING)
    expected_start = 4800 + (rep_bad.n_samples if kind in (IssueKind.NON_FINITE, IssueKind.OUT_OF_RANGE,
                                                           IssueKind.CLIPPING) else 0)
    assert rep1.start_sample == expected_start


def test_dropout_reports_gap_and_resets_state():
    rng = np.random.default_rng(4)
    a, b = rng.normal(0, 1, 4800), rng.normal(0, 1, 4800) + 0.5
    cfg = AudioConfig(FS)
    cond = AudioConditioner(cfg)
    cond.push(a, first_sample=0)
    p, report = cond.push(b, first_sample=4800 + 960)
    assert [i.kind for i in report.issues] == [IssueKind.DROPOUT]
    assert report.issues[0].count == 960 and '960' in report.issues[0].message
    assert report.ok and report.restarted and report.start_sample == 5760
    np.testing.assert_array_equal(p, AudioConditioner(cfg).push(b)[0])  # fresh state
    p2, r2 = cond.push(a, first_sample=5760 + 4800)
    assert r2.issues == () and cond.next_sample == 5760 + 9600
    # an overlap (sample numbers going back) is a negative gap
    _, r3 = cond.push(a, first_sample=100)
    assert r3.issues[0].kind is IssueKind.DROPOUT and r3.issues[0].count == 100 - 15360
    _, r4 = cond.push(a, first_sample=-5)
    assert r4.issues[0].kind is IssueKind.DROPOUT and r4.start_sample == 4900


def test_float_clipping_with_full_scale_and_int_default():
    cfg = AudioConfig(FS, full_scale=1.0)
    x = np.zeros(1000)
    x[10:15] = 0.9995
    _, report = AudioConditioner(cfg).push(x)
    assert report.clipped and report.issues[0].count == 5
    _, report = AudioConditioner(AudioConfig(FS)).push(x)  # float without full scale: unchecked
    assert not report.clipped
    ints = np.zeros(1000, dtype=np.int32)
    ints[0] = np.iinfo(np.int32).max
    _, report = AudioConditioner(AudioConfig(FS)).push(ints)
    assert report.clipped and report.issues[0].count == 1


def test_conditioner_to_spectrum_after_refused_block():
    """start_sample of the report realigns the spectrum after a refused block."""
    cond = AudioConditioner(AudioConfig(FS))
    spec = StreamingSpectrum(SpectrumConfig(FS))
    x = sine(1000.0, 0.1, 48000)
    p, r = cond.push(x[:24000])
    spec.push(p, start_sample=r.start_sample)
    bad = x[24000:28800].copy()
    bad[0] = np.nan
    p, r = cond.push(bad)
    assert p.size == 0 and r.has(IssueKind.NON_FINITE)
    p, r = cond.push(x[28800:])
    frames = spec.push(p, start_sample=r.start_sample)
    assert r.start_sample == 28800
    # no frame spans the refused samples: frames restart at 28800
    assert frames and frames[0].time_s == pytest.approx((28800 + spec.nfft / 2) / FS)


def test_samples_beyond_any_sound_pressure_are_refused_by_name():
    """A sample over 1e6 Pa (214 dB re 20 uPa; air cannot carry a sound of 194 dB) is a wrong
    sensitivity or a file that holds no pressure: the block is refused with the peak, the
    sensitivity and the allowed bound, where 1e6 Pa itself passes. int16 full scale with 40 Pa per
    unit (a sensitivity given in mV/Pa by mistake) reaches 1.3e6 Pa; 30 Pa per unit, 9.8e5 Pa."""
    ints = np.zeros(480, dtype=np.int16)
    ints[10] = 32767
    for sens, refused in ((40.0, True), (30.0, False)):
        p, r = AudioConditioner(AudioConfig(FS, sensitivity_pa_per_unit=sens, highpass_hz=0.0)).push(ints)
        assert r.refused is refused and r.has(IssueKind.OUT_OF_RANGE) is refused
        assert p.size == (0 if refused else 480)
    _, r = AudioConditioner(AudioConfig(FS, sensitivity_pa_per_unit=40.0)).push(ints)
    msg = next(i.message for i in r.issues if i.kind is IssueKind.OUT_OF_RANGE)   # after the clipping
    assert '1 of 480 samples beyond 1e+06 Pa' in msg and 'peak 1.31e+06 Pa with 40 Pa per unit' in msg
    assert 'allowed |p| <= 1e+06 Pa' in msg and 'sensitivity' in msg
    p, r = AudioConditioner(AudioConfig(FS, highpass_hz=0.0)).push(np.array([1.0e6, -1.0e6, 0.0]))
    assert r.ok and p.size == 3
    # a float sample of 1e30 Pa (its square overflows single precision) is refused, not analysed
    _, r = AudioConditioner(AudioConfig(FS)).push(np.full(480, 1e30))
    assert r.has(IssueKind.OUT_OF_RANGE) and r.refused


def test_report_properties():
    r = BlockReport(0, 10)
    assert r.ok and not r.clipped and not r.restarted


@pytest.mark.parametrize('kwargs,field', [
    (dict(sample_rate_hz=100000.0), 'audio.sample_rate_hz'),
    (dict(sample_rate_hz=FS, sensitivity_pa_per_unit=0.0), 'audio.sensitivity_pa_per_unit'),
    (dict(sample_rate_hz=FS, full_scale=-1.0), 'audio.full_scale'),
    (dict(sample_rate_hz=FS, clip_fraction=1.5), 'audio.clip_fraction'),
    (dict(sample_rate_hz=FS, dc_threshold_pa=0.0), 'audio.dc_threshold_pa'),
    (dict(sample_rate_hz=FS, highpass_hz=50.0), 'audio.highpass_hz'),
])
def test_config_errors(kwargs, field):
    with pytest.raises(ParameterError) as err:
        AudioConfig(**kwargs)
    assert err.value.field == field


def test_first_block_sets_the_stream_origin():
    """A source counting from 5000 gives no dropout on its first block; later jumps do."""
    cond = AudioConditioner(AudioConfig(FS))
    x = np.zeros(480)
    _, r0 = cond.push(x, first_sample=5000)
    assert r0.issues == () and r0.start_sample == 5000
    _, r1 = cond.push(x, first_sample=5480)
    assert r1.issues == () and r1.start_sample == 5480
    _, r2 = cond.push(x, first_sample=7000)
    assert r2.restarted and r2.issues[0].count == 7000 - 5960
    cond.reset()
    _, r3 = cond.push(x, first_sample=123)
    assert r3.issues == () and r3.start_sample == 123
