"""The Detector end to end on seeded synthetic signals."""
import numpy as np
import pytest

from squeal_ros.acoustics import SPEED_OF_SOUND_M_S
from squeal_ros.detection import synthetic as syn
from squeal_ros.detection.audio import IssueKind
from squeal_ros.detection.decision import DecisionConfig
from squeal_ros.detection.detector import Detector, DetectorConfig
from squeal_ros.detection.matching import MatchingConfig, PredictedTone
from squeal_ros.validation import ParameterError

FS = 48000.0
HOP = 0.05


def run(x, block=24000, config=None, tones=(), speed=None):
    det = Detector(config or DetectorConfig())
    det.set_predicted(tones)
    if speed is not None:
        det.set_speed(speed)
    events, requests, suppressed, frames = [], [], [], []
    for i in range(0, x.size, block):
        u = det.push(x[i:i + block])
        events += u.events
        requests += u.requests
        suppressed += u.suppressed
        frames += u.frames
    u = det.finish()
    return events + list(u.events), requests + list(u.requests), suppressed, frames


def squeal(events):
    return [e for e in events if e.kind == 'squeal']


def tone_in_noise(f0, snr_db, seed, duration=4.0, start=1.0, end=3.0):
    tone = syn.tone(duration, FS, f0, 80.0, start_s=start, end_s=end)
    noise = syn.rolling_noise(duration, FS, 70.0, seed)
    return tone + syn.scale_to_snr(noise, FS, syn.amplitude_from_level(80.0) ** 2 / 2, snr_db, tone_frequency_hz=f0)


@pytest.mark.parametrize('f0', [650.0, 1500.0, 4200.0])
def test_detection_probability_frequency_error_and_timing(f0):
    det = Detector()
    bin_hz = det.spectrum.bin_spacing_hz
    seeds = range(5)
    for snr in (10.0, 20.0, 30.0):
        hits = 0
        for seed in seeds:
            x = tone_in_noise(f0, snr, seed, duration=3.0, start=0.8, end=2.3)
            ev = [e for e in squeal(run(x)[0]) if abs(e.frequency_hz - f0) < bin_hz]
            if len(ev) == 1:
                e = ev[0]
                assert abs(e.frequency_hz - f0) < 0.5 * bin_hz
                assert e.start_s == pytest.approx(0.8, abs=2 * HOP) and e.end_s == pytest.approx(2.3, abs=2 * HOP)
                assert e.level_db == pytest.approx(80.0, abs=1.5)
                hits += 1
        assert hits / len(seeds) >= 0.9, (f0, snr)
    # at 0 dB in the critical band the TNR (about 0 dB) is far below the 8 dB criterion
    misses = sum(not squeal(run(tone_in_noise(f0, 0.0, seed, duration=3.0, start=0.8, end=2.3))[0]) for seed in seeds)
    assert misses / len(seeds) >= 0.8


def test_no_false_alarms_on_rolling_noise_and_rail_joints():
    for seed in range(6):
        rng = np.random.default_rng(seed)
        x = syn.rolling_noise(5.0, FS, 85.0, rng)
        # wheels over a joint: axle pairs 2.5 m apart at 15 m/s
        times = np.sort(np.concatenate([np.arange(0.3, 5.0, 1.2), np.arange(0.3, 5.0, 1.2) + 2.5 / 15.0]))
        x = x + syn.rail_joint_impacts(5.0, FS, times, 110.0, rng)
        events = run(x)[0]
        assert events == [], [e.to_dict() for e in events]


def test_doppler_passby_is_one_event_matched_by_its_source_frequency():
    f0, v, d, t0 = 1500.0, 15.0, 7.5, 3.0
    x = syn.doppler_passby(6.0, FS, f0, 80.0, v, d, t0) + syn.rolling_noise(6.0, FS, 72.0, 3)
    predicted = [PredictedTone(f0 * 1.04, spl_db=82.0, label='0L3')]
    events, _, _, _ = run(x, tones=predicted, speed=v)
    ev = squeal(events)
    assert len(ev) == 1
    e = ev[0]
    # the loudest frame is the closest-approach sound, received unshifted, within two hops of the
    # glide rate there, f0 V^2 / (c d)
    assert e.frequency_hz == pytest.approx(f0, abs=2 * HOP * f0 * v * v / (SPEED_OF_SOUND_M_S * d))
    # the track follows the glide: its extremes reach at least the received frequencies at the event
    # edges (the track starts and ends a little outside them) and stay within f0 / (1 -/+ V/c)
    m = v / SPEED_OF_SOUND_M_S
    bin_hz = 48000.0 / 8192
    hi = syn.passby_received_frequency(e.start_s, f0, v, d, t0)
    lo = syn.passby_received_frequency(e.end_s, f0, v, d, t0)
    assert hi - bin_hz <= e.frequency_max_hz <= f0 / (1 - m) + bin_hz
    assert f0 / (1 + m) - bin_hz <= e.frequency_min_hz <= lo + bin_hz
    assert hi > f0 * (1 + 0.6 * m)
    # The glide gives back the source frequency and the speed: f_s = 2 f_a f_r / (f_a + f_r).
    assert e.source_method == 'glide' and e.source_note is None
    assert e.source_frequency_hz == pytest.approx(f0, rel=0.003)
    assert e.implied_speed_m_s == pytest.approx(v, rel=0.1)
    # 4 % off the prediction: inside the Doppler window f (1 -/+ V/c) widened by 3 %, but the source
    # frequency is 4 % off: no match.
    assert e.matched_frequency_hz is None
    # 1.5 % off: within the 2 % model uncertainty; the event carries rank, error in % and confidence.
    near = [PredictedTone(f0 * 1.015, spl_db=82.0, label='0L3', rank=1, likelihood=1.0)]
    e2 = squeal(run(x, tones=near, speed=v)[0])[0]
    assert e2.matched_frequency_hz == pytest.approx(f0 * 1.015) and e2.matched_label == '0L3'
    assert e2.matched_rank == 1
    assert e2.frequency_error_hz == pytest.approx(e2.source_frequency_hz - f0 * 1.015)
    assert e2.frequency_error_percent == pytest.approx(100 * (e2.source_frequency_hz / (f0 * 1.015) - 1))
    assert e2.level_difference_db == pytest.approx(e2.level_db - 82.0)
    z = e2.frequency_error_percent / 1.0   # error over u/2 = 1 %
    assert e2.match_confidence == pytest.approx(np.exp(-0.5 * z * z), rel=1e-6)
    assert squeal(run(x, tones=predicted, speed=0.0)[0])[0].matched_frequency_hz is None
    onboard = DetectorConfig(matching=MatchingConfig(mounting='onboard'))
    assert squeal(run(x, config=onboard, tones=predicted, speed=v)[0])[0].matched_frequency_hz is None


def test_chirp_and_harmonics():
    x = syn.chirp(4.0, FS, 1000.0, 1300.0, 80.0, start_s=1.0, end_s=3.0) + syn.rolling_noise(4.0, FS, 70.0, 1)
    ev = squeal(run(x)[0])
    assert len(ev) == 1
    assert ev[0].frequency_min_hz == pytest.approx(1000.0, abs=15.0)
    assert ev[0].frequency_max_hz == pytest.approx(1300.0, abs=15.0)
    y = syn.harmonic_tone(4.0, FS, 900.0, 80.0, (0.0, -6.0, -12.0), start_s=1.0, end_s=3.0)
    ev = squeal(run(y + syn.rolling_noise(4.0, FS, 65.0, 2))[0])
    assert len(ev) == 1 and ev[0].frequency_hz == pytest.approx(900.0, abs=1.0)
    np.testing.assert_allclose(ev[0].harmonics_hz, [1800.0, 2700.0], atol=2.0)


def test_flanging_is_never_squeal():
    for seed in range(4):
        x = syn.rolling_noise(5.0, FS, 80.0, seed) + syn.flanging_noise(5.0, FS, 86.0, seed + 100, start_s=1.0,
                                                                          end_s=4.0)
        events = run(x)[0]
        fl = [e for e in events if e.kind == 'flanging']
        assert squeal(events) == []
        assert len(fl) == 1
        assert fl[0].start_s == pytest.approx(1.0, abs=0.15) and fl[0].end_s == pytest.approx(4.0, abs=0.15)
        assert 4000.0 < fl[0].frequency_hz < 8000.0 and fl[0].prominence_db > 0.0


def test_bell_is_never_matched_and_requests_nothing():
    predicted = [PredictedTone(680.0, 90.0, label='0L2'), PredictedTone(1856.0, 95.0, label='0L4'),
                 PredictedTone(2980.0, 92.0, label='0L5')]
    cfg = DetectorConfig(decision=DecisionConfig(min_duration_s=1.0))
    x = syn.warning_bell(5.0, FS, 85.0, start_s=0.5, end_s=4.5) + syn.rolling_noise(5.0, FS, 70.0, 8)
    events, requests, suppressed, _ = run(x, config=cfg, tones=predicted, speed=10.0)
    ev = [e for e in events if e.kind in ('squeal', 'struck')]
    assert ev, 'the bell partials are tonal'
    assert all(e.matched_frequency_hz is None for e in ev)
    # Struck every 0.5 s with one free decay: a struck tone, no squeal time (detection/struck.py).
    assert squeal(events) == [] and all('struck' in (e.source_note or '') for e in ev)
    assert requests == [] and suppressed == []


def test_matched_squeal_requests_friction_modifier_with_reason():
    cfg = DetectorConfig(decision=DecisionConfig(min_duration_s=1.0))
    x = tone_in_noise(1856.0, 20.0, 1, duration=5.0, start=1.0, end=4.0)
    _, requests, _, _ = run(x, config=cfg, tones=[PredictedTone(1850.0, 80.0, label='0L4')])
    assert len(requests) == 1
    r = requests[0]
    assert r.rule == 'duration' and r.time_s == pytest.approx(2.0, abs=3 * HOP)
    assert r.fields['matched_frequency_hz'] == 1850.0 and r.fields['label'] == '0L4'
    assert abs(r.fields['frequency_hz'] - 1856.0) < 3.0 and '0L4' in r.reason


def test_results_do_not_depend_on_block_cutting():
    x = (syn.tone(4.0, FS, 1234.0, 80.0, start_s=0.7, end_s=2.2) + syn.rolling_noise(4.0, FS, 70.0, 4)
         + syn.flanging_noise(4.0, FS, 84.0, 5, start_s=2.5, end_s=3.6)
         + syn.doppler_passby(4.0, FS, 3100.0, 75.0, 12.0, 5.0, 2.0))
    cfg = DetectorConfig(decision=DecisionConfig(min_duration_s=0.5, policy='any_tonal'))
    ref = run(x, block=48000, config=cfg)
    ref_events = [e.to_dict() for e in ref[0]]
    # the squeal with the passing tone as its partner (audible throughout, it overlaps it), the flanging
    assert [e['kind'] for e in ref_events] == ['squeal', 'flanging'] and len(ref[1]) == 1
    assert ref_events[0]['partner_tones_hz'] and ref[0][0].n_frames > 60
    for block in (256, 1000, 4800):
        got = run(x, block=block, config=cfg)
        assert [e.to_dict() for e in got[0]] == ref_events
        assert [r.to_dict() for r in got[1]] == [r.to_dict() for r in ref[1]]
        assert got[3] == ref[3]
    # random block sizes
    rng = np.random.default_rng(0)
    det = Detector(cfg)
    events, i = [], 0
    while i < x.size:
        n = int(rng.integers(256, 20000))
        events += det.push(x[i:i + n]).events
        i += n
    events += det.finish().events
    assert [e.to_dict() for e in events] == ref_events


def test_frame_flags_do_not_depend_on_block_cutting():
    """The per-frame squeal and matched flags too, with matching against predicted tones: the
    open tracks' report at each push end must not move the frames' re-match schedule."""
    x = (syn.rolling_noise(12.0, FS, 75.0, 1) + syn.tone(12.0, FS, 1856.0, 85.0, start_s=2.0, end_s=5.0)
         + syn.flanging_noise(12.0, FS, 80.0, 2, start_s=6.0, end_s=7.5)
         + syn.doppler_passby(12.0, FS, 2470.0, 80.0, 15.0, 7.5, 6.0)
         + syn.warning_bell(12.0, FS, 78.0, start_s=1.0, end_s=6.0))
    flags = {}
    for block in (48000, 4800, 7777):
        det = Detector(DetectorConfig())
        det.set_predicted([PredictedTone(1850.0, 85.0, label='0L4'), PredictedTone(2980.0, 85.0, label='0L5')])
        det.set_speed(15.0)
        frames = [f for i in range(0, x.size, block) for f in det.push(x[i:i + block]).frames]
        flags[block] = [(f.time_s, f.squeal, f.matched) for f in frames]
    # the 1856 Hz tone matches 0L4 until it shows no glide (a stationary source, refused at wayside)
    assert sum(m for _, _, m in flags[48000]) >= 5
    assert flags[4800] == flags[48000] and flags[7777] == flags[48000]


def test_bad_blocks_are_reported_and_the_detector_recovers():
    x = tone_in_noise(2000.0, 25.0, 2, duration=6.0, start=0.5, end=5.5)
    det = Detector()
    bad = {}
    events = []
    for k, i in enumerate(range(0, x.size, 4800)):
        block = x[i:i + 4800]
        if k == 20:
            block = block.copy()
            block[100] = np.nan
        if k == 30:
            u = det.push(np.zeros(0))
            bad['empty'] = u.report
        if k == 31:
            bad['shape'] = det.push(np.zeros((10, 2))).report
        u = det.push(block)
        events += u.events
        if k == 20:
            bad['nan'] = u.report
    events += det.finish().events
    assert bad['nan'].has(IssueKind.NON_FINITE) and not bad['nan'].ok
    assert bad['empty'].has(IssueKind.EMPTY) and bad['shape'].has(IssueKind.WRONG_SHAPE)
    ev = squeal(events)
    # the refused 0.1 s block at 2.0 s cuts the tone's track, but a dropout shorter than the episode
    # gap (0.3 s) leaves one squeal episode, found from end to end
    assert len(ev) == 1
    assert ev[0].start_s == pytest.approx(0.5, abs=2 * HOP) and ev[0].end_s == pytest.approx(5.5, abs=2 * HOP)
    assert all(abs(e.frequency_hz - 2000.0) < 3.0 for e in ev)


def test_sample_rate_change_reconfigures():
    det = Detector()
    a = tone_in_noise(1500.0, 25.0, 3, duration=2.0, start=0.2, end=1.9)
    fs2 = 44100.0
    b = syn.tone(2.0, fs2, 2500.0, 80.0, start_s=0.2, end_s=1.9) + syn.rolling_noise(2.0, fs2, 60.0, 4)
    events = []
    for i in range(0, a.size, 4800):
        events += det.push(a[i:i + 4800], sample_rate_hz=FS).events
    u = det.push(b[:4410], sample_rate_hz=fs2)
    assert u.report.has(IssueKind.SAMPLE_RATE) and not u.report.ok
    events += u.events
    for i in range(4410, b.size, 4410):
        u = det.push(b[i:i + 4410], sample_rate_hz=fs2)
        assert u.report.ok
        events += u.events
    events += det.finish().events
    ev = squeal(events)
    assert [round(e.frequency_hz) for e in ev] == [1500, 2500]
    # stream time continues across the change: the second tone starts 0.2 s after 2.0 s (+ the refused block)
    assert ev[1].start_s == pytest.approx(2.0 + 0.2, abs=0.15)


def test_clipped_input_blocks_the_request_until_clean():
    full = 32767
    sens = 2.0 / full   # full scale = 2 Pa peak (97 dB for a sine)
    cfg = DetectorConfig(sensitivity_pa_per_unit=sens, decision=DecisionConfig(min_duration_s=1.0))
    loud = syn.tone(6.0, FS, 1856.0, 80.0, start_s=0.5, end_s=5.5) + syn.rolling_noise(6.0, FS, 60.0, 5)
    x = loud / sens
    t = np.arange(x.size) / FS
    x[(t > 0.5) & (t < 2.5)] *= 8.0     # too loud for the converter for 2 s
    ints = np.clip(np.round(x), -full, full).astype(np.int16)
    _, requests, suppressed, frames = run(ints, config=cfg, tones=[PredictedTone(1856.0)])
    assert any(s.cause == 'clipped' for s in suppressed)
    assert len(requests) == 1 and requests[0].time_s > 2.5
    assert any(f.clipped for f in frames) and not frames[-1].clipped


def test_dropout_is_reported_and_time_follows_the_sample_index():
    x = tone_in_noise(1200.0, 25.0, 6, duration=4.0, start=2.5, end=3.8)
    det = Detector()
    reports, events = [], []
    for i in range(0, x.size, 4800):
        first = i if i < 48000 else i + 24000   # half a second lost after 1 s
        u = det.push(x[i:i + 4800], first_sample=first)
        reports.append(u.report)
        events += u.events
    events += det.finish().events
    assert sum(r.has(IssueKind.DROPOUT) for r in reports) == 1
    ev = squeal(events)
    assert len(ev) == 1 and ev[0].start_s == pytest.approx(3.0, abs=2 * HOP)


def test_config_and_argument_errors():
    with pytest.raises(ParameterError, match='hop_s'):
        DetectorConfig(hop_s=0.1)
    with pytest.raises(ParameterError, match='speed_m_s'):
        Detector().set_speed(-1.0)
    with pytest.raises(ParameterError, match='tones'):
        Detector().set_predicted([1856.0])


def test_explicit_trains_through_the_detector():
    cfg = DetectorConfig(decision=DecisionConfig(segmentation='explicit', use_duration=False, recurrence_n=2,
                                                 recurrence_m=3))
    det = Detector(cfg)
    det.set_predicted([PredictedTone(1500.0)])
    got = []
    for k in range(2):
        x = tone_in_noise(1500.0, 25.0, 10 + k, duration=2.0, start=0.5, end=1.5)
        det.train_start()
        for i in range(0, x.size, 4800):
            det.push(x[i:i + 4800])
        got += det.train_end().requests
    assert len(got) == 1 and got[0].rule == 'recurrence' and got[0].fields['trains_with_squeal'] == 2
    assert det.requests == got


@pytest.mark.parametrize('fs', [8000.0, 96000.0])
def test_sample_rate_range_ends(fs):
    # at 8 kHz the frame is 256 ms long: the onset lobe is rippled and must still give one tone
    x = syn.tone(3.0, fs, 1500.0, 80.0, start_s=1.0, end_s=2.0) + syn.rolling_noise(3.0, fs, 70.0, 1)
    det = Detector(DetectorConfig(sample_rate_hz=fs))
    block = int(fs / 10)
    events = []
    for i in range(0, x.size, block):
        events += det.push(x[i:i + block]).events
    events += det.finish().events
    assert len(events) == 1
    e = events[0]
    assert abs(e.frequency_hz - 1500.0) < 0.5 * det.spectrum.bin_spacing_hz
    assert e.start_s == pytest.approx(1.0, abs=2 * HOP) and e.end_s == pytest.approx(2.0, abs=2 * HOP)


@pytest.mark.parametrize('snr', [10.0, 30.0])
def test_doppler_passby_detected_over_seeds(snr):
    # SNR: the tone at closest approach against the rolling noise in its critical band
    f0, v, d, t0 = 2400.0, 12.0, 7.5, 2.0
    m = v / SPEED_OF_SOUND_M_S
    for seed in range(3):
        tone = syn.doppler_passby(4.0, FS, f0, 80.0, v, d, t0)
        noise = syn.scale_to_snr(syn.rolling_noise(4.0, FS, 70.0, 50 + seed), FS,
                                 syn.amplitude_from_level(80.0) ** 2 / 2, snr, tone_frequency_hz=f0)
        ev = squeal(run(tone + noise, tones=[PredictedTone(f0)], speed=v)[0])
        assert len(ev) >= 1
        main = max(ev, key=lambda e: e.duration_s)
        assert main.duration_s > 1.0
        assert f0 / (1 + m) - 6.0 <= main.frequency_min_hz and main.frequency_max_hz <= f0 / (1 - m) + 6.0
        assert main.matched_frequency_hz == f0


def test_passby_event_spans_the_audible_tone_not_only_its_peak():
    # A squealing wheel heard from 40 m before to 40 m after the closest approach
    # (d = 7.5 m, V = 8 m/s): the level varies by 20 lg(40.7/7.5) = 14.7 dB over the event,
    # but the event must cover the whole gated span, not the -3.4 dB part around the peak.
    fs, v, d, t0, half = 24000.0, 8.0, 7.5, 8.0, 5.0
    dur = 16.0
    t = np.arange(int(dur * fs)) / fs
    gate = ((t > t0 - half) & (t < t0 + half)).astype(float)
    x = gate * syn.doppler_passby(dur, fs, 2000.0, 85.0, v, d, t0) + syn.rolling_noise(dur, fs, 55.0, 3)
    events = squeal(run(x, config=DetectorConfig(sample_rate_hz=fs))[0])
    main = max(events, key=lambda e: e.end_s - e.start_s)
    assert main.start_s == pytest.approx(t0 - half, abs=0.25)
    assert main.end_s == pytest.approx(t0 + half, abs=0.25)
    # the track follows the whole Doppler glide from f0/(1 - M cos) down to f0/(1 + M cos)
    assert main.frequency_max_hz > 2000.0 / (1 - 0.9 * v / SPEED_OF_SOUND_M_S)
    assert main.frequency_min_hz < 2000.0 / (1 + 0.9 * v / SPEED_OF_SOUND_M_S)


def test_dc_offset_changes_no_output_without_the_high_pass():
    # DetectorConfig leaves the 2 Hz high-pass out (highpass_hz = 0): the periodic Hann window
    # puts DC in bins 0 and 1 only. A 2 Pa offset (134 dB re 20 uPa as a level, twice the
    # reporting threshold) must change neither the events nor any band of 25 Hz and above.
    from squeal_ros.detection.audio import AudioConditioner
    from squeal_ros.detection.spectrum import StreamingSpectrum

    x = tone_in_noise(1234.0, 20.0, 3, duration=3.0, start=0.8, end=2.3) + syn.tone(3.0, FS, 31.5, 70.0)
    plain = run(x)[0]
    offset = run(x + 2.0)[0]
    filtered = run(x + 2.0, config=DetectorConfig(highpass_hz=2.0))[0]
    assert len(squeal(plain)) == 1
    for other in (offset, filtered):
        assert len(other) == len(plain)
        for a, b in zip(plain, other):
            assert a.kind == b.kind and abs(a.frequency_hz - b.frequency_hz) < 1e-3
            assert a.level_db == pytest.approx(b.level_db, abs=0.01)
            assert a.start_s == pytest.approx(b.start_s, abs=1e-3) and a.end_s == pytest.approx(b.end_s, abs=1e-3)

    cfg = DetectorConfig()

    def band_levels(signal, highpass_hz):
        c = replace_config(cfg, highpass_hz)
        pressure, report = AudioConditioner(c.audio_config(FS)).push(signal)
        frames = StreamingSpectrum(c.spectrum_config(FS)).push(pressure)
        return report, np.array([f.band_levels_db for f in frames]), np.array([f.la_db for f in frames])

    def replace_config(c, hp):
        from dataclasses import replace
        return replace(c, highpass_hz=hp)

    _, ref, la_ref = band_levels(x, 0.0)
    report, dc, la_dc = band_levels(x + 2.0, 0.0)
    assert report.has(IssueKind.DC_OFFSET) and 'not removed' in report.issues[0].message
    _, hp, la_hp = band_levels(x + 2.0, 2.0)
    centres = StreamingSpectrum(cfg.spectrum_config(FS)).band_centres_hz
    audible = centres >= 24.0
    assert np.max(np.abs(dc[:, audible] - ref[:, audible])) < 0.05
    # the high-pass itself lowers the 25 Hz band (edge 22.4 Hz) by its own response, 0.03-0.06 dB
    assert np.max(np.abs(hp[:, audible] - ref[:, audible])) < 0.1
    assert np.max(np.abs(la_dc - la_ref)) < 0.01 and np.max(np.abs(la_hp - la_ref)) < 0.01
    # ...while the DC itself is there, in the bins below the bands (the 20 Hz band holds bin 3).
    assert np.all(dc[:, 0] >= ref[:, 0] - 0.05)


@pytest.mark.parametrize('seed', [1, 2])
def test_squeal_that_wanders_for_half_a_second_stays_one_event(seed):
    # A 3.3 kHz squeal steady for 1 s, then wandering +-40 Hz at 8 Hz for 0.5 s (its power spread
    # over about 96 Hz per frame, Carson: the TNR of +-4 bins falls below 8 dB, the 3150 Hz
    # one-third-octave band still stands far out of its neighbours), then steady again for 1.1 s:
    # one squeal episode from 1.0 to 3.6 s, not two events around a 0.5 s hole (> episode_gap_s).
    t = np.arange(int(4.5 * FS)) / FS
    deviation = np.where((t >= 2.0) & (t < 2.5), 40.0, 0.0)
    phase = 2.0 * np.pi * np.cumsum(3300.0 + deviation * np.sin(2.0 * np.pi * 8.0 * t)) / FS
    a = syn.amplitude_from_level(80.0)
    x = a * ((t >= 1.0) & (t < 3.6)) * np.sin(phase)
    x = x + syn.scale_to_snr(syn.rolling_noise(4.5, FS, 60.0, seed), FS, a * a / 2, 25.0, tone_frequency_hz=3300.0)
    events = squeal(run(x, block=4800)[0])
    assert len(events) == 1, [e.to_dict() for e in events]
    e = events[0]
    assert e.start_s == pytest.approx(1.0, abs=HOP) and e.end_s == pytest.approx(3.6, abs=HOP)
    assert e.frequency_hz == pytest.approx(3300.0, abs=0.5 * 48000.0 / 8192)


def test_a_repeated_speed_changes_nothing():
    # The speed topic repeats the speed (1 Hz); the live node passes it on only when it changes, the
    # offline analysis at every message. The detector must give both the same result: an unchanged
    # speed leaves the tracks' matches valid (their glide fits keep their own schedule).
    f0, v, d, t0 = 2009.8, 8.0, 7.5, 15.0
    x = (syn.doppler_passby(30.0, FS, f0, 86.0, v, d, t0, harmonic_levels_db=(-12.0,))
         + syn.rolling_noise(30.0, FS, 65.0, 1))
    tones = [PredictedTone(f0, spl_db=85.0, label='0L4')]

    def result(repeat: bool):
        det = Detector(DetectorConfig())
        det.set_predicted(tones)
        det.set_speed(v)
        out = []
        for i in range(0, x.size, 4800):
            if repeat and i % 48000 == 0:
                det.set_speed(v)
            out.append(det.push(x[i:i + 4800]))
        out.append(det.finish())
        events = [e.to_dict() for u in out for e in u.events]
        frames = [(f.time_s, f.squeal, f.matched) for u in out for f in u.frames]
        requests = [r for u in out for r in u.requests]
        suppressed = [s for u in out for s in u.suppressed]
        return events, frames, requests, suppressed

    once, repeated = result(False), result(True)
    assert any(m for _, _, m in once[1]) and once[2]   # matched and requested
    assert repeated == once


def test_a_distant_approaching_wheel_is_matched_once_it_passes():
    # A squealing wheel heard from 120 m at 8 m/s barely glides until it comes near (the glide rate
    # goes with sin^3 of the angle): over more than 2 r / V (7.5 s for the 30 m audible range) its
    # track is flat and is taken for a stationary source. That verdict must not stand once the wheel
    # passes the microphone: the track is fitted again as it grows, its glide shows the source
    # frequency, and the squeal is matched through and after the pass (it was not, until the track
    # ended at 29 s, when "stationary" was final).
    f0, v, d, t0 = 2009.8, 8.0, 7.5, 15.0
    x = (syn.doppler_passby(30.0, FS, f0, 86.0, v, d, t0, harmonic_levels_db=(-12.0,))
         + syn.rolling_noise(30.0, FS, 65.0, 1))
    _, _, _, frames = run(x, block=4800, tones=[PredictedTone(f0, spl_db=85.0, label='0L4')], speed=v)
    t = np.array([f.time_s for f in frames])
    matched = np.array([f.matched for f in frames])
    squealing = np.array([f.squeal for f in frames])
    after = (t >= t0 + 1.0) & (t <= t0 + 10.0)
    assert squealing[after].all()
    assert matched[after].mean() >= 0.95


@pytest.mark.parametrize('release_s', [3.0, 0.0])
def test_a_squeal_does_not_follow_a_weak_steady_tone_at_its_frequency_for_ever(release_s):
    # A 2 s squeal (2000 Hz, 85 dB, 2-4 s) in 70 dB rolling noise with a steady 2002 Hz tone 30 dB
    # under it all along, onboard (where a steady tone counts): the squeal's track goes on with the
    # weak tone (band-rule and held detections), and is released 3 s after its last detection that
    # passed the narrowband criterion. Without the release (0) one event runs to the end of the 20 s.
    from squeal_ros.detection.tracking import TrackingConfig
    d = 20.0
    x = (syn.rolling_noise(d, FS, 70.0, 1) + syn.tone(d, FS, 2000.0, 85.0, start_s=2.0, end_s=4.0)
         + syn.tone(d, FS, 2002.0, 55.0))
    cfg = DetectorConfig(matching=MatchingConfig(mounting='onboard'), tracking=TrackingConfig(release_s=release_s))
    events, _, _, frames = run(x, block=48000, config=cfg)
    sq = squeal(events)
    assert len(sq) == 1 and sq[0].start_s == pytest.approx(2.0, abs=0.05)
    flagged = [f.time_s for f in frames if f.squeal]
    if release_s:
        # released between 4 + 3 s and one frame later (the last strong detection lies within a hop of 4 s)
        assert 7.0 <= sq[0].end_s <= 7.15 and 6.9 <= max(flagged) <= 7.1
        assert sq[0].frequency_hz == pytest.approx(2000.0, abs=3.0)
    else:
        assert sq[0].end_s > 19.5 and max(flagged) > 19.5
    # the same at 100 ms blocks
    events_100ms = squeal(run(x, block=4800, config=cfg)[0])
    assert [(e.start_s, e.end_s) for e in events_100ms] == [(e.start_s, e.end_s) for e in sq]
