"""Matching targets: does the matching tell squeal from other tones?

For ``metro_wheel`` at 8.33 m/s in a 100 m curve (wayside microphone at 7.5 m) prints:

1. tones at every predicted fundamental between 400 Hz and 10 kHz, heard with the
   Doppler glide of a pass-by (synthetic audio, exact retarded-time kinematics,
   rolling noise; 3 pass-bys each) through the whole detector: the fraction
   matched to their tone (target >= 90 %), and the source-frequency error;
2. stationary tones at random frequencies 1-8 kHz: through the detector (4 s and
   9 s tones: a steady tone is a stationary source only once a wheel would have
   crossed the audible +-30 m, before that possibly a distant wheel: Doppler
   window), and by their frequency alone against the match windows of the source
   frequency, before and after the site calibration (targets <= 20 % and <= 5 %);
3. the fraction of 400 Hz-10 kHz covered by the match windows, before and after
   calibration (targets <= 20 % and <= 5 %): the source-frequency windows (events
   whose glide is resolved, onboard) and the Doppler windows f (1 -/+ V/c) that
   still apply to live tracks and to tracks too short to show their glide;
4. the level-crossing bell (partials 1520, 2470, 3190, 4060 Hz) during a pass-by,
   with the speed known and unknown: never matched, no request; bells of 0.3-1.5 s strike
   intervals, 0.1-1.0 s decay times and two partial sets against tones at their own
   partials, speed unknown (the struck-tone test);
5. ghost tones: (a) a tone at k f_p without its fundamental, (b) each stable wheel mode
   struck once a revolution and ringing as the wheel passes, (c) a steady tone at a
   predicted line for 4 s and 9 s, and the real pass-bys at that line that must still be
   requested (5-20 m/s, 3-15 m).

The site calibration is learnt from a synthetic fleet: 60 trains, each squealing at
two modes of a wheel whose modes all ring 2.5 % below the preset, with a
wheel-to-wheel scatter of 0.1 %, 0.2 % and 0.5 % (one standard deviation), source
frequencies from the glide of 4 s tracks with 1 Hz tracker noise.
Run: .venv/bin/python bench/bench_matching.py [--quick]
"""
from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402  (before numpy: one core, one BLAS thread)
import numpy as np  # noqa: E402

from squeal_ros.detection import synthetic as syn  # noqa: E402
from squeal_ros.detection.detector import Detector, DetectorConfig  # noqa: E402
from squeal_ros.detection.doppler import consistent_ratios, source_frequency  # noqa: E402
from squeal_ros.detection.matching import (  # noqa: E402
    MatchingConfig,
    PredictedSet,
    PredictedTone,
    match_frequency,
    match_source,
    tones_from_rows,
)
from squeal_ros.model.prediction import SquealPredictor  # noqa: E402
from squeal_ros.model.scenario import load_scenario  # noqa: E402
from squeal_ros.runtime.calibration import (  # noqa: E402
    RESOLUTION_HZ,
    RESOLUTION_REL,
    CalibrationLearner,
    apply_calibration,
)
from squeal_ros.wire import PREDICTED_COLUMNS  # noqa: E402

V, R, D, FS = 8.33, 100.0, 7.5, 48000.0
SHIFT = 0.975


def tones_of(pred):
    rows = tones_from_rows(PREDICTED_COLUMNS, pred.rows())
    return tuple(replace(t, label=p.mode) for t, p in zip(rows, pred.tones))


def in_band(pred, lo=400.0, hi=10000.0):
    return [t for t in pred.fundamentals if lo <= t.frequency_hz <= hi and t.limit_cycle == 'stable cycle']


def detect(x, tones, speed=V):
    det = Detector(DetectorConfig())
    det.set_predicted(tones)
    det.set_speed(speed)
    events, requests = [], []
    block = 4800
    for i in range(0, x.size, block):
        u = det.push(x[i:i + block])
        events += u.events
        requests += u.requests
    u = det.finish()
    # Tonal events: squeal and struck tones (a struck tone is a tonal event that is no squeal).
    return [e for e in events + list(u.events) if e.kind in ('squeal', 'struck')], requests + list(u.requests)


def kinds(ev) -> str:
    """'N squeal, M struck' of tonal events."""
    return f"{sum(e.kind == 'squeal' for e in ev)} squeal, {sum(e.kind == 'struck' for e in ev)} struck"


def fleet_calibration(sc, preset_tones, scatter, seed=2026):
    true = {t.mode: t.frequency_hz for t in in_band(SquealPredictor(scaled(sc, SHIFT)).predict_for(V, R))}
    rng = np.random.default_rng(seed)
    learner = CalibrationLearner(sc.name)
    modes = sorted(true)
    for train in range(60):
        v = V * (1 + 0.03 * rng.standard_normal())
        for mode in rng.choice(modes, size=2, replace=False):
            f0 = true[mode] * (1 + scatter * rng.standard_normal())
            t = np.arange(-2.0, 2.0, 0.05)
            f = syn.passby_received_frequency(t, f0, v, D, rng.uniform(-0.5, 0.5)) + rng.normal(0.0, 1.0, t.size)
            src = source_frequency(t, f, 'wayside', V, D)
            if src.method == 'glide':
                learner.observe(src.frequency_hz, preset_tones, train)
    return learner.calibration(), true


def scaled(sc, factor):
    modes = tuple(replace(m, frequency_hz=m.frequency_hz * factor) for m in sc.wheel.modes)
    return replace(sc, wheel=replace(sc.wheel, modes=modes, _arrays={}))


def coverage(tones, speed, window, lo=400.0, hi=10000.0, n=40000):
    """Fraction of [lo, hi] (linear in Hz) where a lone tone would be matched."""
    cfg = MatchingConfig()
    tones = PredictedSet(tones, cfg)   # prepared once for the n frequencies
    f = np.linspace(lo, hi, n)
    if window == 'source':
        hit = [match_source(x, None, tones, cfg) is not None for x in f]
    elif window == 'flat':
        # A live track that stayed flat (within a quarter bin) for 1 s: its glide narrows the window.
        bin_hz = FS / 8192
        hit = [match_frequency(x, None, tones, speed, cfg, ratios=consistent_ratios(1.0, 0.0, 0.25 * bin_hz / x, speed,
                                                                                   D)) is not None for x in f]
    else:
        hit = [match_frequency(x, None, tones, speed, cfg) is not None for x in f]
    return float(np.mean(hit))


def resolution(n=300, jitter_hz=1.0):
    """The 95 % error of one glide source frequency on the shortest track that shows the glide."""
    rng = np.random.default_rng(11)
    half = D / V
    parts = []
    for f0 in (470.0, 2000.0, 6330.0):
        e = []
        for _ in range(n):
            t = np.arange(-half - 0.05, half + 0.05, 0.05)
            f = syn.passby_received_frequency(t, f0, V * (1 + 0.03 * rng.standard_normal()), D,
                                              rng.uniform(-0.3, 0.3)) + rng.normal(0.0, jitter_hz, t.size)
            src = source_frequency(t, f, 'wayside', V, D)
            if src.method == 'glide':
                e.append(abs(src.frequency_hz - f0))
        q = float(np.quantile(e, 0.95))
        floor = np.hypot(RESOLUTION_HZ / f0, RESOLUTION_REL)
        parts.append(f'{f0:.0f} Hz {q:.2f} Hz ({100 * q / f0:.3f} %; floor {floor:.2%})')
    print(f'  resolution of one source frequency (track 2 d / V = {2 * half:.2f} s, {jitter_hz:.0f} Hz jitter), '
          f'95 % error: ' + ', '.join(parts))


def main() -> int:
    quick = '--quick' in sys.argv
    print(common.speed_note())
    sc = load_scenario('metro_wheel')
    pred = SquealPredictor(sc).predict_for(V, R)
    tones = tones_of(pred)
    funds = in_band(pred)
    print(f'metro_wheel at {V} m/s, R = {R:.0f} m: {len(pred.fundamentals)} fundamentals, {len(pred.tones)} tones; '
          f'{len(funds)} fundamentals in 400 Hz-10 kHz')

    # 1. pass-bys at every in-band fundamental (a first detector outside the timing: the
    # scipy.fft import and the window set-up are no cost of the matching)
    Detector(DetectorConfig()).push(np.zeros(4800))
    seeds = (0,) if quick else (0, 1, 2)
    hits, errs, n, cpu = 0, [], 0, 0.0
    dur = 8.0
    rows = []
    for t in funds:
        ok = 0
        for s in seeds:
            rng = np.random.default_rng(100 + s)
            t0 = 4.0 + rng.uniform(-0.5, 0.5)
            x = syn.doppler_passby(dur, FS, t.frequency_hz, 85.0, V, D, t0) * ((np.arange(int(dur * FS)) / FS > 1.0)
                                                                               & (np.arange(int(dur * FS)) / FS < 7.0))
            x = x + syn.rolling_noise(dur, FS, 72.0, 10 + s)
            c0 = time.process_time()
            ev, _ = detect(x, tones)
            cpu += time.process_time() - c0
            n += 1
            main_ev = max(ev, key=lambda e: e.duration_s) if ev else None
            if main_ev is not None and main_ev.matched_label == t.mode and main_ev.matched_harmonic == 1:
                ok += 1
                errs.append(main_ev.frequency_error_percent)
        hits += ok
        rows.append(f'  {t.frequency_hz:8.1f} Hz {t.mode:>6} rank {t.rank:2d} p = {t.likelihood:.3f}: '
                    f'{ok}/{len(seeds)} matched')
    print('\n1. pass-by tones at every in-band fundamental (85 dB re 20 uPa at 7.5 m, rolling noise 72 dB)')
    print('\n'.join(rows))
    e = np.abs(errs) if errs else np.array([np.nan])
    print(f'  matched {hits}/{n} = {hits / n:.0%} (target >= 90 %); |source-frequency error| median '
          f'{np.median(e):.3f} %, max {np.max(e):.3f} %; detector {cpu / (n * dur) * 100:.2f} % of real time '
          f'({n * dur / cpu:.0f}x CPU time)')

    # 2. stationary tones at random frequencies
    rng = np.random.default_rng(5)
    n_audio = 6 if quick else 20
    f_rand = rng.uniform(1000.0, 8000.0, n_audio)
    print('\n2. stationary tones at random frequencies 1-8 kHz')
    for length in (4.0, 9.0):
        matched = requested = 0
        for i, f in enumerate(f_rand):
            dur = length + 2.0
            x = syn.tone(dur, FS, f, 85.0, start_s=1.0, end_s=1.0 + length) + syn.rolling_noise(dur, FS, 72.0, 200 + i)
            ev, req = detect(x, tones)
            matched += any(e.matched_frequency_hz is not None for e in ev)
            requested += bool(req)
        print(f'  through the detector during a pass-by at {V} m/s, {length:.0f} s tones: {matched}/{n_audio} events '
              f'matched, {requested}/{n_audio} requests (stationary only after 2 r / V = {2 * 30.0 / V:.1f} s)')
    f_many = rng.uniform(1000.0, 8000.0, 4000)
    cfg = MatchingConfig()
    prepared = PredictedSet(tones, cfg)
    before = np.mean([match_source(f, None, prepared, cfg) is not None for f in f_many])
    print(f'  by frequency alone (as if the speed were unknown), before calibration: {before:.1%} (target <= 20 %)')
    cals = {}
    for scatter in (0.001, 0.002, 0.005):
        cal, true = fleet_calibration(sc, tones, scatter)
        cal_pred = SquealPredictor(apply_calibration(sc, cal)).predict_for(V, R)
        cal_tones = tones_of(cal_pred)
        cals[scatter] = (cal, true, cal_pred, cal_tones)
        cal_prepared = PredictedSet(cal_tones, cfg)
        after = np.mean([match_source(f, None, cal_prepared, cfg) is not None for f in f_many])
        real = [true[m] * (1 + scatter * rng.standard_normal()) for m in sorted(true) for _ in range(20)]
        real_before = np.mean([match_source(f, None, prepared, cfg) is not None for f in real])
        real_after = np.mean([match_source(f, None, cal_prepared, cfg) is not None for f in real])
        applied = sum(m.applied for m in cal.modes)
        u = [t.relative_uncertainty for t in in_band(cal_pred)]
        print(f'  after calibration, wheel scatter {scatter:.1%}: {after:.1%} (target <= 5 %); '
              f'{applied} modes calibrated, uncertainty {min(u):.2%}-{max(u):.2%}; the fleet\'s real tones '
              f'matched {real_before:.0%} before, {real_after:.1%} after (target >= 90 %)')

    resolution()

    # 3. coverage of 400 Hz-10 kHz
    print('\n3. fraction of 400 Hz-10 kHz covered by match windows (a lone tone there would match)')
    print(f'  {"":>34} {"source frequency":>17} {"Doppler window":>15} {"flat for 1 s":>13}')
    print(f'  {"before calibration":>34} {coverage(tones, V, "source"):17.1%} {coverage(tones, V, "doppler"):15.1%} '
          f'{coverage(tones, V, "flat", n=2000):13.1%}')
    for scatter, (_, _, _, cal_tones) in cals.items():
        label = f'after, wheel scatter {scatter:.1%}'
        print(f'  {label:>34} {coverage(cal_tones, V, "source"):17.1%} {coverage(cal_tones, V, "doppler"):15.1%} '
              f'{coverage(cal_tones, V, "flat", n=2000):13.1%}')
    print('  targets: <= 20 % before, <= 5 % after (source-frequency windows: events whose glide is resolved; '
          'the Doppler window applies to live tracks and to tracks too short to show their glide; "flat for 1 s": '
          'the window left to a live track that has not glided for 1 s)')

    # 4. the bell
    x = syn.warning_bell(8.0, FS, 85.0, start_s=0.5, end_s=7.5) + syn.rolling_noise(8.0, FS, 70.0, 8)
    ev, req = detect(x, tones)
    print(f'\n4. level-crossing bell during a pass-by: {len(ev)} tonal events ({kinds(ev)}), '
          f'{sum(e.matched_frequency_hz is not None for e in ev)} matched, {len(req)} requests '
          f'({", ".join(sorted({e.source_method for e in ev}))})')
    ev, req = detect(x, tones, speed=0.0)
    hits = sorted({f'{e.matched_label} at {e.matched_frequency_hz:.0f} Hz' for e in ev if e.matched_frequency_hz})
    print(f'  same, train speed unknown: {len(ev)} tonal events ({kinds(ev)}), {len(hits)} matched '
          f'({", ".join(hits) or "none"}), '
          f'{len(req)} requests (target: never matched)')
    # Bells of other strike intervals, decay times and partials, the predicted tones at their own
    # partials and no speed: only the struck-tone test (detection/struck.py) tells them from squeal.
    grid = [(iv, tau) for iv in (0.3, 0.5, 1.0, 1.5) for tau in (0.1, 0.35, 1.0)]
    n_ev = n_hit = n_req = n_early = n_struck = 0
    for partials in ((1520.0, 2470.0, 3190.0, 4060.0), (880.0, 1990.0, 2730.0, 5120.0)):
        own = [PredictedTone(p, None, label=f'{p:.0f}') for p in partials]
        for iv, tau in grid:
            x = syn.warning_bell(8.0, FS, 85.0, partials_hz=partials, strike_interval_s=iv, decay_s=tau, start_s=0.5,
                                 end_s=7.5) + syn.rolling_noise(8.0, FS, 70.0, 8)
            ev, req = detect(x, own, speed=0.0)
            hit = [e for e in ev if e.matched_frequency_hz is not None]
            n_ev += len(ev)
            n_struck += sum(e.kind == 'struck' for e in ev)
            n_hit += len(hit)
            n_early += sum(e.start_s < 0.5 + 3 * iv - 0.1 for e in hit)
            n_req += len(req)
    print(f'  bells struck every 0.3-1.5 s, decay 0.1-1.0 s, two partial sets, tones predicted at their own partials, '
          f'speed unknown: {n_ev} tonal events ({n_struck} struck), {n_hit} matched ({n_early} of them among the '
          f'first three strikes of bells '
          f'whose strikes are separate events), {n_req} requests (target 0)')

    # 5. ghost tones (test/detection/test_ghost_tones.py)
    print('\n5. ghost tones during a pass-by (85 dB re 20 uPa at 7.5 m, rolling noise 72 dB)')
    f = {t.mode: t.frequency_hz for t in pred.fundamentals}
    for k, mode in ((2, '(2,0)'), (3, '(2,0)'), (2, '(3,0)'), (2, '(4,0)')):
        x = syn.doppler_passby(8.0, FS, k * f[mode], 85.0, V, D, 4.0) + syn.rolling_noise(8.0, FS, 72.0, 1)
        ev, req = detect(x, tones)
        got = sorted({f'{e.matched_label} k={e.matched_harmonic}' for e in ev if e.matched_frequency_hz})
        print(f'  (a) {k} f of {mode} = {k * f[mode]:.0f} Hz without its fundamental: {len(ev)} events ({kinds(ev)}), '
              f'matched '
              f'{", ".join(got) or "none"}, {len(req)} requests (never as harmonic {k} of {mode})')
    unstable = set(f)
    t = np.arange(int(8.0 * FS)) / FS
    for m in sc.wheel.modes:
        if m.label in unstable or not 400.0 <= m.frequency_hz <= 10000.0:
            continue
        tau = 1.0 / (m.damping_ratio * 2 * np.pi * m.frequency_hz)
        env = np.zeros_like(t)
        for ts in np.arange(0.5, 7.5, 0.32):
            on = t >= ts
            env[on] += np.exp(-(t[on] - ts) / tau)
        x = syn.doppler_passby(8.0, FS, m.frequency_hz, 82.0, V, D, 4.0) * env + syn.rolling_noise(8.0, FS, 72.0, 2)
        ev, req = detect(x, tones)
        near = min(abs(m.frequency_hz / g - 1) for g in f.values())
        print(f'  (b) stable mode {m.label} {m.frequency_hz:.0f} Hz struck every revolution: {len(ev)} events '
              f'({kinds(ev)}), '
              f'{sum(e.matched_frequency_hz is not None for e in ev)} matched, {len(req)} requests '
              f'(nearest unstable line {near:.1%} away)')
    for length in (4.0, 9.0):
        x = syn.tone(length + 2.0, FS, f['(4,0)'], 85.0, start_s=1.0, end_s=1.0 + length) + syn.rolling_noise(
            length + 2.0, FS, 72.0, 4)
        ev, req = detect(x, tones)
        print(f'  (c) steady tone at the (4,0) line, {length:.0f} s: events {", ".join(e.source_method for e in ev)}, '
              f'{sum(e.matched_frequency_hz is not None for e in ev)} matched, {len(req)} requests (target 0)')
    # The glide-rate rule that refuses (c) must keep real pass-bys: the (4,0) tone from 2 d and
    # from d before the closest approach, 5-20 m/s, 3-15 m (the rule assumes 7.5 m).
    late, n, got = [], 0, 0
    for v in (5.0, 8.33, 12.0, 20.0):
        for d in (3.0, 7.5, 15.0):
            for x_on in (-2.0 * d, -d):
                tt = np.arange(int(5.5 * FS)) / FS
                x = syn.doppler_passby(5.5, FS, f['(4,0)'], 85.0, v, d, 1.0 - x_on / v) * (tt > 1.0) + syn.rolling_noise(
                    5.5, FS, 72.0, 3)
                _, req = detect(x, tones, speed=v)
                n += 1
                if req:
                    got += 1
                    late.append(req[0].time_s - 1.0)
    print(f'  (c) real pass-bys at the (4,0) line, 5-20 m/s, 3-15 m, squealing from 2 d or d before the pass: '
          f'{got}/{n} requested, {min(late):.2f}-{max(late):.2f} s after the onset (decision: 2 s of matched squeal)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
