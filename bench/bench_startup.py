"""Benchmark: start-up time of every command, and squeal-analyze of a 10-minute 48 kHz MCAP bag.

Targets: every command imports in under 0.5 s before its work (heavy modules imported where used);
squeal-analyze of a 10-minute 48 kHz bag (100 ms audio messages) in at most 5 s wall on one core,
start-up, reading, detection, pass-by levels, result bag and report included (at least 120x real
time).

Start-up: wall time of a fresh interpreter that imports the command's module (best of 3), and the
slowest top-level imports of the slowest command. Bag: a 60 s synthetic scene (two squealing
pass-bys, rolling noise, a bell) repeated, written as an MCAP bag with speed and radius topics; then
``squeal-analyze BAG -o OUT`` in a subprocess (wall time, and its CPU time, which the other guests of a
shared core do not inflate), and the host-speed workload beside it.

Run: .venv/bin/python bench/bench_startup.py [--minutes N] [--skip-bag]
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import host_speed, pin_one_core  # noqa: E402  (before numpy: one core, one BLAS thread)

ROOT = Path(__file__).resolve().parents[1]
FS = 48000.0
STARTUP_TARGET_S = 0.5
BAG_TARGET_S_PER_10MIN = 5.0
COMMANDS = {
    'squeal-predict': 'squeal_ros.cli.predict', 'squeal-detect': 'squeal_ros.cli.detect',
    'squeal-synth': 'squeal_ros.cli.synth', 'squeal-analyze': 'squeal_ros.cli.analyze',
    'squeal-replay': 'squeal_ros.cli.replay', 'squeal-record': 'squeal_ros.cli.record',
    'squeal-demo': 'squeal_ros.cli.demo', 'squeal-predictor': 'squeal_ros.nodes.predictor_node',
    'squeal-detector': 'squeal_ros.nodes.detector_node', 'squeal-run': 'squeal_ros.nodes.run_all',
}


def startup_s(module: str, repeats: int = 3) -> float:
    best = float('inf')
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, '-c', f'import {module}'], check=True, cwd=ROOT)
        best = min(best, time.perf_counter() - t0)
    return best


def heaviest_imports(module: str, n: int = 5) -> list[tuple[float, str]]:
    out = subprocess.run([sys.executable, '-X', 'importtime', '-c', f'import {module}'], capture_output=True,
                         text=True, cwd=ROOT, check=True).stderr
    rows = []
    for line in out.splitlines():
        parts = line.split('|')
        if len(parts) == 3 and parts[1].strip().isdigit():
            name = parts[2]
            depth = (len(name) - len(name.lstrip())) // 2
            if depth <= 2:   # the package's own modules and what they import directly
                rows.append((int(parts[1]) / 1e6, name.strip()))
    return sorted(rows, reverse=True)[:n]


def write_bag(path: Path, minutes: float) -> None:
    import numpy as np

    from squeal_ros.bags import messages
    from squeal_ros.bags.writer import BagWriter
    from squeal_ros.detection import synthetic

    d = 60.0
    x = synthetic.rolling_noise(d, FS, 65.0, 1)
    x += synthetic.doppler_passby(d, FS, 2009.8, 86.0, 8.0, 7.5, 15.0, harmonic_levels_db=(-12.0,))
    x += synthetic.doppler_passby(d, FS, 1171.6, 80.0, 10.0, 7.5, 40.0)
    x += synthetic.warning_bell(d, FS, 78.0, start_s=50.0, end_s=55.0)
    x = x.astype(np.float32)
    n_msg = int(round(minutes * 60.0 / 0.1))
    block = int(FS * 0.1)
    with BagWriter(path, storage='mcap', custom_data={'squeal_ros.sample_rate_hz': f'{FS:g}',
                                                      'squeal_ros.mounting': 'wayside'}) as bag:
        bag.add_topic('/mic/audio', 'std_msgs/msg/Float32MultiArray')
        bag.add_topic('/train/speed', 'std_msgs/msg/Float64')
        bag.add_topic('/track/curve_radius', 'std_msgs/msg/Float64')
        bag.write_message('/track/curve_radius', 0, messages.float64(150.0))
        for k in range(n_msg):
            t_ns = int((k + 1) * 0.1e9)
            i = (k * block) % x.size
            bag.write_message('/mic/audio', t_ns, messages.float32_multi_array(x[i:i + block]))
            if k % 10 == 0:
                bag.write_message('/train/speed', t_ns, messages.float64(8.0))


def main() -> int:
    print(f'core {pin_one_core()}; host-speed workload {host_speed() * 1e3:.1f} ms (quiet reference 22 ms)')
    ok = True
    worst = ('', 0.0)
    for cmd, module in COMMANDS.items():
        t = startup_s(module)
        worst = max(worst, (module, t), key=lambda w: w[1])
        ok &= t <= STARTUP_TARGET_S
        print(f'{cmd:18s} start-up {t:5.2f} s {"" if t <= STARTUP_TARGET_S else " > target"}')
    print(f'slowest ({worst[0]}), heaviest imports: '
          + ', '.join(f'{name} {s:.2f} s' for s, name in heaviest_imports(worst[0])))
    if '--skip-bag' not in sys.argv:
        minutes = float(sys.argv[sys.argv.index('--minutes') + 1]) if '--minutes' in sys.argv else 10.0
        with tempfile.TemporaryDirectory() as tmp:
            bag = Path(tmp) / 'long_bag'
            write_bag(bag, minutes)
            size = sum(f.stat().st_size for f in bag.iterdir()) / 1e6
            t0 = time.perf_counter()
            cmd = [sys.executable, '-m', 'squeal_ros.cli.analyze', str(bag), '-o', str(Path(tmp) / 'out')]
            with open(Path(tmp) / 'stderr.txt', 'w+b') as err:
                proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=err)
                _, status, usage = os.wait4(proc.pid, 0)   # the child's resource usage with its exit
                wall = time.perf_counter() - t0
                if os.waitstatus_to_exitcode(status) != 0:
                    err.seek(0)
                    raise subprocess.CalledProcessError(os.waitstatus_to_exitcode(status), cmd, stderr=err.read())
            target = BAG_TARGET_S_PER_10MIN * minutes / 10.0
            ok &= wall <= target
            # The CPU time beside the wall time: on a shared core the wall time includes the other guests' turns.
            print(f'squeal-analyze of a {minutes:g} min 48 kHz MCAP bag ({size:.0f} MB): {wall:.2f} s wall '
                  f'({usage.ru_utime + usage.ru_stime:.2f} s CPU: user {usage.ru_utime:.2f}, system '
                  f'{usage.ru_stime:.2f}), {minutes * 60 / wall:.0f}x real time '
                  f'(target <= {target:.1f} s: ratio {wall / target:.2f})')
    print('targets ' + ('met' if ok else 'NOT met'))
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
