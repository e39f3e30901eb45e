"""Mode competition: which unstable tone wins when several could squeal.

Several wheel modes of one operating point are often unstable together (the
frequency-domain model of Chiello et al. 2022 gives one limit cycle per
unstable Nyquist crossing, each computed as if it were alone). A real wheel
squeals at one or two of them at a time. This study runs the time-domain
solver (:func:`squeal_ros.model.time_domain.simulate`) of a multi-mode wheel
from a small perturbation of the sliding velocity (1e-3 alpha V, put in every
mode in proportion to its tangential shape) to its stationary cycle, reads the
frequency that wins, and compares it with the frequency-domain quantities of
the same system: growth rate sigma, loop gain Re H at the crossing, and the
A-weighted level of each cycle at the 7.5 m wayside receiver.

The system is the one the time-domain solver accepts: a rigid rail and a rigid
tangential contact (module docstring of time_domain), the Hertz normal spring
of the load, the scenario's friction law (SHE with De Beer weakening) and the
curving operating point of each (speed, radius). Wheels: the two-mode wheel of
the review (Thompson et al. 2016, Table 2) and the (n,0) modes n = 2..5 of
metro_monobloc, once as given and once with the (3,0) mode damped to
zeta = 2e-3 (a tuned absorber on one mode), which separates growth rates
that are otherwise nearly equal (for a falling friction on a rigid rail
sigma_k = N |mu_s| phi_k^2 / (2 V) - zeta_k omega_k, Thompson et al. 2016
eq. 2.5 rearranged: the same for every mode of equal phi_lateral when zeta is small).

Prints one line per unstable crossing and case, the winner, and the summary:
how often the winner is the tone of largest growth rate (within 1 %), of
largest loop gain, and the loudest. Takes 1-3 minutes on one core.
Run: .venv/bin/python bench/bench_mode_competition.py
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402,F401  (before numpy: one core, one BLAS thread)

from squeal_ros.model.prediction import operating_point_for, predict  # noqa: E402
from squeal_ros.model.rail import Rail  # noqa: E402
from squeal_ros.model.scenario import load_scenario  # noqa: E402
from squeal_ros.model.time_domain import simulate  # noqa: E402
from squeal_ros.model.wheel import load_wheel  # noqa: E402

#: (speed m/s, curve radius m) of the study: 18, 30 and 43 km/h in 60-150 m curves.
POINTS = ((5.0, 60.0), (8.33, 100.0), (12.0, 150.0))
#: Growth rates within this fraction of the largest count as a tie.
TIE = 0.01


def wheels():
    metro = load_wheel('metro_monobloc')
    n0 = tuple(m for m in metro.modes if m.family == 'axial' and m.nodal_circles == 0 and 2 <= m.nodal_diameters <= 5)
    four = replace(metro, name='metro (n,0) n=2..5', modes=n0, _arrays={})
    damped = replace(four, name='metro (n,0), (3,0) zeta=2e-3', _arrays={}, modes=tuple(
        replace(m, damping_ratio=2e-3) if m.nodal_diameters == 3 else m for m in n0))
    return (load_wheel('review_two_mode'), four, damped)


def study_case(base, wheel, speed, radius):
    sc = replace(base, wheel=wheel, rail=Rail(None, None, beam='rigid'),
                 contact=replace(base.contact, tangential_stiffness='rigid'))
    op, _, _ = operating_point_for(sc, speed, radius)
    pred = predict(sc, op, harmonics=False)
    tones = [t for t in pred.fundamentals if math.isfinite(t.spl_dba)]
    if not tones:
        return None
    hint = max(t.frequency_hz for t in tones)
    t0 = time.process_time()
    td = simulate(sc.system(op), sc.friction, op, frequency_hint_hz=hint, block_periods=20, max_periods=3000)
    cpu = time.process_time() - t0
    winner = min(tones, key=lambda t: abs(math.log(td.fundamental_hz / t.frequency_hz)))
    return op, tones, td, winner, cpu


def main() -> int:
    base = load_scenario('metro_wheel')
    counts = {'growth': 0, 'loop_gain': 0, 'level': 0}
    n = 0
    print('Mode competition, time domain from a small perturbation (rigid rail, rigid tangential contact)')
    for wheel in wheels():
        for speed, radius in POINTS:
            case = study_case(base, wheel, speed, radius)
            if case is None:
                print(f'{wheel.name}, V = {speed} m/s, R = {radius} m: no stable cycle')
                continue
            op, tones, td, winner, cpu = case
            n += 1
            sig = [t.growth_rate_per_s for t in tones]
            finite = [s for s in sig if math.isfinite(s)]
            # Without a growth-rate estimate the loop gain stands for it (the same fallback as the ranking).
            if len(finite) == len(sig):
                top = max(finite)
                fastest = {t.frequency_hz for t in tones if t.growth_rate_per_s >= (1 - TIE) * top}
            else:
                fastest = {max(tones, key=lambda t: t.loop_gain).frequency_hz}
            counts['growth'] += winner.frequency_hz in fastest
            counts['loop_gain'] += winner is max(tones, key=lambda t: t.loop_gain)
            counts['level'] += winner is max(tones, key=lambda t: t.spl_dba)
            print(f'\n{wheel.name}: V = {speed:.2f} m/s, R = {radius:.0f} m (creepage {op.creepage:.4f}, '
                  f'N = {op.normal_load_n / 1e3:.1f} kN, x = {op.lateral_offset_m * 1e3:.1f} mm)')
            print(f'  {"f (Hz)":>8} {"mode":>6} {"sigma (1/s)":>11} {"Re H":>8} {"L (dB(A) re 20 uPa, 7.5 m)":>27}')
            for t in tones:
                mark = '  <- wins' if t is winner else ''
                print(f'  {t.frequency_hz:8.1f} {t.mode:>6} {t.growth_rate_per_s:11.2f} {t.loop_gain:8.2f} '
                      f'{t.spl_dba:27.1f}{mark}')
            print(f'  time domain: {td.fundamental_hz:.1f} Hz, A = {td.slip_velocity_m_s_amplitude:.4f} m/s, '
                  f'converged {td.converged}, {td.periods} periods, {cpu:.1f} s CPU')
    print(f'\nSummary over {n} cases: the winner is')
    print(f'  the tone of largest growth rate (within {TIE:.0%}; loop gain where sigma is not estimated): '
          f'{counts["growth"]} / {n}')
    print(f'  the tone of largest loop gain Re H: {counts["loop_gain"]} / {n}')
    print(f'  the loudest tone (dB(A) at 7.5 m): {counts["level"]} / {n}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
