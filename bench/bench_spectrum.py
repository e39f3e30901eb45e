"""Benchmark of the detector front end: AudioConditioner + StreamingSpectrum.

Prints, for 48 kHz mono, the real-time factor (seconds of audio per second of
processing, best of several runs, from the process CPU time so that other
load on a shared machine does not count; single-threaded code, so one core)
and the CPU time per 100 ms block, plus the worst wall-clock time of one
block, for the default spectrum settings and finer references.

    .venv/bin/python bench/bench_spectrum.py [--seconds 20]
"""
from __future__ import annotations

import argparse
import sys as _sys
import time
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
import common  # noqa: E402,F401  (before numpy: one core, one BLAS thread)
import numpy as np  # noqa: E402

from squeal_ros.detection.audio import AudioConditioner, AudioConfig
from squeal_ros.detection.levels import LevelHistory
from squeal_ros.detection.spectrum import SpectrumConfig, StreamingSpectrum

FS = 48000.0


def run(x: np.ndarray, block: int, spec_cfg: SpectrumConfig, with_levels: bool) -> tuple[float, float]:
    """(total CPU seconds, worst wall seconds per block) of conditioning + spectra (+ levels)."""
    cond = AudioConditioner(AudioConfig(FS))
    spec = StreamingSpectrum(spec_cfg)
    hist = LevelHistory(FS) if with_levels else None
    spec.push(cond.push(x[:spec.nfft])[0])  # warm-up: plans, caches
    cond.reset()
    spec.reset()
    worst = 0.0
    t_start = time.process_time()
    for i in range(0, x.size, block):
        t0 = time.perf_counter()
        p, report = cond.push(x[i:i + block])
        spec.push(p, start_sample=report.start_sample)
        if hist is not None:
            hist.push(p)
        worst = max(worst, time.perf_counter() - t0)
    return time.process_time() - t_start, worst


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=20.0, help='audio length per run, s')
    parser.add_argument('--repeats', type=int, default=3, help='runs per case (best is kept)')
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    x = rng.normal(0.0, 0.1, int(args.seconds * FS))
    x += 0.3 * np.sin(2 * np.pi * 2345.0 * np.arange(x.size) / FS)

    cases = [
        ('default 6 Hz / 50 ms / single', SpectrumConfig(FS), False),
        ('default + LevelHistory (LAF)', SpectrumConfig(FS), True),
        ('6 Hz / 50 ms / double', SpectrumConfig(FS, precision='double'), False),
        ('3 Hz / 25 ms / single', SpectrumConfig(FS, resolution_hz=3.0, hop_s=0.025), False),
    ]
    print(f'48 kHz mono, {args.seconds:g} s of audio per run, best of {args.repeats}')
    print(f'{"case":34s} {"block":>8s} {"RT factor":>10s} {"ms/100 ms":>10s} {"worst wall ms":>14s}')
    for name, cfg, levels in cases:
        for block_s in (0.1, 1.0):
            block = int(block_s * FS)
            best_total, best_worst = min(run(x, block, cfg, levels) for _ in range(args.repeats))
            rt = args.seconds / best_total
            per_100ms = best_total / (args.seconds / 0.1) * 1e3
            print(f'{name:34s} {block_s:7.1f}s {rt:10.0f} {per_100ms:10.3f} {best_worst * 1e3:14.3f}')


if __name__ == '__main__':
    main()
