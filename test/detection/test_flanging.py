"""Flanging features and segmentation."""
import numpy as np
import pytest

from squeal_ros.detection import synthetic as syn
from squeal_ros.detection.flanging import FlangingConfig, FlangingSegmenter, flanging_features
from squeal_ros.detection.spectrum import SpectrumConfig, StreamingSpectrum
from squeal_ros.detection.tonal import TonalAnalyzer, TonalConfig
from squeal_ros.validation import ParameterError

FS = 48000.0


def analyse(x):
    sp = StreamingSpectrum(SpectrumConfig(FS))
    frames = sp.push(x)
    p = np.vstack([f.power_pa2 for f in frames])
    b = np.vstack([f.band_levels_db for f in frames])
    c = TonalAnalyzer(TonalConfig(), sp.frequencies_hz, sp.band_centres_hz).analyse(p, b)
    return sp, p, c


def test_band_ratio_matches_the_signal_band_powers():
    x = syn.rolling_noise(6.0, FS, 80.0, 1) + syn.flanging_noise(6.0, FS, 84.0, 2)
    sp, p, c = analyse(x)
    feat = flanging_features(p, sp.frequencies_hz, FlangingConfig())
    expected = 10 * np.log10(syn.band_power_pa2(x, FS, 3000.0, 10000.0) / syn.band_power_pa2(x, FS, 400.0, 3000.0))
    # frame ratios scatter with the 3 Hz modulation; their power mean is the signal's: the median
    # floor over ln 2 is the mean bin power of noise (exponentially distributed Hann bins)
    mean_ratio = 10 * np.log10(np.mean(10 ** (feat.high_level_db / 10)) /
                               np.mean(10 ** ((feat.high_level_db - feat.ratio_db) / 10)))
    assert mean_ratio == pytest.approx(expected, abs=0.5)
    assert np.mean(feat.start) > 0.9 and feat.hold.all()
    # noise: nothing above the floor but the scatter of a median of 21 bins (the median share is 0)
    assert np.median(feat.tonal_fraction) < 0.02 and np.all(feat.tonal_fraction < 0.2)
    # a flat band 3-9 kHz, lower only where 9-10 kHz is empty: far flatter than rolling noise (-12)
    assert np.all((feat.slope_db_per_octave > -5.0) & (feat.slope_db_per_octave < 1.0))
    assert np.all((feat.centroid_hz > 5000.0) & (feat.centroid_hz < 7000.0))  # 3-9 kHz flat band: 6 kHz


def test_rolling_noise_is_not_flanging_and_tones_are_removed():
    x = syn.rolling_noise(6.0, FS, 85.0, 4)
    sp, p, c = analyse(x)
    feat = flanging_features(p, sp.frequencies_hz, FlangingConfig())
    assert not feat.start.any() and not feat.hold.any() and np.all(feat.ratio_db < -8.0)
    # above its 1.5 kHz corner the rolling-noise spectrum falls as f^-4: -12 dB per octave
    assert np.median(feat.slope_db_per_octave) == pytest.approx(-12.0, abs=1.5)
    # a loud tone at 5 kHz (squeal) holds 98 % of the 3-10 kHz power: its total band power would
    # make a high/low ratio of about +4 dB (old rule: >= 0 dB), but the floor ignores the tone and its skirts
    y = x + syn.tone(6.0, FS, 5000.0, 85.0)
    sp, p2, c2 = analyse(y)
    assert len(c2) == p2.shape[0]
    f = sp.frequencies_hz
    total = 10 * np.log10(p2[:, (f >= 3000) & (f <= 10000)].sum(1) / p2[:, (f >= 400) & (f < 3000)].sum(1))
    assert np.all(total > 3.0)
    clean = flanging_features(p2, f, FlangingConfig())
    assert not clean.start.any() and not clean.hold.any()
    assert np.all(clean.tonal_fraction > 0.9)
    np.testing.assert_allclose(clean.ratio_db, feat.ratio_db, atol=0.5)


def test_segmenter_bridges_gaps_and_drops_short_runs():
    seg = FlangingSegmenter(FlangingConfig(min_duration_s=0.2, max_gap_s=0.15), 0.05)
    flags = [0] * 4 + [1] * 6 + [0] * 2 + [1] * 4 + [0] * 10 + [1] * 2 + [0] * 10
    events = []
    for i, f in enumerate(flags):
        events += seg.update(i * 0.05, bool(f), 5.0 + i * 0.01, 70.0, 6000.0)[0]
    events += seg.finish()
    assert len(events) == 1  # 6 + gap of 2 + 4 frames; the 2-frame run is too short
    e = events[0]
    assert e.kind == 'flanging' and e.start_s == pytest.approx(4 * 0.05 - 0.025)
    assert e.end_s == pytest.approx(15 * 0.05 + 0.025) and e.n_frames == 10
    assert e.frequency_hz == pytest.approx(6000.0) and e.prominence_db == pytest.approx(5.15)


def test_config_errors():
    with pytest.raises(ParameterError, match='split_hz'):
        FlangingConfig(low_hz=4000.0, split_hz=3000.0)


def test_hold_frames_continue_a_run_but_never_start_one():
    seg = FlangingSegmenter(FlangingConfig(min_duration_s=0.2, max_gap_s=0.3), 0.05)
    # (start, hold) per frame: hold-only frames, then a start, hold-only frames, a gap of 0.25 s
    # (4 frames: bridged, time between flagged frames 0.25 s <= 0.3 s), hold-only frames, nothing,
    # and a last run of hold-only frames without any start frame
    frames = ([(0, 1)] * 6 + [(1, 1)] + [(0, 1)] * 5 + [(0, 0)] * 4 + [(0, 1)] * 3 + [(0, 0)] * 40
              + [(0, 1)] * 10 + [(0, 0)] * 10)
    events, flags = [], []
    for i, (start, hold) in enumerate(frames):
        new, flag = seg.update(i * 0.05, bool(start), 0.0, 70.0, 6000.0, bool(hold))
        events += new
        flags.append(flag)
    events += seg.finish()
    assert flags[:6] == [False] * 6                      # the frame flag is causal: not yet flanging
    assert all(flags[6:12]) and not any(flags[12:16]) and all(flags[16:19]) and not any(flags[19:])
    # one event: the hold frames before the start frame belong to its run (the hysteresis works
    # backwards as forwards); the hold-only run 2 s later is none
    assert len(events) == 1
    assert events[0].start_s == pytest.approx(-0.025)
    assert events[0].end_s == pytest.approx(18 * 0.05 + 0.025) and events[0].n_frames == 15


@pytest.mark.parametrize('resume_s', [0.0, 1.0])
def test_segmenter_gives_the_same_events_backwards_in_time(resume_s):
    # A frame sequence and the same played backwards: the events are each other's mirror image.
    # Hold-only frames before a start frame, a bridged gap, a hold-only run 0.5 s before an event
    # (resumed backwards when resume_s = 1 s), a hold-only run 0.5 s after one (resumed forwards),
    # a lone hold-only run far from any event (never an event).
    frames = ([(0, 0)] * 5 + [(0, 1)] * 6 + [(0, 0)] * 10 + [(0, 1)] * 8 + [(1, 1)] + [(0, 1)] * 3 + [(0, 0)] * 3
              + [(0, 1)] * 4 + [(0, 0)] * 10 + [(0, 1)] * 5 + [(0, 0)] * 50 + [(0, 1)] * 8 + [(0, 0)] * 5)
    hop = 0.05

    def run(seq):
        seg = FlangingSegmenter(FlangingConfig(min_duration_s=0.2, max_gap_s=0.15, resume_s=resume_s), hop)
        events = []
        for i, (start, hold) in enumerate(seq):
            events += seg.update(i * hop, bool(start), 0.0, 70.0, 6000.0, bool(hold))[0]
        return sorted((round(e.start_s, 6), round(e.end_s, 6)) for e in events + seg.finish())

    forward = run(frames)
    t_end = (len(frames) - 1) * hop
    backward = sorted((round(t_end - b, 6), round(t_end - a, 6)) for a, b in run(frames[::-1]))
    assert forward == backward
    # the event: 8 hold frames, the start, 3 hold frames; then a 3-frame gap (0.2 s between
    # detections: more than max_gap_s, a new run) of 4 hold frames, resumed, and the 5 hold frames
    # 0.55 s after those, resumed in turn; the 6 hold frames 0.55 s before the event are resumed
    # only backwards, and only there does the old one-way hysteresis fail.
    core = (round(21 * hop - 0.5 * hop, 6), round(32 * hop + 0.5 * hop, 6))
    assert core in forward
    assert len(forward) == (4 if resume_s > 0 else 1)


def test_flanging_that_rises_slowly_is_found_as_long_as_its_mirror_image():
    # Rolling noise and flanging noise whose level rises by 20 dB over 2 s, holds 1 s and stops:
    # its rise passes the hold bounds well before the start bounds. Played backwards (a fade over
    # 2 s after an abrupt onset) the noise is the same; the flanging events cover the same time.
    from squeal_ros.detection.detector import Detector
    dur = 6.0
    t = np.arange(int(dur * FS)) / FS
    env_db = np.clip((t - 1.0) / 2.0, 0.0, 1.0) * 20.0 - 20.0
    env = 10.0 ** (env_db / 20.0) * ((t >= 1.0) & (t < 4.0))
    x = syn.rolling_noise(dur, FS, 78.0, 11) + env * syn.flanging_noise(dur, FS, 80.0, 12, modulation_depth=0.3)

    def flanging_time(sig):
        det = Detector()
        events = list(det.push(sig).events) + list(det.finish().events)
        spans = [(e.start_s, e.end_s) for e in events if e.kind == 'flanging']
        return spans, sum(b - a for a, b in spans)

    fwd, t_fwd = flanging_time(x)
    bwd, t_bwd = flanging_time(x[::-1].copy())
    assert t_fwd > 1.5 and t_bwd > 1.5
    assert abs(t_fwd - t_bwd) <= 0.25, (fwd, bwd)


def test_trailing_mean_of_the_floors_does_not_depend_on_the_batches():
    from squeal_ros.detection.flanging import FlangingAnalyzer
    x = syn.rolling_noise(4.0, FS, 80.0, 7) + syn.flanging_noise(4.0, FS, 84.0, 8, start_s=1.0, end_s=3.0)
    sp, p, _ = analyse(x)
    whole = FlangingAnalyzer(FlangingConfig(), sp.frequencies_hz, 0.05).push(p)
    a = FlangingAnalyzer(FlangingConfig(), sp.frequencies_hz, 0.05)
    parts = [a.push(p[i:i + 7]) for i in range(0, p.shape[0], 7)]
    np.testing.assert_array_equal(np.concatenate([q.ratio_db for q in parts]), whole.ratio_db)
    np.testing.assert_array_equal(np.concatenate([q.start for q in parts]), whole.start)
    # three frames averaged: the floor's frame-to-frame scatter in the steady flanging drops by
    # about sqrt(3) against frame-by-frame features
    single = flanging_features(p, sp.frequencies_hz, FlangingConfig())
    t = np.arange(p.shape[0]) * 0.05
    steady = (t > 1.5) & (t < 2.5)
    assert np.std(np.diff(whole.ratio_db[steady])) < 0.8 * np.std(np.diff(single.ratio_db[steady]))


def test_hold_frames_resume_flanging_for_a_while_after_an_event():
    cfg = FlangingConfig(min_duration_s=0.2, max_gap_s=0.3, resume_s=1.0)
    seg = FlangingSegmenter(cfg, 0.05)
    # a flanging run of 0.5 s, then 0.5 s of nothing, 0.3 s of hold-only frames (resumed: a new
    # event), 1.5 s of nothing, 0.3 s of hold-only frames (too late: nothing)
    frames = ([(1, 1)] * 10 + [(0, 0)] * 10 + [(0, 1)] * 6 + [(0, 0)] * 30 + [(0, 1)] * 6 + [(0, 0)] * 10)
    events = []
    for i, (start, hold) in enumerate(frames):
        events += seg.update(i * 0.05, bool(start), 0.0, 70.0, 6000.0, bool(hold))[0]
    events += seg.finish()
    assert [(round(e.start_s, 3), round(e.end_s, 3)) for e in events] == [(-0.025, 0.475), (0.975, 1.275)]
    # without the resumption only the first run is an event
    seg = FlangingSegmenter(FlangingConfig(min_duration_s=0.2, max_gap_s=0.3, resume_s=0.0), 0.05)
    events = []
    for i, (start, hold) in enumerate(frames):
        events += seg.update(i * 0.05, bool(start), 0.0, 70.0, 6000.0, bool(hold))[0]
    assert len(events + seg.finish()) == 1


@pytest.mark.parametrize('fs', [48000.0, 16000.0, 8000.0])
def test_both_floors_from_one_partition_equal_the_floor_of_each_band(fs):
    # FlangingAnalyzer takes the low and high floors from one gather and one partition: the same
    # numbers as _floor band by band, also where the sample rate cuts or removes the high band.
    from squeal_ros.detection.flanging import FlangingAnalyzer, _floor

    sp = StreamingSpectrum(SpectrumConfig(sample_rate_hz=fs, f_max_hz=min(10000.0, fs / 2)))
    x = syn.rolling_noise(1.5, fs, 80.0, 4) + syn.flanging_noise(1.5, fs, 82.0, 5, band_hz=(1000.0, min(9000.0, 0.45 * fs)))
    p = np.array([fr.power_pa2 for fr in sp.push(x)])
    cfg = FlangingConfig()
    an = FlangingAnalyzer(cfg, sp.frequencies_hz, 0.05)
    f = sp.frequencies_hz
    for batch in (p, p[:0]):
        low, high, centres, total = an._floors(batch)
        width = an._width
        low_ref, _, _ = _floor(batch, f, cfg.low_hz, cfg.split_hz, width)
        high_ref, centres_ref, total_ref = _floor(batch, f, cfg.split_hz, cfg.high_hz * (1 + 1e-12), width)
        assert np.array_equal(low, low_ref) and np.array_equal(high, high_ref)
        assert np.array_equal(centres, centres_ref) and np.array_equal(total, total_ref)
    assert low_ref.shape[1] >= 1


def _ratio_and_slope(x, fs, sample_rate_hz):
    sp = StreamingSpectrum(SpectrumConfig(fs))
    p = np.vstack([fr.power_pa2 for fr in sp.push(x)])
    feat = flanging_features(p, sp.frequencies_hz, FlangingConfig(), 0.05, sample_rate_hz)
    return float(np.median(feat.ratio_db)), float(np.median(feat.slope_db_per_octave))


@pytest.mark.parametrize('fs, up, down', [(16000.0, 1, 3), (22050.0, 147, 320)])
def test_band_features_do_not_depend_on_a_sample_rate_that_cuts_the_high_band(fs, up, down):
    # Flanging noise (flat, 2-12 kHz) over rolling noise, and rolling noise alone, recorded at 48 kHz
    # and at a rate whose Nyquist frequency lies below the high band's 10 kHz (resample_poly: the
    # anti-aliasing filter of a recorder at that rate). The sound is the same: its ratio and slope
    # must be too. Measured on the bins up to Nyquist, the ratio of the flat noise fell by the band
    # the rate hides (1.6 dB at 16 kHz, 4.8 dB at 11.025 kHz) and the slope by the anti-aliasing
    # roll-off of the top sub-bands.
    from scipy.signal import resample_poly
    for x in (syn.rolling_noise(4.0, FS, 80.0, 5) + syn.flanging_noise(4.0, FS, 80.0, 6, band_hz=(2000.0, 12000.0)),
              syn.rolling_noise(4.0, FS, 80.0, 5)):
        ratio_48, slope_48 = _ratio_and_slope(x, FS, FS)
        ratio, slope = _ratio_and_slope(resample_poly(x, up, down), fs, fs)
        assert ratio == pytest.approx(ratio_48, abs=1.0)
        assert slope == pytest.approx(slope_48, abs=1.0)


def test_detector_passes_its_sample_rate_to_the_flanging_rule():
    from scipy.signal import resample_poly

    from squeal_ros.detection.detector import Detector, DetectorConfig
    x = syn.rolling_noise(3.0, FS, 80.0, 5) + syn.flanging_noise(3.0, FS, 80.0, 6, band_hz=(2000.0, 12000.0))

    def median_ratio(sig, fs):
        det = Detector(DetectorConfig(sample_rate_hz=fs))
        return float(np.median([fr.flanging_ratio_db for fr in det.push(sig).frames]))

    assert median_ratio(resample_poly(x, 1, 3), 16000.0) == pytest.approx(median_ratio(x, FS), abs=1.0)


def test_a_band_seen_less_than_half_is_not_continued():
    # At 11.025 kHz the high band is seen from 3 to 4.96 kHz (0.45 fs), 2 of its 7 kHz: a power law
    # continued over more than the width seen is a guess (a squeal's skirts at 3-5 kHz continued to
    # 10 kHz read as flanging), so the ratio is that of the part seen, as the signal's own band powers
    # give it.
    from scipy.signal import resample_poly

    from squeal_ros.detection.flanging import FlangingAnalyzer
    x = syn.rolling_noise(4.0, FS, 80.0, 5) + syn.flanging_noise(4.0, FS, 80.0, 6, band_hz=(2000.0, 12000.0))
    y = resample_poly(x, 147, 640)
    fs = 11025.0
    sp = StreamingSpectrum(SpectrumConfig(fs))
    fa = FlangingAnalyzer(FlangingConfig(), sp.frequencies_hz, 0.05, fs)
    feat = fa.push(np.vstack([fr.power_pa2 for fr in sp.push(y)]))
    assert fa._hidden is None
    expected = 10 * np.log10(syn.band_power_pa2(x, FS, 3000.0, 0.45 * fs) / syn.band_power_pa2(x, FS, 400.0, 3000.0))
    assert float(np.median(feat.ratio_db)) == pytest.approx(expected, abs=1.0)


def _detector_events(x, fs=FS):
    from squeal_ros.detection.detector import Detector, DetectorConfig
    det = Detector(DetectorConfig(sample_rate_hz=fs))
    events, frames = [], []
    block = int(fs / 10)
    for i in range(0, x.size, block):
        u = det.push(x[i:i + block])
        events += u.events
        frames += u.frames
    events += det.finish().events
    return events, frames


@pytest.mark.parametrize('seed', [0, 1])
def test_steady_hiss_of_the_shape_of_flanging_does_not_start_flanging(seed):
    # The same 3-9 kHz noise over rolling noise, once steady, once fluctuating as the flange's rubbing
    # does (3 Hz, depth 0.6: +-4.6 dB): the spectral shape passes the start bounds in both; only the
    # fluctuation of its level tells the intermittent flanging from a steady hiss (equipment, a fan).
    rolling = syn.rolling_noise(8.0, FS, 80.0, 10 + seed)
    steady = rolling + syn.flanging_noise(8.0, FS, 84.0, 20 + seed, modulation_depth=0.0)
    rubbing = rolling + syn.flanging_noise(8.0, FS, 84.0, 20 + seed, modulation_depth=0.6)
    for x, expect in ((steady, False), (rubbing, True)):
        sp, p, _ = analyse(x)
        shape = flanging_features(p, sp.frequencies_hz, FlangingConfig())   # no hop: shape only
        assert np.mean(shape.start) > 0.9
        events, _ = _detector_events(x)
        flanging = [e for e in events if e.kind == 'flanging']
        assert bool(flanging) is expect, [e.to_dict() for e in events]
        if expect:
            assert sum(e.end_s - e.start_s for e in flanging) >= 6.5


def test_fluctuation_limit_is_three_times_the_scatter_of_one_frames_floor():
    # One frame's floor level of a steady white noise scatters as the median of w exponential bin
    # powers per sub-band predicts, 10 lg(e) / (ln 2 sqrt(w n_sub)) dB (0.37 dB at 48 kHz: 14
    # sub-bands of 21 bins); the limit is three times that, and a steady noise's 1-s standard
    # deviation (trailing mean of three frames) stays under it.
    from squeal_ros.detection.flanging import FlangingAnalyzer
    x = np.random.default_rng(7).normal(0.0, 0.1, int(60 * FS))
    sp = StreamingSpectrum(SpectrumConfig(FS))
    p = sp.push_batch(x).power_pa2
    single = FlangingAnalyzer(FlangingConfig(smooth_s=0.0), sp.frequencies_hz, sp.hop / FS, FS)
    f1 = single.push(p)
    width = single._width
    n_sub = 14
    predicted = 10.0 * np.log10(np.e) / (np.log(2.0) * np.sqrt(width * n_sub))
    assert width == 21 and predicted == pytest.approx(0.37, abs=0.01)
    # high_level_db adds no hidden part at 48 kHz: the level of the floor seen
    assert np.std(f1.high_level_db) == pytest.approx(predicted, rel=0.15)
    # n_eff of one frame's scattered sub-band floors is a little under n_sub: the limit a little over
    assert np.all(f1.fluctuation_limit_db >= 3.0 * predicted * (1.0 - 1e-9))
    assert np.median(f1.fluctuation_limit_db) == pytest.approx(3.0 * predicted, rel=0.06)
    smooth = FlangingAnalyzer(FlangingConfig(), sp.frequencies_hz, sp.hop / FS, FS).push(p)
    seen = np.isfinite(smooth.fluctuation_db)
    assert seen.sum() == p.shape[0] - smooth_frames_before(sp) and np.all(~seen[:19])
    assert np.all(smooth.fluctuation_db[seen] < smooth.fluctuation_limit_db[seen])
    assert not smooth.start[seen].any() and smooth.hold.all()


def smooth_frames_before(sp):
    """Frames before the first 1-s window is complete (20 frames of 50 ms: the first 19)."""
    return int(round(1.0 / (sp.hop / FS))) - 1


def test_fluctuation_does_not_depend_on_the_batches():
    from squeal_ros.detection.flanging import FlangingAnalyzer
    x = syn.rolling_noise(4.0, FS, 80.0, 3) + syn.flanging_noise(4.0, FS, 84.0, 4)
    sp = StreamingSpectrum(SpectrumConfig(FS))
    p = sp.push_batch(x).power_pa2
    whole = FlangingAnalyzer(FlangingConfig(), sp.frequencies_hz, sp.hop / FS, FS).push(p)
    a = FlangingAnalyzer(FlangingConfig(), sp.frequencies_hz, sp.hop / FS, FS)
    parts = [a.push(p[i:i + k]) for i, k in ((0, 3), (3, 1), (4, 25), (29, p.shape[0] - 29))]
    got = np.concatenate([q.fluctuation_db for q in parts])
    np.testing.assert_array_equal(got, whole.fluctuation_db)
    np.testing.assert_array_equal(np.concatenate([q.start for q in parts]), whole.start)


def _response(x, gain_db, fs=FS):
    """x heard through a zero-phase response of magnitude gain_db(f), dB."""
    f = np.fft.rfftfreq(x.size, 1.0 / fs)
    return np.fft.irfft(np.fft.rfft(x) * 10.0 ** (gain_db(f) / 20.0), x.size)


def _flanging_share(x, start_s, end_s, **config):
    from squeal_ros.detection.detector import Detector, DetectorConfig
    det = Detector(DetectorConfig(flanging=FlangingConfig(**config)))
    events = []
    for i in range(0, x.size, 24000):
        events += det.push(x[i:i + 24000]).events
    events += det.finish().events
    fl = [e for e in events if e.kind == 'flanging']
    t = np.arange(0.0, x.size / FS, 0.01)
    covered = np.zeros(t.size, bool)
    for e in fl:
        covered |= (t >= e.start_s) & (t < e.end_s)
    inside = (t >= start_s) & (t < end_s)
    return float(covered[inside].mean()), float(covered[~inside].sum() * 0.01), fl


@pytest.mark.parametrize('seed', [0, 1])
def test_flanging_through_a_dull_microphone_is_found_against_the_sites_rolling_noise(seed):
    # 10 s of rolling noise, then 6 s of flanging 10 dB under it, all through a microphone whose
    # response falls by 3 dB per octave: the high/low ratio of the flanging (about -14 dB) is below
    # the absolute start bound (-6 dB), its rise over the rolling noise heard through the same
    # microphone (about -25 dB) is not.
    x = syn.rolling_noise(20.0, FS, 80.0, seed) + syn.flanging_noise(20.0, FS, 70.0, seed + 10,
                                                                      start_s=10.0, end_s=16.0)
    y = _response(x, lambda f: -3.0 * np.log2(np.maximum(f, 20.0) / 1000.0))
    found, outside_s, _ = _flanging_share(y, 10.0, 16.0)
    assert found >= 0.95 and outside_s <= 0.6
    assert _flanging_share(y, 10.0, 16.0, baseline_s=0.0)[0] == 0.0   # the absolute bounds alone
    # flat: found by either
    assert _flanging_share(x, 10.0, 16.0, baseline_s=0.0)[0] >= 0.95


def test_rise_over_the_baseline_of_steady_rolling_noise_is_near_zero_and_starts_nothing():
    from squeal_ros.detection.flanging import FlangingAnalyzer
    x = _response(syn.rolling_noise(12.0, FS, 80.0, 3), lambda f: -3.0 * np.log2(np.maximum(f, 20.0) / 1000.0))
    sp, p, _ = analyse(x)
    feat = FlangingAnalyzer(FlangingConfig(), sp.frequencies_hz, 0.05, FS).push(p)
    t = np.arange(p.shape[0]) * 0.05
    # no baseline before the first second is complete
    assert np.isnan(feat.rise_db[t < 0.95]).all() and np.isfinite(feat.rise_db[t > 1.05]).all()
    # the baseline is the lowest of the seconds' medians: steady noise reads a little above it
    # (0.4-1.1 dB median over 30 s, 99 % under 2.8 dB, measured on four seeds), far from the 9 dB start
    rise = feat.rise_db[t > 1.05]
    assert 0.0 < np.median(rise) < 1.5 and np.percentile(rise, 99) < 3.0 and np.max(rise) < 6.0
    assert not feat.start.any()


def test_rise_and_bounds_do_not_depend_on_the_batches():
    from squeal_ros.detection.flanging import FlangingAnalyzer
    x = syn.rolling_noise(8.0, FS, 80.0, 7) + syn.flanging_noise(8.0, FS, 74.0, 8, start_s=4.0, end_s=6.0)
    sp, p, _ = analyse(x)
    whole = FlangingAnalyzer(FlangingConfig(baseline_s=3.0), sp.frequencies_hz, 0.05).push(p)
    for step in (1, 7, 33):
        a = FlangingAnalyzer(FlangingConfig(baseline_s=3.0), sp.frequencies_hz, 0.05)
        parts = [a.push(p[i:i + step]) for i in range(0, p.shape[0], step)]
        for name in ('rise_db', 'start', 'hold'):
            np.testing.assert_array_equal(np.concatenate([getattr(q, name) for q in parts]), getattr(whole, name))
    t = np.arange(p.shape[0]) * 0.05
    # the flanging rises some 8 dB over the seconds of rolling noise before it
    assert np.median(whole.rise_db[(t > 4.3) & (t < 5.8)]) > 6.0


def test_relative_bounds_are_validated():
    with pytest.raises(ParameterError, match='hold_rise_db'):
        FlangingConfig(min_rise_db=6.0, hold_rise_db=8.0)
    with pytest.raises(ParameterError, match='baseline_s'):
        FlangingConfig(baseline_s=-1.0)
    with pytest.raises(ParameterError, match='baseline_level_range_db'):
        FlangingConfig(baseline_level_range_db=100.0)
