"""Friction-modifier decision: each rule, the limits and the inhibitions, with their reasons."""
import numpy as np
import pytest

from squeal_ros.detection.decision import DecisionConfig, FrictionModifierDecision
from squeal_ros.validation import ParameterError

HOP = 0.05


def feed(dec, t0, t1, **flags):
    """Observe every hop in [t0, t1); return (requests, suppressions)."""
    reqs, sups = [], []
    for t in np.arange(t0, t1 - 1e-9, HOP):
        r, s = dec.observe(round(float(t), 6), **flags)
        reqs += r
        sups += s
    return reqs, sups


def cfg(**kw):
    base = dict(min_duration_s=2.0, release_s=5.0, min_interval_s=0.0, max_per_hour=100, use_recurrence=False)
    base.update(kw)
    return DecisionConfig(**base)


def test_duration_rule_fires_once_with_its_reason():
    dec = FrictionModifierDecision(cfg())
    detail = {'frequency_hz': 1850.0, 'matched_frequency_hz': 1856.0, 'label': '0L4'}
    r0, _ = feed(dec, 0.0, 1.0, squeal=False)
    r1, _ = feed(dec, 1.0, 6.0, squeal=True, matched=True, detail=detail)
    assert r0 == [] and len(r1) == 1
    req = r1[0]
    assert req.time_s == pytest.approx(3.0, abs=HOP / 2)  # run starts at 1.0 s, 2 s later
    assert req.rule == 'duration' and 'lasted 2.00 s >= 2.00 s' in req.reason and '1856.0 Hz' in req.reason
    assert req.fields['duration_s'] >= 2.0 and req.fields['matched_frequency_hz'] == 1856.0
    assert req.to_dict()['rule'] == 'duration'
    assert dec.state == 'latched'


def test_policy_matched_ignores_unmatched_squeal():
    unmatched = dict(squeal=True, matched=False)
    assert feed(FrictionModifierDecision(cfg()), 0.0, 5.0, **unmatched)[0] == []
    r, _ = feed(FrictionModifierDecision(cfg(policy='any_tonal')), 0.0, 5.0, **unmatched)
    assert len(r) == 1 and r[0].reason.startswith('tonal squeal')


def test_short_gaps_are_bridged_long_gaps_break_the_run():
    def pattern(on, off, total=8.0):
        dec = FrictionModifierDecision(cfg(bridge_gap_s=0.5))
        reqs = []
        t = 0.0
        while t < total:
            reqs += feed(dec, t, t + on, squeal=True, matched=True)[0]
            reqs += feed(dec, t + on, t + on + off, squeal=False)[0]
            t += on + off
        return reqs
    assert len(pattern(1.0, 0.3)) == 1     # 1 s on / 0.3 s off: continuous squeal
    assert pattern(1.5, 0.8) == []          # 0.8 s gaps end every 1.5 s run


def test_hysteresis_rearms_only_after_release():
    dec = FrictionModifierDecision(cfg(release_s=5.0))
    assert len(feed(dec, 0.0, 3.0, squeal=True, matched=True)[0]) == 1
    feed(dec, 3.0, 4.0, squeal=False)                                   # 1 s pause < release
    assert feed(dec, 4.0, 8.0, squeal=True, matched=True)[0] == []
    feed(dec, 8.0, 14.0, squeal=False)                                  # 6 s pause >= release
    again = feed(dec, 14.0, 17.0, squeal=True, matched=True)[0]
    assert len(again) == 1 and again[0].time_s == pytest.approx(16.0, abs=HOP / 2)


def test_min_interval_defers_the_request():
    dec = FrictionModifierDecision(cfg(release_s=1.0, min_interval_s=30.0))
    first = feed(dec, 0.0, 2.5, squeal=True, matched=True)[0]
    feed(dec, 2.5, 4.0, squeal=False)
    reqs, sups = feed(dec, 4.0, 40.0, squeal=True, matched=True)
    assert len(first) == 1 and len(reqs) == 1
    assert [s.cause for s in sups] == ['min_interval']                 # reported once, not every frame
    assert 'min interval 30 s' in sups[0].reason
    assert reqs[0].time_s == pytest.approx(first[0].time_s + 30.0, abs=HOP)


def test_a_held_block_reports_each_rule_once_per_cause():
    # Squeal held through a min_interval block: the duration rule is reported when it falls due,
    # the recurrence rule when the second train ends (same cause, the other rule), both again when
    # the cause changes (clipped, then min_interval again), and the request comes 30 s after the
    # first one, naming both rules.
    dec = FrictionModifierDecision(cfg(release_s=1.0, min_interval_s=30.0, use_recurrence=True, recurrence_n=2,
                                       recurrence_m=5, segmentation='explicit'))
    dec.train_start(0.0)
    first = feed(dec, 0.0, 2.5, squeal=True, matched=True)[0]
    assert dec.train_end(2.5) == ([], [])
    feed(dec, 2.5, 4.0, squeal=False)
    dec.train_start(4.0)
    reqs, sups = feed(dec, 4.0, 7.0, squeal=True, matched=True)
    assert [r.time_s for r in first] == [2.0] and reqs == []
    assert [(s.time_s, s.rule, s.cause) for s in sups] == [(6.0, 'duration', 'min_interval')]
    assert 'the last request was 4.0 s ago < min interval 30 s' in sups[0].reason
    reqs, sups = dec.train_end(7.0)
    assert reqs == [] and [(s.rule, s.cause) for s in sups] == [('recurrence', 'min_interval')]
    assert sups[0].reason.startswith('squeal on 2 of the last 2 trains (rule: 2 of 5), but the last request was 5.0 s')
    reqs, sups = feed(dec, 7.0, 8.0, squeal=True, matched=True, clipped=True)
    assert reqs == [] and [(s.time_s, s.rule, s.cause) for s in sups] == [(7.0, 'duration', 'clipped'),
                                                                          (7.0, 'recurrence', 'clipped')]
    assert 'lasted 3.00 s' in sups[0].reason
    reqs, sups = feed(dec, 8.0, 40.0, squeal=True, matched=True)
    assert [(s.time_s, s.rule, s.cause) for s in sups] == [(8.0, 'duration', 'min_interval'),
                                                           (8.0, 'recurrence', 'min_interval')]
    assert [(r.time_s, r.rule, r.fields['also_due']) for r in reqs] == [(32.0, 'duration', ['recurrence'])]
    assert 'lasted 28.00 s' in reqs[0].reason


def test_max_per_hour():
    dec = FrictionModifierDecision(cfg(min_duration_s=1.0, release_s=1.0, max_per_hour=3))
    reqs, sups = [], []
    for k in range(10):  # a squeal burst every 100 s for 1000 s
        t = 100.0 * k
        r, s = feed(dec, t, t + 1.5, squeal=True, matched=True)
        reqs += r
        sups += s
        feed(dec, t + 1.5, t + 3.0, squeal=False)
    assert len(reqs) == 3 and len(sups) == 7
    assert {s.cause for s in sups} == {'max_per_hour'} and '3 requests in the last hour' in sups[0].reason
    times = np.array([r.time_s for r in dec.requests])
    assert all(np.sum((times > t - 3600.0) & (times <= t)) <= 3 for t in times)


def test_no_request_while_clipped_then_granted():
    dec = FrictionModifierDecision(cfg())
    reqs, sups = feed(dec, 0.0, 4.0, squeal=True, matched=True, clipped=True)
    assert reqs == [] and [s.cause for s in sups] == ['clipped'] and dec.state == 'inhibited'
    reqs, _ = feed(dec, 4.0, 4.5, squeal=True, matched=True)
    assert len(reqs) == 1 and reqs[0].time_s == pytest.approx(4.0)


def test_invalid_blocks_carry_no_evidence():
    dec = FrictionModifierDecision(cfg())
    feed(dec, 0.0, 1.5, squeal=True, matched=True)
    r, s = feed(dec, 1.5, 2.5, squeal=True, matched=True, valid=False)  # refused blocks
    assert r == [] and s == []
    r, _ = feed(dec, 2.5, 5.0, squeal=True, matched=True)
    # the 1 s of invalid input broke the run: it restarts at 2.5 s
    assert len(r) == 1 and r[0].time_s == pytest.approx(4.5, abs=HOP / 2)
    # time running backwards is invalid input
    assert dec.observe(1.0, squeal=True, matched=True) == ([], []) and dec.state == 'inhibited'


def test_stale_input_with_injected_clock():
    lag = {'value': 5.0}
    dec = FrictionModifierDecision(cfg(stale_after_s=2.0), clock=lambda: now['t'] + lag['value'])
    now = {'t': 0.0}
    reqs, sups = [], []
    for t in np.arange(0.0, 3.0, HOP):
        now['t'] = float(t)
        r, s = dec.observe(float(t), squeal=True, matched=True)
        reqs += r
        sups += s
    assert reqs == [] and [s.cause for s in sups] == ['stale'] and 'stale' in sups[0].reason
    lag['value'] = 0.1
    now['t'] = 3.0
    r, _ = dec.observe(3.0, squeal=True, matched=True)
    assert len(r) == 1
    assert dec.is_stale(10.0) and not dec.is_stale(4.0)


def trains(dec, squeal_flags, active_s=20.0, gap_s=30.0, squeal_s=0.5):
    """Trains of activity separated by quiet gaps; a short (sub-duration) squeal on flagged trains.

    Continues the stream time of ``dec`` (starts one hop after its last observation).
    """
    reqs = []
    t = 0.0 if dec._last_t is None else dec._last_t + HOP
    for flag in squeal_flags:
        reqs += feed(dec, t, t + 5.0, squeal=False, activity=True)[0]
        if flag:
            reqs += feed(dec, t + 5.0, t + 5.0 + squeal_s, squeal=True, matched=True, activity=True)[0]
        reqs += feed(dec, t + 5.0 + (squeal_s if flag else 0.0), t + active_s, squeal=False, activity=True)[0]
        reqs += feed(dec, t + active_s, t + active_s + gap_s, squeal=False, activity=False)[0]
        t += active_s + gap_s
    return reqs


def test_recurrence_n_of_m_trains():
    dec = FrictionModifierDecision(cfg(use_recurrence=True, recurrence_n=3, recurrence_m=5, train_gap_s=10.0))
    reqs = trains(dec, [True, False, True, False, True])
    assert len(reqs) == 1 and reqs[0].rule == 'recurrence'
    assert reqs[0].fields['trains_with_squeal'] == 3 and reqs[0].fields['trains_considered'] == 5
    assert 'squeal on 3 of the last 5 trains' in reqs[0].reason
    # the fifth train's last active frame is at 220 s - 1 hop; its end is known 10 s (train_gap_s) later
    assert reqs[0].time_s == pytest.approx(4 * 50.0 + 20.0 - HOP + 10.0, abs=1e-6)
    assert dec.trains == (True, False, True, False, True)
    # latched: another squealing train does not ask again while >= 3 of 5 squeal ...
    assert trains(dec, [True]) == []
    # ... until the count drops below 3 and rises again
    assert trains(dec, [False, False, False]) == []
    assert len(trains(dec, [True, True, True])) == 1  # history F F T T T


def test_recurrence_needs_n_trains():
    dec = FrictionModifierDecision(cfg(use_recurrence=True, recurrence_n=3, recurrence_m=5))
    assert trains(dec, [True, True, False, False, False, False]) == []


def test_explicit_train_boundaries():
    dec = FrictionModifierDecision(cfg(use_recurrence=True, use_duration=False, recurrence_n=2, recurrence_m=3,
                                       segmentation='explicit'))
    got = []
    for k, flag in enumerate([True, True]):
        t = 100.0 * k
        dec.train_start(t)
        feed(dec, t, t + 1.0, squeal=flag, matched=flag)
        r, _ = dec.train_end(t + 1.0)
        got += r
    assert len(got) == 1 and got[0].time_s == pytest.approx(101.0) and got[0].rule == 'recurrence'


def test_config_errors():
    with pytest.raises(ParameterError, match='recurrence_n'):
        DecisionConfig(recurrence_n=6, recurrence_m=5)
    with pytest.raises(ParameterError, match='policy'):
        DecisionConfig(policy='always')
    with pytest.raises(ParameterError, match='max_per_hour'):
        DecisionConfig(max_per_hour=0)
