"""Benchmark: peak memory of squeal-detect (and squeal-analyze) on long 24-bit WAV files.

Target: a 10-minute 24-bit 48 kHz file analysed with at most 50 MB more peak memory than a
2-second one (files are read in blocks). Writes a 2 s and a 10 min synthetic 24-bit WAV (a 10 s
scene of squeal, rolling noise and flanging, repeated, written block by block), then runs each tool
in a fresh subprocess and prints its peak resident memory (``resource.getrusage`` ru_maxrss of that
process), its wall time and the difference to the 2 s file.

Run: .venv/bin/python bench/bench_files.py [--minutes N] [--analyze]
"""
from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import pin_one_core  # noqa: E402  (before numpy: one core, one BLAS thread)

from squeal_ros.detection import synthetic
from squeal_ros.detection.wavio import WavWriter

FS = 48000.0
TARGET_EXTRA_MB = 50.0
SENS = 20.0 / 8388607   # 24-bit full scale: 20 Pa peak
ROOT = Path(__file__).resolve().parents[1]

_RUN = '''
import contextlib, io, resource, sys, time
t0 = time.perf_counter()
from squeal_ros.cli import {tool} as tool
with contextlib.redirect_stdout(io.StringIO()):
    rc = tool.main({argv!r})
print(rc, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, time.perf_counter() - t0)
'''


def write_scene(path: Path, duration_s: float) -> None:
    d = 10.0
    x = (synthetic.rolling_noise(d, FS, 70.0, 1) + synthetic.tone(d, FS, 2010.0, 84.0, start_s=2.0, end_s=7.0)
         + synthetic.flanging_noise(d, FS, 78.0, 2, start_s=8.0, end_s=9.5))
    block = x / SENS
    n = int(duration_s * FS)
    with WavWriter(path, FS, bits=24, format='int') as w:
        done = 0
        while done < n:
            k = min(block.size, n - done)
            w.write(block[:k])
            done += k


def run(tool: str, argv: list[str]) -> tuple[float, float]:
    code = _RUN.format(tool=tool, argv=argv)
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, cwd=ROOT, check=True)
    rc, rss, wall = out.stdout.split()[-3:]
    if int(rc) != 0:
        raise SystemExit(f'{tool} {argv} exited {rc}: {out.stderr[-500:]}')
    return float(rss), float(wall)


def main() -> int:
    minutes = float(sys.argv[sys.argv.index('--minutes') + 1]) if '--minutes' in sys.argv else 10.0
    tools = ['detect'] + (['analyze'] if '--analyze' in sys.argv else [])
    print(f'core {pin_one_core()}; 24-bit 48 kHz mono; peak RSS of a fresh process per run')
    with tempfile.TemporaryDirectory() as tmp:
        short, long_ = Path(tmp) / 'short.wav', Path(tmp) / 'long.wav'
        write_scene(short, 2.0)
        write_scene(long_, minutes * 60.0)
        print(f'files: 2 s {short.stat().st_size / 1e6:.2f} MB, {minutes:g} min {long_.stat().st_size / 1e6:.1f} MB')
        ok = True
        for tool in tools:
            extra = ['-o', str(Path(tmp) / 'out')] if tool == 'analyze' else ['--json']
            base = -1.0
            for label, f in (('2 s', short), (f'{minutes:g} min', long_)):
                rss, wall = run(tool, [str(f), '--sensitivity', str(SENS)] + extra)
                base = rss if base < 0 else base
                print(f'squeal-{tool:8s} {label:>7}: peak {rss:7.1f} MB, {wall:6.2f} s wall, '
                      f'+{rss - base:6.1f} MB over 2 s')
            ok &= rss - base <= TARGET_EXTRA_MB
        print(f'target: at most {TARGET_EXTRA_MB:g} MB more than the 2 s file: {"met" if ok else "NOT met"}')
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
