"""Benchmark of the whole squeal Detector (conditioning, spectra, tonal rules, tracking, flanging,
matching, decision) on 48 kHz mono, pinned to one core.

Prints:
- real-time factor (audio seconds per processing second) for 1 s and 100 ms blocks (goal >= 500x
  for the throughput case);
- processing time per 100 ms block, median and p99 (goal <= 5 ms);
- a detection-performance table: probability of detection of a 2 s tone in rolling noise against
  the SNR (tone power over the noise power in the critical band around the tone, ECMA-74 D.8) and
  false alarms per hour (squeal events not at the tone), plus false alarms per hour on rolling noise
  with rail-joint impacts and on flanging noise;
- two known limits: a found squeal followed along a weaker steady tone at its frequency (for
  TrackingConfig.release_s, 3 s, after its last narrowband-criterion detection), and a
  lightly damped wheel mode rung by the roughness taken as squeal;
- the scores on the real pass-by recordings in ../shared/recordings (bench_real_recordings.py).

Figures and ratios only; nothing here asserts on timing.
Run: .venv/bin/python bench/bench_detection.py [--quick]
"""
from __future__ import annotations

import argparse
import os
import sys as _sys
import time
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
import common  # noqa: E402  (before numpy: one core, one BLAS thread)
import numpy as np  # noqa: E402

from squeal_ros.detection import synthetic as syn
from squeal_ros.detection.audio import AudioConditioner
from squeal_ros.detection.detector import Detector, DetectorConfig
from squeal_ros.detection.matching import PredictedTone
from squeal_ros.detection.spectrum import StreamingSpectrum

FS = 48000.0
GOAL_RTF = 500.0
GOAL_BLOCK_MS = 5.0


def scene(duration_s: float, seed: int) -> np.ndarray:
    """Rolling noise with squeal, a Doppler pass-by, flanging and a bell: every stage has work."""
    x = syn.rolling_noise(duration_s, FS, 75.0, seed)
    for k, t0 in enumerate(np.arange(2.0, duration_s - 4.0, 10.0)):
        x += syn.tone(duration_s, FS, 1856.0 + 40.0 * k, 85.0, start_s=t0, end_s=t0 + 3.0)
        x += syn.flanging_noise(duration_s, FS, 80.0, seed + k + 1, start_s=t0 + 4.0, end_s=t0 + 5.5)
    x += syn.doppler_passby(duration_s, FS, 2470.0, 80.0, 15.0, 7.5, duration_s / 2.0)
    x += syn.warning_bell(duration_s, FS, 78.0, start_s=1.0, end_s=6.0)
    return x


def new_detector() -> Detector:
    det = Detector(DetectorConfig())
    det.set_predicted([PredictedTone(1850.0, 85.0, label='0L4'), PredictedTone(2980.0, 85.0, label='0L5')])
    det.set_speed(15.0)
    return det


def throughput(x: np.ndarray, block: int, repeats: int) -> tuple[float, float, float, np.ndarray]:
    """Real-time factors over ``repeats`` runs and the per-block wall times (ms) of the best run.

    Returns (best run by wall clock, best run by CPU time of this thread, the sum over blocks
    of each block's smallest CPU time across the runs, per-block times). The work of a block is
    the same in every run, so the last figure removes what the host's other guests took from
    this virtual core during one block (steal reaches 20-30 % here at times) without removing
    any of the detector's own work."""
    best, best_cpu, best_times = 0.0, 0.0, np.zeros(0)
    per_block = None
    for _ in range(repeats):
        det = new_detector()
        times, cpus = [], []
        t_all, c_all = time.perf_counter(), time.thread_time()
        for i in range(0, x.size, block):
            t0, c0 = time.perf_counter(), time.thread_time()
            det.push(x[i:i + block])
            cpus.append(time.thread_time() - c0)
            times.append(time.perf_counter() - t0)
        det.finish()
        elapsed, cpu = time.perf_counter() - t_all, time.thread_time() - c_all
        per_block = np.array(cpus) if per_block is None else np.minimum(per_block, cpus)
        rtf = x.size / FS / elapsed
        best_cpu = max(best_cpu, x.size / FS / cpu)
        if rtf > best:
            best, best_times = rtf, np.array(times) * 1e3
    return best, best_cpu, x.size / FS / float(np.sum(per_block)), best_times


def detection_table(snrs, freqs, seeds) -> list[tuple[float, float, float, float]]:
    """(SNR, probability of detection, false alarms per hour, mean |frequency error| Hz) per SNR."""
    rows = []
    duration = 4.0
    for snr in snrs:
        hits = trials = false = 0
        errors = []
        for f0 in freqs:
            for seed in seeds:
                tone = syn.tone(duration, FS, f0, 80.0, start_s=1.0, end_s=3.0)
                noise = syn.rolling_noise(duration, FS, 70.0, 1000 * seed + int(f0))
                x = tone + syn.scale_to_snr(noise, FS, syn.amplitude_from_level(80.0) ** 2 / 2, snr,
                                            tone_frequency_hz=f0)
                det = new_detector()
                events = []
                for i in range(0, x.size, 4800):
                    events += det.push(x[i:i + 4800]).events
                events += det.finish().events
                squeal = [e for e in events if e.kind == 'squeal']
                good = [e for e in squeal if abs(e.frequency_hz - f0) < 6.0 and e.start_s < 2.0 and e.end_s > 2.0]
                trials += 1
                if good:
                    hits += 1
                    errors.append(abs(good[0].frequency_hz - f0))
                false += len([e for e in squeal if abs(e.frequency_hz - f0) >= 6.0])
        hours = trials * duration / 3600.0
        rows.append((snr, hits / trials, false / hours, float(np.mean(errors)) if errors else float('nan')))
    return rows


def false_alarms(kind: str, minutes: float) -> tuple[int, int, float]:
    """(squeal events, flanging events, hours) on distractor-only audio."""
    n_squeal = n_flanging = 0
    chunk = 30.0
    n = int(minutes * 60.0 / chunk)
    for seed in range(n):
        rng = np.random.default_rng(seed + 77)
        x = syn.rolling_noise(chunk, FS, 85.0, rng)
        if kind == 'rail joints':
            times = np.sort(np.concatenate([np.arange(0.3, chunk, 1.2), np.arange(0.3, chunk, 1.2) + 0.17]))
            x += syn.rail_joint_impacts(chunk, FS, times, 110.0, rng)
        else:
            x += syn.flanging_noise(chunk, FS, 86.0, rng, start_s=2.0, end_s=chunk - 2.0)
        det = new_detector()
        events = []
        for i in range(0, x.size, 48000):
            events += det.push(x[i:i + 48000]).events
        events += det.finish().events
        n_squeal += sum(e.kind == 'squeal' for e in events)
        n_flanging += sum(e.kind == 'flanging' for e in events)
    return n_squeal, n_flanging, n * chunk / 3600.0


def onboard_squeal_spans(x: np.ndarray) -> list[tuple[float, float]]:
    """(start, end), s, of the squeal events of an onboard detector (where a steady tone counts) on x."""
    from dataclasses import replace
    cfg = DetectorConfig()
    det = Detector(replace(cfg, matching=replace(cfg.matching, mounting='onboard')))
    events = []
    for i in range(0, x.size, 48000):
        events += det.push(x[i:i + 48000]).events
    events += det.finish().events
    return [(e.start_s, e.end_s) for e in events if e.kind == 'squeal']


def followed_steady_tone(rel_db: float, seed: int = 1) -> list[tuple[float, float]]:
    """Squeal events (start, end, s) of a 2 s squeal (2000 Hz, 85 dB, 2-4 s) in 20 s of 70 dB rolling
    noise with a steady 2002 Hz tone ``rel_db`` under it all along, onboard: a known limit, a
    confirmed track goes on with the weaker tone at its frequency until it is released
    (TrackingConfig.release_s after its last detection passing the narrowband criterion)."""
    d = 20.0
    return onboard_squeal_spans(syn.rolling_noise(d, FS, 70.0, seed)
                                + syn.tone(d, FS, 2000.0, 85.0, start_s=2.0, end_s=4.0)
                                + syn.tone(d, FS, 2002.0, 85.0 + rel_db))


def rung_mode(zeta: float, level_db: float, seed: int = 3) -> list[tuple[float, float]]:
    """Squeal events (start, end, s) of 20 s of 70 dB rolling noise with a wheel mode rung by the
    roughness and no squeal: white noise through a resonance at 2000 Hz of damping ratio ``zeta``,
    its mean square that of a steady tone of ``level_db``, onboard. A known limit: a lightly damped
    mode stands out of the noise like a tone."""
    from scipy.signal import lfilter
    d = 20.0
    w0 = 2.0 * np.pi * 2000.0 / FS
    r = np.exp(-zeta * w0)
    y = lfilter([1.0], [1.0, -2.0 * r * np.cos(w0), r * r], np.random.default_rng(seed).standard_normal(int(d * FS)))
    y *= syn.amplitude_from_level(level_db) / np.sqrt(2.0) / np.sqrt(np.mean(y * y))
    return onboard_squeal_spans(syn.rolling_noise(d, FS, 70.0, 1) + y)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='fewer seeds and shorter audio')
    args = ap.parse_args()
    where = 'not pinned (no sched_setaffinity)' if common.CORE is None else f'pinned to CPU {common.CORE}'
    print(f'bench_detection: 48 kHz mono, {where}')
    cfg = new_detector()
    print(f'spectrum: {cfg.spectrum.nfft}-point frames ({cfg.spectrum.bin_spacing_hz:.2f} Hz bins), '
          f'hop {cfg.hop_s * 1e3:.0f} ms, precision {cfg.config.precision}')
    duration = 30.0 if args.quick else 60.0
    x = scene(duration, 1)
    new_detector().push(x[:48000])  # warm-up (imports, caches)

    print(f'load average before the timing: {", ".join(f"{v:.2f}" for v in os.getloadavg())}; '
          f'{common.speed_note()}')
    repeats = 2 if args.quick else 5
    rtf_1s, cpu_1s, min_1s, _ = throughput(x, 48000, repeats)
    rtf_100, cpu_100, min_100, times = throughput(x, 4800, repeats)
    print(f'real-time factor, 1 s blocks (busy scene): {rtf_1s:6.0f}x wall, {cpu_1s:6.0f}x CPU time, '
          f'{min_1s:6.0f}x from the per-block minima of {repeats} runs  '
          f'(goal >= {GOAL_RTF:.0f}x: ratio {cpu_1s / GOAL_RTF:.2f} CPU, {min_1s / GOAL_RTF:.2f} per-block minima)')
    print(f'real-time factor, 100 ms blocks (busy scene): {rtf_100:5.0f}x wall, {cpu_100:6.0f}x CPU time, '
          f'{min_100:6.0f}x from the per-block minima')
    # squeal-detect and squeal-analyze also run the pass-by meter (LAeq, LAFmax, LCpeak, band Leq) on every block.
    from squeal_ros.detection.passby import PassByMeter
    meter_cpu = []
    for _ in range(repeats):
        meter = PassByMeter(FS)
        t0 = time.process_time()
        for i in range(0, x.size, 48000):
            meter.push(x[i:i + 48000])
        meter.finish()
        meter_cpu.append(time.process_time() - t0)
    meter_rtf = duration / min(meter_cpu)
    both = 1.0 / (1.0 / cpu_1s + 1.0 / meter_rtf)
    # The goal holds at the reference speed: the figure divided by the host speed measured above.
    at_ref = both / common.LAST_SPEED if common.LAST_SPEED else float('nan')
    print(f'pass-by meter alone, 1 s blocks: {meter_rtf:6.0f}x CPU time; detector and meter together: {both:6.0f}x, '
          f'{at_ref:.0f}x divided by the host speed (goal >= {GOAL_RTF:.0f}x at the reference speed: '
          f'ratio {at_ref / GOAL_RTF:.2f})')
    quiet = syn.rolling_noise(duration, FS, 75.0, 2)
    rtf_q, cpu_q, min_q, _ = throughput(quiet, 48000, repeats)
    print(f'real-time factor, 1 s blocks, rolling noise only: {rtf_q:5.0f}x wall, {cpu_q:6.0f}x CPU time, '
          f'{min_q:6.0f}x from the per-block minima')
    # The detector's own conditioning and spectrum (its configuration: no high-pass, see DetectorConfig).
    dcfg = DetectorConfig()
    front = 0.0
    for _ in range(repeats):
        cond = AudioConditioner(dcfg.audio_config(FS))
        spec = StreamingSpectrum(dcfg.spectrum_config(FS))
        c0 = time.thread_time()
        for i in range(0, x.size, 48000):
            p, rep = cond.push(x[i:i + 48000])
            spec.push(p, start_sample=rep.start_sample)
        front = max(front, x.size / FS / (time.thread_time() - c0))
    print(f'  of which conditioning + spectra alone (1 s blocks): {front:6.0f}x CPU time; '
          f'the rest (tonal rules, tracking, flanging, matching, decision): '
          f'{1e3 / cpu_1s - 1e3 / front:.2f} ms CPU per second of audio')
    med, p99 = np.median(times), np.percentile(times, 99)
    print(f'time per 100 ms block: median {med:.2f} ms, p99 {p99:.2f} ms, max {times.max():.2f} ms '
          f'(goal <= {GOAL_BLOCK_MS:.0f} ms: p99 ratio {p99 / GOAL_BLOCK_MS:.2f})')

    seeds = range(4) if args.quick else range(10)
    freqs = (650.0, 1500.0, 4200.0)
    print(f'\ndetection of a 2 s tone at {", ".join(f"{f:g}" for f in freqs)} Hz in rolling noise, '
          f'{len(seeds)} seeds each (SNR in the critical band):')
    print(f'{"SNR [dB]":>9} {"P(detect)":>10} {"false alarms/h":>15} {"mean |df| [Hz]":>15}')
    for snr, pd, fa, err in detection_table((0.0, 3.0, 6.0, 8.0, 10.0, 15.0, 20.0, 30.0), freqs, seeds):
        print(f'{snr:9.0f} {pd:10.2f} {fa:15.1f} {err:15.2f}')
    minutes = 2.0 if args.quick else 10.0
    for kind in ('rail joints', 'flanging'):
        n_sq, n_fl, hours = false_alarms(kind, minutes)
        played = 0.0 if kind == 'rail joints' else 1.0 / 30.0 * 3600.0  # one flanging segment per 30 s chunk
        print(f'{kind:>12} + rolling noise, {hours * 60:.0f} min: {n_sq / hours:.1f} squeal events/h '
              f'(false alarms), {n_fl / hours:.1f} flanging events/h ({played:.0f}/h played)')

    print('\nknown limit: a 2 s squeal (2-4 s) with a steady tone at its frequency, onboard (squeal events; '
          'released 3 s after its last narrowband-criterion detection, 2.0-19.9 s before):')
    for rel in (-35.0, -30.0):
        spans = ', '.join(f'{a:.2f}-{b:.2f} s' for a, b in followed_steady_tone(rel)) or 'none'
        print(f'  steady tone {rel:.0f} dB under the squeal: {spans}')

    print('known limit: a wheel mode rung by the roughness (2000 Hz), no squeal, onboard (squeal events):')
    for zeta, level in ((3e-4, 60.0), (1e-3, 60.0), (3e-3, 60.0), (1e-2, 60.0), (1e-3, 50.0)):
        spans = ', '.join(f'{a:.2f}-{b:.2f} s' for a, b in rung_mode(zeta, level)) or 'none'
        print(f'  damping ratio {zeta:g}, {level:.0f} dB: {spans}')

    print('\nreal pass-by recordings (bench_real_recordings.py):')
    import bench_real_recordings
    bench_real_recordings.report(bench_real_recordings.DEFAULT_FOLDER)


if __name__ == '__main__':
    main()
