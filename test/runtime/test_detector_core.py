"""DetectorCore: the request latch, its release and withdrawal, inactivity and the issue counts, without DDS."""
import numpy as np

from squeal_ros.detection import synthetic as syn
from squeal_ros.detection.decision import DecisionConfig
from squeal_ros.detection.detector import DetectorConfig
from squeal_ros.runtime.detector_core import RELEASED, STALE_AUDIO, DetectorCore
from squeal_ros.wire import DETECTION_COLUMNS

FS = 24000.0
BLOCK = 2400   # 0.1 s, as the sample bags


def _config(**decision):
    rules = dict(policy='any_tonal', min_duration_s=1.0, release_s=2.0, use_recurrence=False, min_interval_s=0.0)
    rules.update(decision)
    return DetectorConfig(sample_rate_hz=FS, decision=DecisionConfig(**rules))


def _squeal(duration_s=12.0, start_s=1.0, end_s=5.0):
    # 2 kHz squeal at 90 dB re 20 uPa over 55 dB rolling noise from 1 to 5 s
    tone = syn.tone(duration_s, FS, 2000.0, 90.0, start_s=start_s, end_s=end_s)
    return tone + syn.rolling_noise(duration_s, FS, 55.0, seed=3)


def _run(core, x):
    changes, rows = [], []
    for k in range(0, x.size, BLOCK):
        step = core.push(x[k:k + BLOCK], now_s=(k + BLOCK) / FS)
        changes += step.changes
        if step.rows is not None:
            rows.append(step.rows)
    changes += core.finish(x.size / FS).changes
    return changes, rows


def test_request_then_release_after_release_s():
    core = DetectorCore(_config())
    changes, rows = _run(core, _squeal())
    assert [c.requested for c in changes] == [True, False]
    request, release = changes
    # requested once the squeal (from 1 s) has lasted min_duration_s = 1 s: within a frame hop or two
    assert 2.0 <= request.time_s <= 2.3
    assert release.reason == RELEASED
    # released once the squeal (ends at 5 s) has been absent for release_s = 2 s
    assert 6.9 <= release.time_s <= 7.5
    assert core.requests == 1 and not core.requested and core.history == changes
    # the detections table carries the 2 kHz tone while it sounds, in the wire's columns
    hits = np.vstack([r for r in rows if r.size])
    assert hits.shape[1] == len(DETECTION_COLUMNS)
    assert np.all(np.abs(hits[:, 0] - 2000.0) < 2000.0 * 0.005)


def test_stale_audio_withdraws_a_standing_request():
    core = DetectorCore(_config(release_s=60.0))
    x = _squeal(duration_s=4.0, start_s=1.0, end_s=4.0)
    changes, _ = [], []
    for k in range(0, x.size, BLOCK):
        changes += core.push(x[k:k + BLOCK], now_s=(k + BLOCK) / FS).changes
    assert [c.requested for c in changes] == [True]
    assert core.watch(5.0, audio_fresh=True) == []
    withdrawn = core.watch(6.0, audio_fresh=False)
    assert [(c.requested, c.reason, c.time_s) for c in withdrawn] == [(False, STALE_AUDIO, 6.0)]
    assert core.watch(7.0, audio_fresh=False) == []   # nothing standing: no repeated withdrawal


def test_inactive_core_analyses_but_never_requests():
    core = DetectorCore(_config())
    assert core.set_active(0.0, False) == []   # nothing to withdraw yet
    changes, rows = _run(core, _squeal())
    assert changes == [] and not core.requested
    assert any(r.size for r in rows)             # it still analyses: tones are published
    active = DetectorCore(_config())
    x = _squeal(duration_s=3.0, start_s=0.5, end_s=3.0)
    for k in range(0, x.size, BLOCK):
        active.push(x[k:k + BLOCK], now_s=(k + BLOCK) / FS)
    assert active.requested
    withdrawn = active.set_active(3.0, False, 'deactivated for maintenance')
    assert [(c.requested, c.reason) for c in withdrawn] == [(False, 'deactivated for maintenance')]


def test_issues_are_counted_with_the_last_one():
    core = DetectorCore(_config())
    bad = np.full(BLOCK, np.nan)
    core.push(bad, now_s=0.1)
    core.note_issue(0.2, 'dropped', 'queue full')
    assert core.issues['dropped'] == 1 and sum(core.issues.values()) == 2
    assert core.last_issue == 'dropped: queue full' and core.last_issue_s == 0.2


def test_a_request_releases_though_a_weak_steady_tone_stays_at_the_squeal_frequency():
    # Squeal 1-5 s (2 kHz, 90 dB) in 75 dB rolling noise and a steady 2002 Hz tone 30 dB under it (under
    # the narrowband criterion there) from 0 to 20 s, onboard
    # (where a steady tone counts): the squeal's track goes on with the steady tone (weaker band-rule
    # and held detections) and is released 3 s after its last detection passing the narrowband
    # criterion (TrackingConfig.release_s); the latch then releases after the decision's release_s
    # (2 s): about 5 + 3 + 2 s. Without the track release the request stood to the end (and past it).
    from dataclasses import replace

    from squeal_ros.detection.matching import MatchingConfig
    from squeal_ros.detection.tracking import TrackingConfig
    x = (syn.tone(20.0, FS, 2000.0, 90.0, start_s=1.0, end_s=5.0) + syn.rolling_noise(20.0, FS, 75.0, seed=3)
         + syn.tone(20.0, FS, 2002.0, 60.0))
    base = replace(_config(), matching=MatchingConfig(mounting='onboard'))
    changes, _ = _run(DetectorCore(base), x)
    assert [c.requested for c in changes] == [True, False]
    assert changes[1].reason == RELEASED and 9.8 <= changes[1].time_s <= 10.5
    kept = []
    core = DetectorCore(replace(base, tracking=TrackingConfig(release_s=0.0)))
    for k in range(0, x.size, BLOCK):
        kept += core.push(x[k:k + BLOCK], now_s=(k + BLOCK) / FS).changes
    assert [c.requested for c in kept] == [True]   # to the end of the 20 s
