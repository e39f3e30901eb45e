"""Squeal episodes through the Detector: a tone with amplitude modulation, dropouts, glides and
partner tones is one event; tones separated by more than the episode gap are two."""
import numpy as np
import pytest

from squeal_ros.detection import synthetic as syn
from squeal_ros.detection.detector import Detector, DetectorConfig
from squeal_ros.detection.tracking import TrackingConfig

FS = 48000.0
HOP = 0.05


def squeal_events(x, config=None, block=4800):
    det = Detector(config or DetectorConfig())
    events = []
    for i in range(0, x.size, block):
        events += det.push(x[i:i + block]).events
    events += det.finish().events
    return [e for e in events if e.kind == 'squeal'], [e for e in events if e.kind == 'flanging']


def test_amplitude_modulated_tone_is_one_event():
    # 2 Hz modulation 95 % deep: the tone's minima are 32 dB below its maxima, far below the TNR
    # criterion in the 74 dB rolling noise, for about 0.08 s in each 0.5 s cycle
    d = 6.0
    t = np.arange(int(d * FS)) / FS
    env = 1.0 + 0.95 * np.sin(2 * np.pi * 2.0 * t)
    x = syn.tone(d, FS, 2470.0, 82.0, start_s=1.0, end_s=5.0) * env + syn.rolling_noise(d, FS, 74.0, 5)
    ev, fl = squeal_events(x)
    assert len(ev) == 1 and fl == []
    assert ev[0].start_s == pytest.approx(1.0, abs=0.3) and ev[0].end_s == pytest.approx(5.0, abs=0.3)
    assert ev[0].frequency_hz == pytest.approx(2470.0, rel=1e-3)


@pytest.mark.parametrize('gap_s, n_events', [(0.25, 1), (0.6, 2)])
def test_dropout_shorter_than_the_episode_gap_is_bridged(gap_s, n_events):
    d = 5.0
    x = (syn.tone(d, FS, 1856.0, 82.0, start_s=0.8, end_s=2.2)
         + syn.tone(d, FS, 1856.0, 82.0, start_s=2.2 + gap_s, end_s=4.2)
         + syn.rolling_noise(d, FS, 70.0, 11))
    ev, _ = squeal_events(x)
    assert len(ev) == n_events
    assert ev[0].start_s == pytest.approx(0.8, abs=2 * HOP) and ev[-1].end_s == pytest.approx(4.2, abs=2 * HOP)
    if n_events == 2:
        # the silence is 0.6 s, more than the 0.3 s episode gap: the first episode ends at the dropout
        assert ev[0].end_s == pytest.approx(2.2, abs=2 * HOP) and ev[1].start_s == pytest.approx(2.8, abs=2 * HOP)
    # the gap is configurable: with no bridging the 0.25 s dropout cuts the tone in two
    if gap_s == 0.25:
        ev0, _ = squeal_events(x, DetectorConfig(tracking=TrackingConfig(episode_gap_s=0.0)))
        assert len(ev0) == 2


def test_slow_glide_is_one_event_spanning_the_glide():
    x = syn.chirp(5.0, FS, 3000.0, 3150.0, 80.0, start_s=1.0, end_s=4.0) + syn.rolling_noise(5.0, FS, 70.0, 3)
    ev, _ = squeal_events(x)
    assert len(ev) == 1
    assert ev[0].frequency_min_hz == pytest.approx(3000.0, abs=15.0)
    assert ev[0].frequency_max_hz == pytest.approx(3150.0, abs=15.0)


def test_two_simultaneous_tones_are_one_event_with_the_partner_listed():
    # 3300 Hz (85 dB) and 1600 Hz (78 dB) as on a squealing wheel with two modes; 6600 Hz is the
    # louder tone's second harmonic
    d = 5.0
    x = (syn.tone(d, FS, 3300.0, 85.0, start_s=1.0, end_s=4.0) + syn.tone(d, FS, 1600.0, 78.0, start_s=1.5, end_s=3.5)
         + syn.tone(d, FS, 6600.0, 70.0, start_s=1.0, end_s=4.0) + syn.rolling_noise(d, FS, 70.0, 21))
    ev, fl = squeal_events(x)
    assert len(ev) == 1 and fl == []
    e = ev[0]
    assert e.frequency_hz == pytest.approx(3300.0, rel=1e-3)
    assert e.harmonics_hz == pytest.approx((6600.0,), rel=1e-3)
    assert e.partner_tones_hz == pytest.approx((1600.0,), rel=1e-3)
    assert e.start_s == pytest.approx(1.0, abs=2 * HOP) and e.end_s == pytest.approx(4.0, abs=2 * HOP)
    d_json = e.to_dict()
    assert d_json['partner_tones_hz'] == [pytest.approx(1600.0, rel=1e-3)]


def test_weak_tone_alone_is_no_squeal_but_continues_a_strong_one():
    # A tone at 4 dB TNR in its critical band passes the Annex K band rule at times but never the
    # ECMA-418-1 criterion (8 dB): alone it is no squeal (a faint equipment tone), while the same
    # tone next to a strong one is listed as a partner.
    d = 5.0
    ref = syn.amplitude_from_level(80.0) ** 2 / 2
    weak = syn.tone(d, FS, 650.0, 80.0, start_s=0.5, end_s=4.5)
    noise = syn.scale_to_snr(syn.rolling_noise(d, FS, 70.0, 9), FS, ref, 4.0, tone_frequency_hz=650.0)
    ev, _ = squeal_events(weak + noise)
    assert ev == []
    strong = syn.tone(d, FS, 2470.0, 95.0, start_s=1.0, end_s=4.0)
    ev, _ = squeal_events(weak + noise + strong)
    assert len(ev) == 1 and ev[0].frequency_hz == pytest.approx(2470.0, rel=1e-3)
    assert ev[0].partner_tones_hz == pytest.approx((650.0,), rel=2e-3)


def test_squeal_above_3_khz_is_not_flanging_and_a_faint_tone_does_not_hide_flanging():
    d = 5.0
    tones = (syn.tone(d, FS, 5300.0, 85.0, start_s=1.0, end_s=4.0) + syn.tone(d, FS, 3300.0, 82.0, start_s=1.0,
                                                                                 end_s=4.0))
    ev, fl = squeal_events(tones + syn.rolling_noise(d, FS, 78.0, 2))
    assert len(ev) == 1 and fl == []
    # A tone that passes the TNR criterion in its critical band (about 1 kHz wide at 5 kHz) holds
    # more power than noise of the same density over the 7 kHz of the high band: squeal frames are
    # squeal. A faint narrow peak inside flanging noise (70 dB against 84 dB of noise) is ignored
    # by the floor: the flanging is found from start to end, and no squeal.
    x = (syn.tone(d, FS, 5300.0, 70.0, start_s=1.0, end_s=4.0) + syn.flanging_noise(d, FS, 84.0, 4, start_s=0.5, end_s=4.5)
         + syn.rolling_noise(d, FS, 78.0, 2))
    ev, fl = squeal_events(x)
    assert ev == [] and len(fl) == 1
    assert fl[0].start_s == pytest.approx(0.5, abs=0.15) and fl[0].end_s == pytest.approx(4.5, abs=0.15)


def test_gliding_tone_cut_by_a_dropout_is_one_tone_with_its_harmonic():
    # 3000 -> 3300 Hz (10 %) with a 0.3 s dropout half-way (the tracks break: the window sees the
    # silence for more than the two frames a track bridges): the two fragments' medians differ by
    # 5 %, yet one starts where the other ended, and they are one tone; its second harmonic glides
    # with it
    d = 5.0
    x = syn.rolling_noise(d, FS, 70.0, 13)
    for f0, f1, t0, t1 in ((3000.0, 3135.0, 1.0, 2.35), (3165.0, 3300.0, 2.65, 4.0)):
        x = x + syn.chirp(d, FS, f0, f1, 82.0, start_s=t0, end_s=t1)
        x = x + syn.chirp(d, FS, 2 * f0, 2 * f1, 74.0, start_s=t0, end_s=t1)
    det = Detector(DetectorConfig())
    tracks = []
    original = det.builder.add
    det.builder.add = lambda tr: (tracks.append(tr), original(tr))[1]
    ev = []
    for i in range(0, x.size, 4800):
        ev += det.push(x[i:i + 4800]).events
    ev += det.finish().events
    fundamentals = [t for t in tracks if t.frequencies_hz[0] < 4000.0 and len(t.frames) > 5]
    assert len(fundamentals) == 2                          # the dropout broke the track
    assert len(ev) == 1
    e = ev[0]
    assert e.partner_tones_hz == ()
    assert len(e.harmonics_hz) == 1 and 6000.0 < e.harmonics_hz[0] < 6600.0
    assert e.frequency_min_hz == pytest.approx(3000.0, abs=15.0) and e.frequency_max_hz == pytest.approx(3300.0, abs=15.0)


def masking_burst(d, f_lo, f_hi, level_pa2_per_hz, start_s, end_s, seed):
    """Gaussian noise of ``level_pa2_per_hz`` (Pa^2/Hz) in [f_lo, f_hi] Hz from start_s to end_s,
    with 20 ms raised-cosine ramps, Pa."""
    rng = np.random.default_rng(seed)
    n = int(d * FS)
    spec = np.fft.rfft(rng.standard_normal(n))
    f = np.fft.rfftfreq(n, 1.0 / FS)
    spec[(f < f_lo) | (f > f_hi)] = 0.0
    x = np.fft.irfft(spec, n)
    x *= np.sqrt(level_pa2_per_hz * (f_hi - f_lo) / np.mean(x * x))
    t = np.arange(n) / FS
    ramp = np.clip(np.minimum(t - start_s, end_s - t) / 0.02, 0.0, 1.0)
    return x * 0.5 * (1.0 - np.cos(np.pi * ramp))


@pytest.mark.parametrize('tnr_db, audible', [(2.0, True), (-9.0, False)])
def test_a_squeal_masked_by_louder_noise_stays_one_event_while_audible(tnr_db, audible):
    # A 2470 Hz squeal (82 dB, 1-5 s) under a 1-6 kHz noise burst at 2.5-3.5 s (wide: its band does
    # not stand out of its neighbours for Annex K either) that sets its TNR in the critical band
    # (380 Hz) to +2 dB, 6 dB under the ECMA-418-1 criterion, but audible by
    # ISO/PAS 20065 (dL = TNR - a_v = 2 + 3.7 = 5.7 dB): the ear follows it, and so does the
    # detector: one event. At -9 dB (dL = -5.3 dB) the burst masks it: two events, as before.
    from squeal_ros.detection.tonal import TonalConfig, critical_bandwidth_hz, masking_index_db
    d, f0 = 6.0, 2470.0
    w_t = syn.amplitude_from_level(82.0) ** 2 / 2
    density = w_t / 10 ** (tnr_db / 10) / float(critical_bandwidth_hz(f0))
    assert (tnr_db - float(masking_index_db(f0)) > 0) == audible
    x = (syn.tone(d, FS, f0, 82.0, start_s=1.0, end_s=5.0) + syn.rolling_noise(d, FS, 70.0, 3)
         + masking_burst(d, 1000.0, 6000.0, density, 2.5, 3.5, 4))
    ev, _ = squeal_events(x)
    off, _ = squeal_events(x, DetectorConfig(tonal=TonalConfig(continue_audibility_db=None)))
    assert len(off) == 2                                  # the rules alone lose it under the burst
    assert len(ev) == (1 if audible else 2)
    assert ev[0].start_s == pytest.approx(1.0, abs=2 * HOP) and ev[-1].end_s == pytest.approx(5.0, abs=2 * HOP)
    assert all(e.frequency_hz == pytest.approx(f0, rel=2e-3) for e in ev)   # the target: 1 %
    if not audible:
        # cut where the burst has risen over it (the frames still hold it for about half a window)
        assert 2.5 < ev[0].end_s < 3.0 and 3.4 < ev[1].start_s < 3.6
    # live, the frames under the burst still say squeal (the friction-modifier decision counts them)
    # and list the tone among their peaks, as the ear follows it
    det = Detector(DetectorConfig())
    frames = det.push(x).frames + det.finish().frames
    under = [fr for fr in frames if 2.7 <= fr.time_s <= 3.3]
    assert all(fr.squeal for fr in under) == audible
    assert all(any(abs(f - f0) < 10.0 for f in fr.tone_frequencies_hz) for fr in under) == audible
    # the same at other block sizes: the continuation is judged frame by frame
    for block in (48000, 7777):
        assert [e.to_dict() for e in squeal_events(x, block=block)[0]] == [e.to_dict() for e in ev]
