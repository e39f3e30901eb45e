"""Benchmark: where squeal-analyze spends its time on a 10-minute 48 kHz MCAP bag (100 ms audio messages).

The bag of bench_startup.py (a 60 s synthetic scene repeated, speed and radius topics) is analysed in
this process, as ``squeal-analyze BAG -o OUT`` does it, with a wall-clock timer around each stage (no
profiler: cProfile doubles the time of the detector's per-frame Python and distorts the shares). The
detector's own stages are nested under it; what is left of a stage beside its timed parts is printed
as "rest". The target of bench_startup.py (5 s per 10 minutes on one core) applies to the total.

With ``--cpu`` the stages are timed by this thread's CPU time instead (on a host whose other guests
take the core at times, the split of the work then repeats from run to run; the total is then the
CPU time of the analysis, the import's wall time included).

Run: .venv/bin/python bench/bench_analyze_stages.py [--minutes N] [--cpu]
"""
from __future__ import annotations

import contextlib
import io
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import host_speed, pin_one_core  # noqa: E402  (before numpy: one core, one BLAS thread)

T0 = time.perf_counter()
import squeal_ros.cli.analyze as cli  # noqa: E402

IMPORT_S = time.perf_counter() - T0

from bench_startup import BAG_TARGET_S_PER_10MIN  # noqa: E402

from squeal_ros.detection import detector, flanging, passby, spectrum, tonal, tracking  # noqa: E402
from squeal_ros.detection.audio import AudioConditioner  # noqa: E402
from squeal_ros.detection.decision import FrictionModifierDecision  # noqa: E402
from squeal_ros.runtime import analysis, detector_core  # noqa: E402

SECONDS: defaultdict[str, float] = defaultdict(float)
CALLS: defaultdict[str, int] = defaultdict(int)

#: (owner, method, label); a label starting with two spaces is a part of the detector.
STAGES: list[tuple[Any, str, str]] = [
    (analysis._Pipeline, '__init__', 'pipeline set-up (scenario, predictor, detector; model import)'),
    (analysis._Pipeline, 'operating_point', 'operating points and predictions'),
    (detector_core.DetectorCore, 'push', 'detector'),
    (AudioConditioner, 'push', '  audio checks and conditioning'),
    (spectrum.StreamingSpectrum, 'push_batch', '  streaming spectrum (FFT, bands)'),
    (tonal.TonalAnalyzer, 'analyse', '  tonal candidates'),
    (flanging.FlangingAnalyzer, 'push', '  flanging analysis'),
    (tracking.ToneTracker, 'update', '  tone tracking'),
    (detector.Detector, '_squeal_state', '  squeal state and matching'),
    (FrictionModifierDecision, 'observe', '  request decision'),
    (passby.PassByMeter, 'push', 'pass-by meter (A/C weighting, LAF, bands)'),
    (analysis.ReportSpectrogram, 'push', 'report spectrogram'),
    (analysis._Pipeline, 'finish', 'end of stream and summaries'),
    (cli, 'analyze_bag', 'analyze_bag'),
    (cli, 'write_result_bag', 'result bag'),
    (cli, 'plot_report', 'report picture (matplotlib import included)'),
]


#: The stage clock: wall time, or this thread's CPU time with --cpu.
CLOCK = time.thread_time if '--cpu' in sys.argv else time.perf_counter


def timed(f: Callable[..., Any], label: str) -> Callable[..., Any]:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t0 = CLOCK()
        try:
            return f(*args, **kwargs)
        finally:
            SECONDS[label] += CLOCK() - t0
            CALLS[label] += 1
    return wrapper


def main() -> int:
    print(f'core {pin_one_core()}; host-speed workload {host_speed() * 1e3:.1f} ms (quiet reference 22 ms)')
    minutes = float(sys.argv[sys.argv.index('--minutes') + 1]) if '--minutes' in sys.argv else 10.0
    for owner, name, label in STAGES:
        setattr(owner, name, timed(getattr(owner, name), label))
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / 'long_bag'
        # Written by another interpreter: the synthesis imports scipy.signal, which the analysis does not use
        # (it would be loaded already here and hide what the analysis imports).
        subprocess.run([sys.executable, '-c', f'from bench_startup import write_bag; from pathlib import Path; '
                        f'write_bag(Path({str(bag)!r}), {minutes!r})'], check=True, cwd=Path(__file__).resolve().parent)
        t0 = CLOCK()
        with contextlib.redirect_stdout(io.StringIO()):
            rc = cli.main([str(bag), '-o', str(Path(tmp) / 'out')])
        total = CLOCK() - t0 + IMPORT_S
    if rc != 0:
        return rc
    s = SECONDS
    detector_parts = sum(v for k, v in s.items() if k.startswith('  '))
    inner = sum(s[label] for owner, _, label in STAGES[:13] if not label.startswith('  '))
    rows = [('import of squeal_ros.cli.analyze', IMPORT_S)]
    for _, _, label in STAGES:
        if label == 'analyze_bag':
            rows.append(('bag reading, decoding and the per-message loop', s[label] - inner))
        else:
            rows.append((label, s[label]))
        if label == '  request decision':
            rows.append(('  rest of the detector (per-frame loop, events, rows)', s['detector'] - detector_parts))
    rows.append(('rest of main (events.json/csv, summary, printout)', total - IMPORT_S - s['analyze_bag']
                 - s['result bag'] - s['report picture (matplotlib import included)']))
    target = BAG_TARGET_S_PER_10MIN * minutes / 10.0
    print(f'squeal-analyze of a {minutes:g} min 48 kHz MCAP bag, in process: {total:.2f} s'
          f'{" CPU time" if CLOCK is time.thread_time else ""} '
          f'(target <= {target:.1f} s: ratio {total / target:.2f})')
    for label, v in rows:
        print(f'  {v:6.2f} s {100 * v / total:5.1f} %  {label}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
