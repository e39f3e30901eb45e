"""Tone tracking and event segmentation: continuity, gaps, glides, edges, harmonics."""
import math

import numpy as np
import pytest
from scipy.signal import get_window

from squeal_ros.detection import synthetic as syn
from squeal_ros.detection.spectrum import SpectrumConfig, StreamingSpectrum
from squeal_ros.detection.tonal import TonalAnalyzer, TonalConfig
from squeal_ros.detection.tracking import EventBuilder, ToneTracker, Track, TrackingConfig, edge_power_fraction
from squeal_ros.validation import ParameterError

HOP = 0.05


def run_tracker(tracker, peaks_per_frame):
    """peaks_per_frame: list of lists of frequencies; level 80 dB, power 1, prominence 20."""
    closed = []
    for i, freqs in enumerate(peaks_per_frame):
        f = np.asarray(freqs, float)
        closed += tracker.update(i, i * HOP, f, np.full(f.size, 80.0), np.ones(f.size), np.full(f.size, 20.0))
    return closed + tracker.reset()


def test_edge_fraction_against_a_direct_dft():
    # independent: a 1000-point symmetric-free periodic Hann by explicit DFT sums, tone 0.4 bin off
    n = 1000
    w = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(n) / n)
    k = np.arange(n)
    x = np.sin(2 * np.pi * 50.4 * k / n)
    basis = np.exp(-2j * np.pi * np.outer(np.arange(46, 56), k) / n)
    full = np.abs(basis @ (w * x)) ** 2
    half = np.abs(basis @ (w * x * (k >= n // 2))) ** 2
    i = int(np.argmax(full))
    for h in (2, 4):
        ratio = half[i - h:i + h + 1].sum() / full[i - h:i + h + 1].sum()
        assert edge_power_fraction('hann', h) == pytest.approx(ratio, abs=0.01)
    assert np.allclose(get_window('hann', 8, fftbins=True), 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(8) / 8))


def test_edges_interpolate_the_power_crossing():
    tr = Track(0)
    powers = [0.1, 0.3, 1.0, 1.0, 1.0, 0.6, 0.2]
    for i, p in enumerate(powers):
        tr.add(i, i * HOP, 1000.0, 80.0, p, 20.0)
    start, end = tr.edges_s(0.5, HOP)
    # 0.5 lies 2/7 of the way from 0.3 to 1.0, and 1/4 of the way from 0.6 down to 0.2
    assert start == pytest.approx(HOP * (1 + 0.2 / 0.7))
    assert end == pytest.approx(HOP * (5 + 0.1 / 0.4))
    flat = Track(1)
    for i in range(3):
        flat.add(i, 1.0 + i * HOP, 1000.0, 80.0, 1.0, 20.0)
    assert flat.edges_s(0.5, HOP) == pytest.approx((1.0 - HOP / 2, 1.0 + 2.5 * HOP))


def test_gaps_of_two_frames_are_bridged_three_are_not():
    frames = [[1000.0]] * 5 + [[]] * 2 + [[1001.0]] * 5 + [[]] * 3 + [[1000.5]] * 5
    tracks = run_tracker(ToneTracker(TrackingConfig(max_gap_frames=2), HOP), frames)
    assert [len(t.frames) for t in tracks] == [10, 5]
    tracks0 = run_tracker(ToneTracker(TrackingConfig(max_gap_frames=0), HOP), frames)
    assert [len(t.frames) for t in tracks0] == [5, 5, 5]


def test_close_tones_stay_apart_and_glides_are_followed():
    # two tones 40 Hz apart, one gliding up 3 %/s (a pass-by's glide rate at 25 m/s, 5 m)
    n = 60
    frames = [[1500.0, 1540.0 * (1 + 0.03 * i * HOP)] for i in range(n)]
    tracks = run_tracker(ToneTracker(TrackingConfig(), HOP), frames)
    assert len(tracks) == 2
    glide = max(tracks, key=lambda t: t.frequencies_hz[-1])
    assert glide.frequencies_hz[-1] == pytest.approx(1540.0 * (1 + 0.03 * (n - 1) * HOP))
    assert len(glide.frames) == n
    # a jump larger than the gate starts a new track
    jump = [[1000.0]] * 5 + [[1100.0]] * 5
    assert len(run_tracker(ToneTracker(TrackingConfig(gate_hz=12.0), HOP), jump)) == 2


def make_track(tid, f, t0, t1):
    tr = Track(tid)
    for i, t in enumerate(np.arange(t0, t1 + 1e-9, HOP)):
        tr.add(i, float(t), f, 80.0 - 6.0 * (f > 1500), 1.0, 20.0)
    return tr


def test_harmonics_are_grouped_with_their_fundamental():
    b = EventBuilder(TrackingConfig(), HOP, 0.5)
    for tid, (f, t0, t1) in enumerate([(1000.0, 1.0, 3.0), (2003.0, 1.1, 2.9), (3001.0, 1.0, 3.0),
                                       (2150.0, 1.0, 3.0), (2000.0, 5.0, 6.0)]):
        b.add(make_track(tid, f, t0, t1))
    events = b.settle(10.0, [], flush=True)
    fund = [e for e in events if e.frequency_hz == 1000.0][0]
    assert fund.harmonics_hz == (2003.0, 3001.0)
    # 2150 Hz is no harmonic: a simultaneous partner tone of the same episode, listed with it; the
    # 2000 Hz track at 5 s, 2 s after the episode, is an episode of its own
    assert fund.partner_tones_hz == (2150.0,)
    assert (fund.start_s, fund.end_s) == pytest.approx((1.0 - HOP / 2, 3.0 + HOP / 2))
    assert sorted(e.frequency_hz for e in events) == [1000.0, 2000.0]


def test_events_wait_for_overlapping_open_tracks():
    b = EventBuilder(TrackingConfig(max_event_delay_s=2.0), HOP, 0.5)
    b.add(make_track(0, 1000.0, 0.0, 1.0))
    still_open = [make_track(1, 2000.0, 0.5, 1.5)]
    assert b.settle(1.6, still_open) == []
    assert len(b.settle(3.2, still_open)) == 1  # waited longer than max_event_delay_s
    b.add(make_track(2, 700.0, 4.0, 4.5))
    assert b.settle(4.6, []) == []      # a tone may still resume within the episode gap (0.3 s)
    assert len(b.settle(4.9, [])) == 1


def test_event_edges_and_minimum_duration_from_spectra():
    fs = 48000.0
    x = syn.rolling_noise(6.0, fs, 70.0, 3)
    x = x + syn.tone(6.0, fs, 1750.0, 85.0, start_s=1.23, end_s=2.71)
    x = x + syn.tone(6.0, fs, 4100.0, 85.0, start_s=3.5, end_s=3.8)
    sp = StreamingSpectrum(SpectrumConfig(fs, hop_s=HOP))
    frames = sp.push(x)
    an = TonalAnalyzer(TonalConfig(), sp.frequencies_hz, sp.band_centres_hz)
    c = an.analyse(np.vstack([f.power_pa2 for f in frames]), np.vstack([f.band_levels_db for f in frames]))

    def events(min_duration):
        cfg = TrackingConfig(min_duration_s=min_duration)
        trk = ToneTracker(cfg, HOP)
        b = EventBuilder(cfg, HOP, edge_power_fraction('hann', 4))
        for j, fr in enumerate(frames):
            s = c.row == j
            for tr in trk.update(fr.index, fr.time_s, c.frequency_hz[s], c.level_db[s], c.power_pa2[s],
                                 c.prominence_db[s]):
                b.add(tr)
        for tr in trk.reset():
            b.add(tr)
        return b.settle(0.0, [], flush=True)

    ev = events(0.05)
    assert [round(e.frequency_hz) for e in ev] == [1750, 4100]
    assert ev[0].start_s == pytest.approx(1.23, abs=HOP) and ev[0].end_s == pytest.approx(2.71, abs=HOP)
    assert ev[1].start_s == pytest.approx(3.5, abs=HOP) and ev[1].end_s == pytest.approx(3.8, abs=HOP)
    assert abs(ev[0].frequency_hz - 1750.0) < 0.5 * sp.bin_spacing_hz
    assert ev[0].level_db == pytest.approx(85.0, abs=0.5)
    # the 0.3 s tone fails a 0.5 s minimum duration, the 1.48 s tone passes
    assert [round(e.frequency_hz) for e in events(0.5)] == [1750]


def test_config_errors():
    with pytest.raises(ParameterError, match='gate_hz'):
        TrackingConfig(gate_hz=0.0)
    with pytest.raises(ParameterError, match='edge_fraction'):
        TrackingConfig(edge_fraction=1.5)


def test_settle_with_its_kept_plan_matches_a_builder_that_replans_every_frame():
    # EventBuilder.settle keeps the chaining of the pending tracks until they change and skips the
    # frames at which nothing can settle; a builder that derives the chaining afresh at every frame
    # and always runs the full loop over the episodes must give the same events at the same frames.
    class Replanning(EventBuilder):
        def settle(self, now_s, open_tracks, flush=False):
            self._plan = None
            if self._pending:
                self._planned().min_last = -math.inf   # no shortcut: every episode is looked at
            return super().settle(now_s, open_tracks, flush)

    cfg = TrackingConfig()
    hop = 0.05
    rng = np.random.default_rng(5)
    tracker = ToneTracker(cfg, hop)
    kept, fresh = EventBuilder(cfg, hop, 0.45), Replanning(cfg, hop, 0.45)
    out_kept, out_fresh = [], []
    for i in range(600):
        t = i * hop
        # three tones switching on and off with dropouts, a harmonic of one, and weak noise peaks
        peaks = [(f, s) for f, s, on in ((1500.0 + 2.0 * np.sin(t), True, (i // 37) % 3 != 2),
                                          (3000.0 + 4.0 * np.sin(t), True, (i // 37) % 3 != 2 and i % 11 != 0),
                                          (2210.0, i % 5 != 0, 200 <= i < 320 and i % 9 != 0),
                                          (float(rng.uniform(500, 9000)), False, rng.random() < 0.3)) if on]
        f = [p[0] for p in peaks]
        closed = tracker.update(i, t, f, [70.0] * len(f), [1e-2] * len(f), [12.0] * len(f), [p[1] for p in peaks])
        for tr in closed:
            kept.add(tr)
            fresh.add(tr)
        out_kept.append(kept.settle(t, tracker.open))
        out_fresh.append(fresh.settle(t, tracker.open))
    for tr in tracker.reset():
        kept.add(tr)
        fresh.add(tr)
    out_kept.append(kept.settle(600 * hop, [], flush=True))
    out_fresh.append(fresh.settle(600 * hop, [], flush=True))
    assert sum(len(e) for e in out_kept) >= 5
    assert out_kept == out_fresh


def test_a_tone_back_below_the_criterion_after_a_dropout_continues_its_episode():
    # A squealing tone drops out for 0.2 s (its track closes), comes back below the narrowband
    # criterion and passes it again 0.55 s later: one track from its first detection, chained with
    # the episode by _chain. Settled frame by frame, the episode must wait for it (it settled 0.3 s
    # after the dropout, before the returning track passed the criterion: two events).
    cfg = TrackingConfig()
    tracker, live, offline = ToneTracker(cfg, HOP), EventBuilder(cfg, HOP, 0.5), EventBuilder(cfg, HOP, 0.5)
    events = []
    for i in range(100):
        t = i * HOP
        on = 1.0 <= t < 2.0 or 2.25 <= t < 4.0
        strong = not 2.25 <= t < 2.8
        f = [2000.0] if on else []
        for tr in tracker.update(i, t, f, [80.0] * len(f), [1.0] * len(f), [20.0] * len(f), [strong] * len(f)):
            live.add(tr)
            offline.add(tr)
        events += live.settle(t, tracker.open)
    events += live.settle(100 * HOP, [], flush=True)
    reference = offline.settle(100 * HOP, [], flush=True)
    assert len(events) == 1 and events == reference
    assert events[0].start_s == pytest.approx(1.0, abs=HOP) and events[0].end_s == pytest.approx(4.0, abs=HOP)


def test_a_partner_tone_rising_holds_its_episode_and_a_faint_steady_tone_does_not():
    cfg = TrackingConfig()
    tracker, builder = ToneTracker(cfg, HOP), EventBuilder(cfg, HOP, 0.5)
    settled = []   # (frame time, event)
    for i in range(200):
        t = i * HOP
        # 1000 Hz squeals 1-2 s; its partner at 1480 Hz is heard from 1.5 s and passes the criterion
        # from 2.5 s to 3.5 s; a faint 700 Hz tone is there from the start to 9 s (never passing it);
        # a second squeal at 2000 Hz, 5-6 s.
        peaks = [(f, s) for f, s, on in ((1000.0, True, 1.0 <= t < 2.0), (1480.0, t >= 2.5, 1.5 <= t < 3.5),
                                          (700.0, False, t < 9.0), (2000.0, True, 5.0 <= t < 6.0)) if on]
        f = [p[0] for p in peaks]
        for tr in tracker.update(i, t, f, [80.0] * len(f), [1.0] * len(f), [20.0] * len(f), [p[1] for p in peaks]):
            builder.add(tr)
        settled += [(t, e) for e in builder.settle(t, tracker.open)]
    settled += [(200 * HOP, e) for e in builder.settle(200 * HOP, [], flush=True)]
    assert len(settled) == 2
    (t1, first), (t2, second) = settled
    # One episode of both tones, 1 to 3.5 s, settled once the partner's track closed and the gap
    # passed, not held until the faint tone ends at 9 s; the second squeal likewise.
    assert first.start_s == pytest.approx(1.0, abs=HOP) and first.end_s == pytest.approx(3.5, abs=HOP)
    assert 1480.0 in first.partner_tones_hz or first.frequency_hz == 1480.0
    assert t1 < 4.0 and second.start_s == pytest.approx(5.0, abs=HOP) and t2 < 6.5


def test_extend_continues_only_confirmed_tracks_and_marks_the_peaks_held():
    # min_strong_s 0.2 s: four strong detections confirm a track. Then 6 frames without a peak.
    tracker = ToneTracker(TrackingConfig(max_gap_frames=2), HOP)
    asked = []

    def extend(fps, gates):
        asked.append((list(fps), list(gates)))
        return [(fp + 0.5, 70.0, 0.5, 2.0) for fp in fps]

    for i in range(3):   # three strong detections: not confirmed, never extended
        tracker.update(i, i * HOP, [1000.0], [80.0], [1.0], [20.0], [True], extend)
    closed = []
    for i in range(3, 6):
        closed += tracker.update(i, i * HOP, [], [], [], [], [], extend)
    assert asked == [] and len(closed) == 1 and closed[0].n_held == 0
    for i in range(6, 10):   # four strong detections: confirmed from the fourth on
        tracker.update(i, i * HOP, [2000.0], [80.0], [1.0], [20.0], [True], extend)
    for i in range(10, 16):
        assert tracker.update(i, i * HOP, [], [], [], [], [], extend) == []
        assert tracker.held == [(asked[-1][0][0] + 0.5, 70.0, 0.5, 2.0)]   # the peak extend gave
    tr = tracker.open[0]
    # asked with the track's prediction and the update's gate (12 Hz + 0.15 f dt, one hop since the last)
    assert asked[0] == ([2000.0], [pytest.approx(12.0 + 0.15 * 2000.0 * HOP)])
    assert tr.n_strong == 4 and tr.n_held == 6 and tr.held == [False] * 4 + [True] * 6
    assert tr.ruled_end_s == pytest.approx(9 * HOP) and tr.times_s[-1] == pytest.approx(15 * HOP)
    t, f, lv = tr.ruled()
    assert t.tolist() == pytest.approx([i * HOP for i in range(6, 10)]) and set(f.tolist()) == {2000.0}
    # None: the track misses the frame, and closes after max_gap_frames as without extend
    closed = []
    for i in range(16, 20):
        closed += tracker.update(i, i * HOP, [], [], [], [], [], lambda fps, gates: [None] * len(fps))
        assert tracker.held == []
    assert closed == [tr] and tracker.open == []


def test_held_tails_do_not_chain_an_episode_to_the_next_tone():
    # A tone whose last 4 detections are held (followed down its audible decay) and a tone of another
    # frequency starting 0.2 s after them: 0.35 s without a rule-passing detection (the time between
    # two detections less the hop), more than the 0.3 s episode gap: two episodes (one, if the held
    # tail counted: 0.15 s).
    def track(tid, t0, n, f, n_held=0):
        tr = Track(tid)
        for i in range(n):
            tr.add(i, t0 + i * HOP, f, 80.0, 1.0, 20.0, True, i >= n - n_held)
        return tr

    def events(first):
        builder = EventBuilder(TrackingConfig(), HOP, 0.47)
        builder.add(first)
        builder.add(track(2, 1.0 + 10 * HOP + 0.2, 10, 3000.0))
        return builder.settle(10.0, [], flush=True)

    assert len(events(track(1, 1.0, 11, 1500.0, n_held=4))) == 2
    assert len(events(track(1, 1.0, 11, 1500.0))) == 1
    # the held tail still belongs to its own event
    ev = events(track(1, 1.0, 11, 1500.0, n_held=4))[0]
    assert ev.end_s >= 1.0 + 10 * HOP


@pytest.mark.parametrize('fs', [8000, 11025, 22050, 32768, 44100, 48000])
def test_strong_time_is_four_frames_at_every_sample_rate(fs):
    # The 50 ms hop rounded to whole samples is 49.977 ms at 11.025 and 22.05 kHz and 49.988 ms at
    # 32768 Hz: four frames of it fall short of 0.2 s by 0.05-0.09 ms, and took five before.
    from squeal_ros.detection.tracking import strong_frames
    hop = round(0.05 * fs) / fs
    assert strong_frames(0.2, hop) == 4 and strong_frames(0.0, hop) == 0
    tracker = ToneTracker(TrackingConfig(), hop)
    for n, expected in ((3, False), (4, True)):
        tr = Track(n)
        for i in range(n):
            tr.add(i, i * hop, 1000.0, 80.0, 1.0, 20.0, True)
        assert tracker.confirmed(tr) == expected
        builder = EventBuilder(TrackingConfig(), hop, 0.47)
        builder.add(tr)
        assert len(builder.settle(10.0, [], flush=True)) == int(expected)


def test_tone_path_follows_the_dominant_tone_not_the_episode():
    # A partner tone at 2500 Hz squeals 1-3 s; the louder dominant tone at 3300 Hz from 2 s to 6 s,
    # gliding down 1 % per second, with a 0.5 s dropout at 4-4.5 s (its two tracks chain: the
    # episode's gap is 0.3 s, so a 0.5 s dropout makes two episodes, a 0.25 s one does not).
    cfg = TrackingConfig()
    tracker, builder = ToneTracker(cfg, HOP), EventBuilder(cfg, HOP, 0.5)
    for i in range(140):
        t = i * HOP
        peaks = [(2500.0, 70.0, 1.0 <= t < 3.0), (3300.0 * (1.0 - 0.01 * (t - 2.0)), 85.0,
                                                    2.0 <= t < 6.0 and not 4.0 <= t < 4.25)]
        f = [p[0] for p in peaks if p[2]]
        lv = [p[1] for p in peaks if p[2]]
        for tr in tracker.update(i, t, f, lv, [10.0 ** (v / 10.0) for v in lv], [20.0] * len(f)):
            builder.add(tr)
    for tr in tracker.reset():
        builder.add(tr)
    events = builder.settle(140 * HOP, [], flush=True)
    assert len(events) == 1
    e = events[0]
    assert e.start_s == pytest.approx(1.0, abs=HOP) and e.frequency_hz == pytest.approx(3300.0 * 0.98, rel=0.01)
    runs = e.tone_path(cfg.episode_gap_s + HOP, 0.5 * HOP)
    # One run over the 0.25 s dropout (shorter than the episode's gap), from the dominant tone's first
    # detection less half a frame, not from the event's start; it follows the glide.
    assert len(runs) == 1
    t, f = runs[0]
    assert t[0] == pytest.approx(2.0 - 0.5 * HOP) and t[-1] == pytest.approx(6.0 - HOP + 0.5 * HOP)
    assert f[1] == pytest.approx(3300.0) and f[-1] == pytest.approx(3300.0 * (1.0 - 0.01 * (6.0 - HOP - 2.0)))
    # A shorter gap splits the run at the dropout; a harmonic's course is the tone's times its ratio.
    split = e.tone_path(0.2, 0.5 * HOP)
    assert len(split) == 2 and split[0][0][-1] == pytest.approx(4.0 - HOP + 0.5 * HOP)
    assert split[1][0][0] == pytest.approx(4.25 - 0.5 * HOP)
    doubled = e.tone_path(0.2, 0.5 * HOP, 2.0)
    assert [r[0] for r in doubled] == [r[0] for r in split]
    assert all(b == pytest.approx(2.0 * a) for r, d in zip(split, doubled) for a, b in zip(r[1], d[1]))


def test_tone_path_without_history_is_the_span_at_the_frequency():
    from squeal_ros.detection.tracking import Event
    e = Event(1.0, 3.0, 'flanging', 5200.0, 70.0, 3.0)
    assert e.tone_path(0.35, 0.025) == [((1.0, 3.0), (5200.0, 5200.0))]
    assert e.tone_path(0.35, 0.025, 0.5) == [((1.0, 3.0), (2600.0, 2600.0))]
    one = Event(1.0, 1.05, 'squeal', 800.0, 70.0, 10.0, history=((1.025,), (800.0,), (70.0,), (False,)))
    (t, f), = one.tone_path(0.35, 0.025)   # one detection: a visible line over its frame
    assert t == pytest.approx((1.0, 1.025, 1.05)) and f == (800.0, 800.0, 800.0)


def _episodes(cfg, tones, n_frames=140):
    """Events of tones given as (frequency Hz, on(t), strong(t)) over ``n_frames`` frames, with the
    frames' confirmed tracks (time s -> frequencies Hz) of the live squeal flag."""
    tracker, builder = ToneTracker(cfg, HOP), EventBuilder(cfg, HOP, 0.5)
    events, live = [], {}
    for i in range(n_frames):
        t = i * HOP
        peaks = [(f, strong(t)) for f, on, strong in tones if on(t)]
        f = [p[0] for p in peaks]
        for tr in tracker.update(i, t, f, [80.0] * len(f), [1.0] * len(f), [20.0] * len(f), [p[1] for p in peaks]):
            builder.add(tr)
        live[round(t, 2)] = sorted(tr.frequencies_hz[-1] for tr in tracker.open
                                   if tr.missed == 0 and tracker.confirmed(tr))
        events += builder.settle(t, tracker.open)
    return events + builder.settle(n_frames * HOP, [], flush=True), live


@pytest.mark.parametrize('later_hz, gap_s, resume_s, resumed', [
    (2000.0, 0.5, 1.5, True),     # the same tone back after 0.5 s: the next wheelset
    (2030.0, 0.5, 1.5, True),     # 1.5 % off: within tone_merge_rel (2 %)
    (2060.0, 0.5, 1.5, False),    # 3 % off: another tone
    (2000.0, 1.7, 1.5, False),    # back after more than resume_s
    (2000.0, 0.5, 0.0, False),    # the rule switched off
])
def test_a_tone_back_at_the_frequency_of_a_squeal_needs_one_strong_detection(later_hz, gap_s, resume_s, resumed):
    # A squeal confirmed by itself (1-2 s, every detection strong), then a tone after gap_s for 1 s
    # that passes the narrowband criterion in 2 of its 20 detections (fewer than min_strong_s's 4).
    cfg = TrackingConfig(resume_s=resume_s)
    t1 = 2.0 + gap_s
    events, live = _episodes(cfg, [
        (2000.0, lambda t: 1.0 <= t < 2.0, lambda t: True),
        (later_hz, lambda t: t1 <= t < t1 + 1.0, lambda t: t1 + 0.3 <= t < t1 + 0.4)])
    first = events[0]
    assert first.start_s == pytest.approx(1.0, abs=HOP) and first.end_s == pytest.approx(2.0, abs=HOP)
    assert len(events) == (2 if resumed else 1)
    if resumed:
        # The episode of the returning tone, with its whole span; the live flag from its first strong frame.
        e = events[1]
        assert e.frequency_hz == pytest.approx(later_hz) and e.start_s == pytest.approx(t1, abs=HOP)
        assert e.end_s == pytest.approx(t1 + 1.0, abs=HOP)
        assert live[round(t1 + 0.3, 2)] == [later_hz] and live[round(t1 + 0.25, 2)] == []
    else:
        assert all(v in ([], [2000.0]) for v in live.values()) and not any(live[round(t1 + 0.5, 2)])


def test_a_resumed_tone_does_not_open_the_window_itself():
    # Only a tone confirmed by min_strong_s lets the next one resume: a faint tone crossing the
    # criterion once every second after one real squeal is squeal once (the first 1.5 s), not forever.
    cfg = TrackingConfig()
    faint = [(2000.0, (lambda t, a=a: a <= t < a + 0.4), (lambda t, a=a: a + 0.1 <= t < a + 0.15))
             for a in (2.8, 3.8, 4.8)]
    events, _ = _episodes(cfg, [(2000.0, lambda t: 1.0 <= t < 2.0, lambda t: True), *faint])
    assert [e.start_s for e in events] == pytest.approx([1.0, 2.8], abs=HOP)


def _released_run(cfg, strong, n_frames=140):
    """A 2000 Hz tone on from 1.0 s to the end, passing the narrowband criterion where ``strong(t)``:
    the events with the frame time each was settled at, the live flag (time s -> confirmed
    frequencies) and the closed tracks."""
    tracker, builder = ToneTracker(cfg, HOP), EventBuilder(cfg, HOP, 0.5)
    events, live, tracks = [], {}, []
    for i in range(n_frames):
        t = i * HOP
        f = [2000.0] if t >= 1.0 - 1e-9 else []
        for tr in tracker.update(i, t, f, [80.0] * len(f), [1.0] * len(f), [20.0] * len(f), [strong(t)] * len(f)):
            builder.add(tr)
            tracks.append(tr)
        live[round(t, 2)] = [tr.frequencies_hz[-1] for tr in tracker.open if tr.missed == 0 and tracker.confirmed(tr)]
        events += [(t, e) for e in builder.settle(t, tracker.open)]
    for tr in tracker.reset():
        builder.add(tr)
        tracks.append(tr)
    return events + [(math.inf, e) for e in builder.settle(n_frames * HOP, [], flush=True)], live, tracks


def test_a_squeal_ends_release_s_after_its_last_strong_detection():
    # Strong in 1.0-2.0 s (last strong frame 1.95 s), then the tone goes on below the criterion to 7 s:
    # the track is released at the first frame more than 3 s after 1.95 s (5.0 s), its event ends there
    # and is reported while the weak tone goes on (a weak tone alone makes no event); the live flag
    # drops with the release.
    events, live, tracks = _released_run(TrackingConfig(), lambda t: 1.0 <= t < 2.0 - 1e-9)
    assert len(events) == 1
    settled_at, e = events[0]
    assert e.start_s == pytest.approx(1.0, abs=HOP) and e.end_s == pytest.approx(5.0 + 0.5 * HOP, abs=1e-6)
    assert settled_at < 6.0   # not held by the weak tone that follows (open to the end, 6.95 s)
    assert tracks[0].released and tracks[0].times_s[-1] == pytest.approx(5.0)
    assert live[4.95] == [2000.0] and not any(live[round(t, 2)] for t in np.arange(5.0, 7.0, HOP))
    assert live[1.15] == [2000.0] and live[1.1] == []   # confirmed by its 4th strong detection
    # The rule switched off: the squeal goes on with the weak tone to the end of the stream.
    events, live, _ = _released_run(TrackingConfig(release_s=0.0), lambda t: 1.0 <= t < 2.0 - 1e-9)
    assert len(events) == 1 and events[0][0] == math.inf and events[0][1].end_s == pytest.approx(6.95 + 0.5 * HOP)
    assert live[6.95] == [2000.0]


def test_a_released_tone_that_passes_again_is_a_squeal_of_its_own():
    # Weak in 2.0-6.0 s, strong again from 6.0 s: the follower (from 5.05 s) needs min_strong_s of its
    # own (it resumes nothing: 4 strong frames, live from 6.15 s) and is a second episode; the first
    # was reported at its release, not held open by the weak follower.
    events, live, tracks = _released_run(TrackingConfig(), lambda t: 1.0 <= t < 2.0 - 1e-9 or t >= 6.0 - 1e-9)
    assert len(events) == 2 and events[0][0] < 6.0
    (_, first), (_, second) = events
    assert first.end_s == pytest.approx(5.025) and second.start_s == pytest.approx(5.025)
    assert second.end_s == pytest.approx(6.95 + 0.5 * HOP)
    assert tracks[0].released and tracks[1].follows_release and not tracks[1].resumes
    assert live[6.1] == [] and live[6.15] == [2000.0]


def test_a_released_tone_opens_no_resume_window():
    # Strong once at 6.0 s after the release: no squeal (a dropout's resume would have confirmed it).
    events, live, _ = _released_run(TrackingConfig(), lambda t: 1.0 <= t < 2.0 - 1e-9 or abs(t - 6.0) < 1e-9)
    assert len(events) == 1 and not any(live[round(t, 2)] for t in np.arange(5.05, 7.0, HOP))


def test_release_s_is_checked():
    with pytest.raises(ParameterError, match='tracking.release_s'):
        TrackingConfig(release_s=-1.0)


def test_a_released_tone_does_not_chain_with_the_tone_that_follows_it():
    # Strong again 0.1 s after the release (5.0 s), within episode_gap_s: still two episodes, the
    # follower is another source (held open by nothing but itself, it is not the released squeal).
    events, live, tracks = _released_run(TrackingConfig(), lambda t: 1.0 <= t < 2.0 - 1e-9 or t >= 5.1 - 1e-9)
    assert [(round(e.start_s, 3), round(e.end_s, 3)) for _, e in events] == [(pytest.approx(0.975, abs=HOP),
                                                                               5.025), (5.025, 6.975)]
    assert live[4.95] == [2000.0] and live[5.2] == [] and live[5.25] == [2000.0]   # 4 strong: 5.1-5.25 s


def test_a_tone_that_follows_a_release_holds_its_own_episode_open():
    # The follower of a released 2000 Hz tone (from 5.05 s) is a squeal of its own from 5.5 s to 6.5 s; a
    # partner tone at 3100 Hz starts in it (5.6 s) and ends before it (6.2 s): one event with that
    # partner, not the partner settled alone while the follower was still open.
    cfg = TrackingConfig()
    events, _ = _episodes(cfg, [(2000.0, lambda t: 1.0 - 1e-9 <= t < 6.5 - 1e-9,
                                 lambda t: 1.0 <= t < 2.0 - 1e-9 or t >= 5.5 - 1e-9),
                                (3100.0, lambda t: 5.6 - 1e-9 <= t < 6.2, lambda t: True)])
    assert [(round(e.start_s, 2), round(e.end_s, 2)) for e in events] == [(0.97, 5.03), (5.03, 6.47)]
    assert events[1].frequency_hz == 2000.0 and events[1].partner_tones_hz == (3100.0,)
