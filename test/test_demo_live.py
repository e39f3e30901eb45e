"""The live chain over DDS (squeal-demo) against the offline analysis of the same bag.

A short wayside recording (one squealing train, then one with the friction modifier on the
rail) is synthesised, replayed through the nodes at 1x (real time, so that a loaded machine does not
fall behind a faster replay and make the detector refuse stale blocks) over real DDS on its own
ROS_DOMAIN_ID, recorded, and compared with its ground truth and with squeal-analyze.
"""
import os

import pytest

from squeal_ros.cli import demo
from squeal_ros.cli.report import compare_with_truth
from squeal_ros.cli.synth import write_recording
from squeal_ros.cli.synthesis import synthesise
from squeal_ros.runtime.analysis import analyze_bag

# Its own domain, apart from the other demo tests (+8, +9) and from a suite run beside this one.
DOMAIN = int(os.environ.get('SQUEAL_TEST_DOMAIN_BASE', 170)) + 7

SITE = {
    'name': 'short_site', 'mounting': 'wayside', 'scenario': 'metro_wheel', 'sample_rate_hz': 24000.0,
    'block_s': 0.1, 'signal_rate_hz': 10.0, 'seed': 11, 'radius_m': 150.0, 'background_level_db': 45.0,
    'squeal_tones': 1, 'duration_s': 30.0,
    'events': [{'kind': 'train', 'time_s': 7.0, 'speed_m_s': 9.0},
               {'kind': 'train', 'time_s': 22.0, 'speed_m_s': 9.0, 'friction_modifier': True}],
}


@pytest.fixture(scope='module')
def short_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('live') / 'short_site'
    write_recording(synthesise(SITE), path)
    return path


def test_live_chain_matches_truth_and_offline(short_bag, tmp_path, capsys):
    code = demo.main(['--bag', str(short_bag), '-o', str(tmp_path / 'demo'), '--rate', '1',
                      '--domain-id', str(DOMAIN)])
    out = capsys.readouterr().out
    assert code == 0, out
    live_rows, n_requests = demo.live_summary(tmp_path / 'demo' / 'live_bag',
                                              analyze_bag(short_bag).truth, 1.0)
    squeal = [r for r in live_rows if r['kind'] == 'squeal_train']
    quiet = [r for r in live_rows if r['kind'] == 'quiet_train']
    assert squeal[0]['found'] and squeal[0]['matched'] and squeal[0]['request']
    assert quiet and not quiet[0]['request'] and quiet[0]['detected_hz'] == []
    assert quiet[0]['predicted_fundamentals'] == 0   # the predictor used the friction-modifier law
    assert n_requests == 1
    # Offline and live see the same tones: every offline squeal event's frequency is among the
    # live detections of its train (within the Doppler glide of 9 m/s: +-2.7 %).
    offline = analyze_bag(short_bag)
    live_freqs = squeal[0]['detected_hz']
    for e in offline.events:
        if e.kind == 'squeal' and e.end_s - e.start_s > 1.0 and e.start_s < squeal[0]['end_s']:
            assert any(abs(f - e.frequency_hz) <= 0.03 * e.frequency_hz for f in live_freqs), (e, live_freqs)
    # Both tables read their tones from the same detection rows by one rule (tones_heard): the
    # loudest tone of the train agrees (its median frequency, within the replay's 1 s alignment).
    offline_rows = [r for r in compare_with_truth(offline) if r['kind'] == 'squeal_train']
    assert live_freqs and offline_rows[0]['detected_hz']
    assert live_freqs[0] == pytest.approx(offline_rows[0]['detected_hz'][0], rel=0.01)
    assert len(offline.requests) == n_requests
    assert squeal[0]['start_s'] <= offline.requests[0].time_s <= squeal[0]['end_s']
    # The same request/release sequence live (the detector node over DDS) and offline (squeal-analyze runs
    # the same DetectorCore): a request during the squeal train, its release once the squeal has been absent
    # for release_s (5 s), nothing for the friction-modified train. Times agree to the replay's alignment.
    live_seq = demo.live_request_sequence(tmp_path / 'demo' / 'live_bag', 1.0)
    offline_seq = [(c.time_s, c.requested) for c in offline.request_changes]
    assert [v for _, v in offline_seq] == [True, False]
    assert [v for _, v in live_seq] == [v for _, v in offline_seq], (live_seq, offline_seq)
    for (t_live, _), (t_off, _) in zip(live_seq, offline_seq):
        assert abs(t_live - t_off) <= 1.5, (live_seq, offline_seq)
    release = offline.request_changes[1]
    assert release.reason == 'squeal released' and release.time_s >= squeal[0]['end_s'] - 1.0
