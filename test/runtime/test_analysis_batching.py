"""squeal-analyze joins 100 ms audio messages into 0.5 s blocks: the same analysis as message by message."""
from pathlib import Path

import pytest

from squeal_ros.runtime import analysis
from squeal_ros.runtime.analysis import analyze_bag

BAGS = Path(__file__).resolve().parents[2] / 'bags'


def _run(monkeypatch, batch_s):
    monkeypatch.setattr(analysis, 'BATCH_S', batch_s)
    r = analyze_bag(BAGS / 'wayside_curve')
    return r, [e.to_dict() for e in r.events]


def test_batched_analysis_equals_message_by_message(monkeypatch):
    one, events_one = _run(monkeypatch, 0.0)      # every message analysed alone, as the live node does
    joined, events_joined = _run(monkeypatch, 0.5)
    assert events_joined == events_one and len(events_one) == 5
    assert [r.time_s for r in joined.requests] == [r.time_s for r in one.requests]
    assert [s.to_dict() for s in joined.summaries] == [s.to_dict() for s in one.summaries]
    # the latch changes are stamped with the time of the last message of their block: at most 0.4 s later
    assert [c.requested for c in joined.request_changes] == [c.requested for c in one.request_changes]
    for a, b in zip(joined.request_changes, one.request_changes):
        assert 0.0 <= a.time_s - b.time_s <= 0.4 + 1e-9
    assert joined.detections[-1][0] == pytest.approx(one.detections[-1][0])
