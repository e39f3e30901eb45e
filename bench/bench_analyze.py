"""Benchmark of squeal-analyze: one hour of 48 kHz audio on one core, target <= 30 s.

Writes a one-hour 16-bit WAV (a 60 s synthetic scene of squeal pass-bys, rolling noise and a bell,
repeated), runs the offline analysis (predictor, detector, report spectrogram) on it, and prints the
time, the real-time factor and the ratio to the target. Also times the sample bag (bag reading
included). The scene's 2010 Hz pass-by tone (86 dB at 7.5 m, 8 m/s) stays audible over its whole
minute, so the repeated scene is one tonal episode with the other tones overlapping it: the event
count printed is the detector's episodes (an episode's event is reported once it can no longer grow,
or TrackingConfig.max_event_delay_s after the end of its closed tracks), not a count of pass-bys.

Run: .venv/bin/python bench/bench_analyze.py [--minutes N]
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy as np  # noqa: E402
from common import pin_one_core  # noqa: E402  (before numpy: one core, one BLAS thread)

from squeal_ros.detection import synthetic
from squeal_ros.detection.wavio import write_wav
from squeal_ros.runtime.analysis import AnalysisConfig, analyze_bag, analyze_wav

FS = 48000.0
TARGET_S_PER_HOUR = 30.0


def scene(seed: int) -> np.ndarray:
    d = 60.0
    x = synthetic.rolling_noise(d, FS, 65.0, seed)
    x += synthetic.doppler_passby(d, FS, 2009.8, 86.0, 8.0, 7.5, 15.0, harmonic_levels_db=(-12.0,))
    x += synthetic.doppler_passby(d, FS, 1171.6, 80.0, 10.0, 7.5, 40.0)
    x += synthetic.warning_bell(d, FS, 78.0, start_s=50.0, end_s=55.0)
    return x


def main() -> int:
    minutes = 60
    if '--minutes' in sys.argv:
        minutes = int(sys.argv[sys.argv.index('--minutes') + 1])
    pin_one_core()
    full_scale_pa = 20.0
    block = (scene(1) / full_scale_pa * 32767.0)
    with tempfile.TemporaryDirectory() as tmp:
        wav = Path(tmp) / 'hour.wav'
        write_wav(wav, np.tile(block, minutes), FS, bits=16)
        size = wav.stat().st_size
        cfg = AnalysisConfig(speed_m_s=8.33, radius_m=150.0, sensitivity_pa_per_unit=full_scale_pa / 32767.0)
        t0 = time.perf_counter()
        result = analyze_wav(wav, cfg, block_s=1.0)
        elapsed = time.perf_counter() - t0
    audio_s = minutes * 60.0
    per_hour = elapsed * 3600.0 / audio_s
    squeal = [e for e in result.events if e.kind == 'squeal']
    print(f'squeal-analyze of {minutes} min of 48 kHz audio ({size / 1e6:.0f} MB WAV): {elapsed:.1f} s on one core, '
          f'real-time factor {audio_s / elapsed:.0f}x; {per_hour:.1f} s per hour (target <= {TARGET_S_PER_HOUR:.0f} s, '
          f'ratio {TARGET_S_PER_HOUR / per_hour:.2f}); {len(squeal)} tonal events, '
          f'{sum(1 for e in squeal if e.matched_frequency_hz is not None)} matched')
    bag = Path(__file__).resolve().parents[1] / 'bags' / 'wayside_curve'
    t0 = time.perf_counter()
    res = analyze_bag(bag, AnalysisConfig())
    elapsed = time.perf_counter() - t0
    print(f'sample bag wayside_curve ({res.duration_s:.0f} s at 24 kHz, bag reading and predictions included): '
          f'{elapsed:.2f} s, real-time factor {res.duration_s / elapsed:.0f}x')
    return 0


if __name__ == '__main__':
    sys.exit(main())
