"""Benchmark of the Nyquist stability analysis .

Prints:
1. time per operating point for a 40-mode wheel on a Timoshenko rail (target <= 20 ms);
2. the same crossings found by a dense uniform grid search from 0.01 Hz to 10 kHz
   (0.01 Hz steps, bracketing then bisection), the time ratio (target >= 50x) and
   whether both find the same unstable crossings;
3. a 10,000-point stability map (lateral offset x damping ratio) on one core (target < 60 s).

Run: .venv/bin/python bench/bench_stability.py [--quick]
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy as np  # noqa: E402
from common import pin_one_core  # noqa: E402  (before numpy: one core, one BLAS thread)

from squeal_ros.model.friction import ShenHedrickElkins
from squeal_ros.model.mobility import ContactSystem
from squeal_ros.model.rail import load_rail
from squeal_ros.model.stability import OperatingPoint, find_crossings, loop_gain, stability_map
from squeal_ros.model.wheel import ModalWheel, WheelMode, load_wheel


def forty_mode_wheel() -> ModalWheel:
    """The metro wheel's 19 modes plus 21 more (axial n = 9..12, radial, 1- and 2-circle) up to 10 kHz."""
    base = load_wheel('metro_monobloc')
    extra = []
    for n in range(9, 13):
        extra.append(WheelMode('axial', n, 0, 6330.0 + 1100.0 * (n - 8), 1e-4, 0.022, 0.112, 0.56))
    for n in range(7, 13):
        extra.append(WheelMode('radial', n, None, 4330.0 + 620.0 * (n - 6), 1e-4, 0.1, 0.03, -0.15))
    for n in range(7, 12):
        extra.append(WheelMode('axial', n, 1, 5520.0 + 780.0 * (n - 6), 1e-4, 0.015, 0.06, -0.3))
    for n in range(0, 6):
        extra.append(WheelMode('axial', n, 2, 4600.0 + 900.0 * n, 2e-4, 0.01, 0.04, 0.2))
    modes = base.modes + tuple(extra)
    assert len(modes) == 40
    return replace(base, name='forty_mode', modes=modes, _arrays={})


def dense_search(system, law, op, f_lo=0.01, f_hi=10000.0, df=0.01):
    """Independent uniform-grid search of Im H = 0 with Re H > 1."""
    found = []
    edges = np.arange(f_lo, f_hi, 200000 * df)
    for start in edges:
        f = np.arange(start, min(start + 200000 * df, f_hi), df)
        h = loop_gain(system, law, op, 2 * math.pi * f)
        idx = np.nonzero(np.sign(h.imag[:-1]) * np.sign(h.imag[1:]) < 0)[0]
        for i in idx:
            a, b = f[i], f[i + 1]
            for _ in range(30):
                m = 0.5 * (a + b)
                hm = loop_gain(system, law, op, 2 * math.pi * np.array([a, m]))
                a, b = (m, b) if np.sign(hm[0].imag) == np.sign(hm[1].imag) else (a, m)
            hf = loop_gain(system, law, op, 2 * math.pi * np.array([0.5 * (a + b)]))[0]
            if hf.real > 1:
                found.append(0.5 * (a + b))
    return np.array(found)


def main() -> int:
    quick = '--quick' in sys.argv
    pin_one_core()
    wheel = forty_mode_wheel()
    rail = load_rail({'preset': 'uic60_medium'})
    assert rail.beam == 'timoshenko'
    law = ShenHedrickElkins(0.3, 8e6, 51e3)
    op = OperatingPoint(8.33, 0.011, 51e3, 0.003)
    system = ContactSystem(wheel, rail, 0.05, 0.003, 1.1e9, 0.9e9)

    find_crossings(system, law, op)
    n = 20 if quick else 100
    t0 = time.perf_counter()
    for _ in range(n):
        res = find_crossings(system, law, op)
    per_point = (time.perf_counter() - t0) / n
    print(f'1. 40-mode wheel on Timoshenko rail: {per_point * 1e3:.1f} ms per operating point '
          f'(target <= 20 ms), {len(res.crossings)} crossings, {len(res.unstable)} unstable, '
          f'{res.grid_size} frequencies sampled')

    t0 = time.perf_counter()
    dense = dense_search(system, law, op, df=0.01 if not quick else 0.05)
    t_dense = time.perf_counter() - t0
    ours = np.sort([c.frequency_hz for c in res.unstable])
    same = dense.size == ours.size and np.allclose(np.sort(dense), ours, rtol=1e-6)
    print(f'2. dense uniform grid (0.01 Hz steps, 0.01 Hz..10 kHz): {t_dense:.2f} s, '
          f'{dense.size} unstable crossings; ratio {t_dense / per_point:.0f}x (target >= 50x); '
          f'same unstable crossings: {same}')
    if not same:
        print('   ours :', np.round(ours, 3))
        print('   dense:', np.round(np.sort(dense), 3))

    side = 20 if quick else 100
    offsets = np.linspace(-0.02, 0.02, side)
    zetas = np.geomspace(1e-5, 1e-2, side)

    def build(offset_m, damping_ratio):
        return (replace(system, wheel=wheel.with_damping_ratio(damping_ratio), lateral_offset_m=offset_m),
                law, replace(op, lateral_offset_m=offset_m))

    t0, c0 = time.perf_counter(), time.process_time()
    smap = stability_map(build, {'offset_m': offsets, 'damping_ratio': zetas}, growth_rates=False)
    t_map, c_map = time.perf_counter() - t0, time.process_time() - c0
    print(f'3. stability map of {side * side} points (offset x damping): {t_map:.1f} s wall, {c_map:.1f} s CPU '
          f'(target < 60 s for 10,000), {t_map / side**2 * 1e3:.2f} ms per point, '
          f'{int(smap.unstable.sum())} unstable points')
    return 0


if __name__ == '__main__':
    sys.exit(main())
