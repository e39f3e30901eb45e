"""Benchmark of the mono-harmonic limit cycles .

Prints:
1. the full prediction per operating point for a 40-mode wheel on a Timoshenko
   rail: Nyquist stability, the limit cycles of every unstable tone with their
   harmonics (k = 2..5) and the sound power of every cycle and harmonic
   (target <= 50 ms), with the time of each part;
2. the single-mode case of the review's Table 1 (156 kg mode at 1003 Hz on its
   creep curve, N = 42 kN, V = 10 m/s, creepage 0.005) at zeta = 0.6 zeta_lim
   (doc/model.md check 2): the mono-harmonic amplitude
   against the time-domain solver run from a small perturbation to its
   stationary cycle, both times and the ratio (targets: within 5 %, >= 1000x).

Times are the minimum over repeated runs (the machine is shared), on one core;
part 2 prints CPU time (the target) and wall time, each with its ratio.
Run: .venv/bin/python bench/bench_limit_cycle.py [--quick]
"""
from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy as np  # noqa: E402
from common import pin_one_core, speed_note  # noqa: E402  (before numpy: one core, one BLAS thread)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_stability import forty_mode_wheel  # noqa: E402  (same 40-mode wheel as the stability bench)

from squeal_ros.model.friction import ReviewCreepCurve, ShenHedrickElkins  # noqa: E402
from squeal_ros.model.limit_cycle import solve_all, solve_limit_cycle  # noqa: E402
from squeal_ros.model.mobility import ContactSystem  # noqa: E402
from squeal_ros.model.radiation import WheelRadiator, mode_sound  # noqa: E402
from squeal_ros.model.rail import Rail, load_rail  # noqa: E402
from squeal_ros.model.stability import OperatingPoint, find_crossings, linearise  # noqa: E402
from squeal_ros.model.time_domain import simulate  # noqa: E402
from squeal_ros.model.wheel import ModalWheel, WheelMode  # noqa: E402


def sound_powers(system, cycles, radiator):
    """Sound power (W) of every cycle and harmonic: incoherent sum over the wheel modes."""
    wheel = system.wheel
    n = np.array([m.nodal_diameters for m in wheel.modes])
    axial = np.array([m.family == 'axial' for m in wheel.modes])
    freqs, q = [], []
    for c in cycles:
        if c.exists:
            freqs.append(c.frequency_hz)
            q.append(c.modal_velocities)
            for h in c.harmonics:
                freqs.append(h.frequency_hz)
                q.append(h.modal_velocities)
    if not freqs:
        return np.empty(0)
    f = np.array(freqs)[:, None]
    q = np.array(q)
    w_ax = mode_sound(f, q[:, axial], n[axial], radiator, 'axial').power_w.sum(axis=1)
    w_rad = mode_sound(f, q[:, ~axial], n[~axial], radiator, 'radial').power_w.sum(axis=1)
    return w_ax + w_rad


def best_of(fn, repeats):
    """(minimum wall time, result) over ``repeats`` runs, s."""
    best, _, out = best_of_clocks(fn, repeats)
    return best, out


def best_of_clocks(fn, repeats):
    """(minimum wall time, minimum CPU time of this thread, result) over ``repeats`` runs, s.

    The CPU time leaves out what the host's other guests steal from this
    virtual core (20-30 % here at times), so it is the steadier figure.
    """
    wall, cpu, out = math.inf, math.inf, None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.thread_time()
        out = fn()
        cpu = min(cpu, time.thread_time() - c0)
        wall = min(wall, time.perf_counter() - t0)
    return wall, cpu, out


def main() -> int:
    quick = '--quick' in sys.argv
    pin_one_core()
    repeats = 10 if quick else 40
    print(speed_note())

    # 1. Full prediction, 40-mode wheel on a Timoshenko rail (same case as bench_stability).
    wheel = forty_mode_wheel()
    rail = load_rail({'preset': 'uic60_medium'})
    law = ShenHedrickElkins(0.3, 8e6, 51e3)
    op = OperatingPoint(8.33, 0.011, 51e3, 0.003)
    system = ContactSystem(wheel, rail, 0.05, 0.003, 1.1e9, 0.9e9)
    radiator = WheelRadiator.disk(0.43, 300.0)

    def full():
        res = find_crossings(system, law, op)
        cycles = solve_all(system, law, op, res)
        return res, cycles, sound_powers(system, cycles, radiator)

    full()
    t_full, (res, cycles, powers) = best_of(full, repeats)
    t_stab, _ = best_of(lambda: find_crossings(system, law, op), repeats)
    t_cyc, _ = best_of(lambda: solve_all(system, law, op, res), repeats)
    t_rad, _ = best_of(lambda: sound_powers(system, cycles, radiator), repeats)
    n_ok = sum(c.exists for c in cycles)
    amps = np.array([c.slip_velocity_m_s for c in cycles if c.exists])
    lw = 10 * np.log10(np.maximum(powers, 1e-300) / 1e-12)
    print(f'1. full prediction, 40-mode wheel on Timoshenko rail: {t_full * 1e3:.1f} ms per operating point '
          f'(target <= 50 ms): stability {t_stab * 1e3:.1f} ms, {len(cycles)} limit cycles with 4 harmonics each '
          f'{t_cyc * 1e3:.1f} ms, sound power of {powers.size} tones {t_rad * 1e3:.1f} ms')
    print(f'   {len(res.unstable)} unstable crossings, {n_ok} cycles, A = {amps.min():.3f}..{amps.max():.3f} m/s, '
          f'L_W of the fundamentals {lw[::5].min():.0f}..{lw[::5].max():.0f} dB re 1 pW')

    # 2. Single mode: mono-harmonic against the time domain (doc/model.md check 2).
    law1 = ReviewCreepCurve()
    op1 = OperatingPoint(10.0, 0.005, 42e3)
    m, f0 = 156.0, 1003.0
    zeta_lim = -op1.normal_load_n * linearise(law1, op1).mu_s / (2 * m * 2 * math.pi * f0 * op1.speed_m_s)
    mode = WheelMode('axial', 3, 0, f0, 0.6 * zeta_lim, 0.0, 1 / math.sqrt(m))
    system1 = ContactSystem(ModalWheel('single', (mode,), 0.92), Rail(None, None, beam='rigid'))
    crossing = find_crossings(system1, law1, op1).unstable[0]
    t_mh, c_mh, cycle = best_of_clocks(lambda: solve_limit_cycle(system1, law1, op1, crossing), 10 * repeats)
    t_mh_stab, c_mh_stab, _ = best_of_clocks(
        lambda: solve_limit_cycle(system1, law1, op1, find_crossings(system1, law1, op1).unstable[0]), 10 * repeats)
    t_td, c_td, td = best_of_clocks(lambda: simulate(system1, law1, op1), 1 if quick else 3)
    err = cycle.slip_velocity_m_s / td.slip_velocity_m_s_amplitude - 1
    print(f'2. single mode (review Table 1, zeta = 0.6 zeta_lim = {0.6 * zeta_lim:.4f}): '
          f'A mono-harmonic {cycle.slip_velocity_m_s:.5f} m/s, time domain {td.slip_velocity_m_s_amplitude:.5f} m/s '
          f'({err * 100:+.2f} %, target within 5 %; {td.periods} periods from A = 1e-3 alpha V, '
          f'converged {td.converged})')
    print(f'   CPU time: mono-harmonic {c_mh * 1e3:.2f} ms ({c_mh_stab * 1e3:.2f} ms with the stability analysis), '
          f'time domain {c_td:.2f} s; ratio {c_td / c_mh:.0f}x ({c_td / c_mh_stab:.0f}x with stability; '
          f'target >= 1000x)')
    print(f'   wall time: mono-harmonic {t_mh * 1e3:.2f} ms ({t_mh_stab * 1e3:.2f} ms with stability), '
          f'time domain {t_td:.2f} s; ratio {t_td / t_mh:.0f}x ({t_td / t_mh_stab:.0f}x with stability)')
    ok = t_full <= 0.05 and abs(err) <= 0.05 and c_td / c_mh >= 1000
    return 0 if ok or quick else 1


if __name__ == '__main__':
    sys.exit(main())
